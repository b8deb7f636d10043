#include "ropegrip/firmware/ports/qemu/qemu_process.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace ropegrip::firmware::qemu::harness {
namespace {

int free_loopback_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw HarnessError(std::string("socket: ") + std::strerror(errno));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    const std::string e = std::strerror(errno);
    close(fd);
    throw HarnessError("cannot find a free loopback port: " + e);
  }
  close(fd);
  return ntohs(a.sin_port);
}

int left_ms(Clock::time_point deadline) {
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return ms < 0 ? 0 : static_cast<int>(std::min<long long>(ms, 1 << 30));
}

std::string describe_status(int status) {
  if (WIFEXITED(status)) return "exit code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("killed by signal ") + strsignal(WTERMSIG(status));
  return "status " + std::to_string(status);
}

}  // namespace

std::vector<std::string> qemu_command(const QemuOptions& o, int port) {
  return {
      o.qemu,
      "-machine",
      "stm32vldiscovery",
      "-nographic",
      "-monitor",
      "none",
      "-icount",
      "shift=0",
      "-semihosting-config",
      "enable=on,target=native",
      "-kernel",
      o.elf,
      "-chardev",
      "socket,id=s0,host=127.0.0.1,port=" + std::to_string(port) + ",server=on,wait=on,nodelay=on",
      "-serial",
      "chardev:s0"};
}

QemuProcess::QemuProcess(const QemuOptions& options, Clock::time_point deadline)
    : options_(options) {
  if (access(options.elf.c_str(), R_OK) != 0)
    throw HarnessError("--elf " + options.elf + ": cannot read the file (" + std::strerror(errno) +
                       ")");
  const Clock::time_point t0 = Clock::now();
  for (int attempt = 0; attempt < 5; ++attempt) {
    if (start(options, deadline)) {
      boot_s_ = std::chrono::duration<double>(Clock::now() - t0).count();
      return;
    }
  }
  throw HarnessError("QEMU could not listen on a free port after 5 attempts:\n" + console_);
}

QemuProcess::~QemuProcess() {
  if (socket_fd_ >= 0) close(socket_fd_);
  kill_qemu();
  if (console_fd_ >= 0) close(console_fd_);
}

void QemuProcess::kill_qemu() {
  if (pid_ > 0 && !exited_) {
    kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
    exited_ = true;
    exit_status_ = status;
  }
}

bool QemuProcess::start(const QemuOptions& o, Clock::time_point deadline) {
  port_ = free_loopback_port();
  const std::vector<std::string> args = qemu_command(o, port_);
  int out[2];
  if (pipe(out) != 0) throw HarnessError(std::string("pipe: ") + std::strerror(errno));
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw HarnessError(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    const int null_fd = open("/dev/null", O_RDONLY);
    if (null_fd >= 0) dup2(null_fd, 0);
    dup2(out[1], 1);
    dup2(out[1], 2);
    close(out[0]);
    close(out[1]);
    std::vector<char*> argv;
    std::vector<std::string> copy = args;
    for (std::string& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    execvp(argv[0], argv.data());
    std::fprintf(stderr, "cannot run %s: %s\n", argv[0], std::strerror(errno));
    _exit(127);
  }
  close(out[1]);
  if (console_fd_ >= 0) close(console_fd_);
  console_fd_ = out[0];
  fcntl(console_fd_, F_SETFL, fcntl(console_fd_, F_GETFL) | O_NONBLOCK);
  pid_ = pid;
  exited_ = false;

  // QEMU listens, then waits for us before it starts the guest.
  while (true) {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) throw HarnessError(std::string("socket: ") + std::strerror(errno));
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port_));
    if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
      const int one = 1;
      setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);  // one small frame per tick
      socket_fd_ = fd;
      return true;
    }
    close(fd);
    int status = 0;
    if (reap(&status)) {
      pump_console(0);
      if (console_.find("Address already in use") != std::string::npos) return false;
      throw HarnessError("QEMU ended before it listened (" + describe_status(status) + "):\n" +
                         console_);
    }
    if (Clock::now() >= deadline)
      throw HarnessError("timeout: QEMU did not listen on 127.0.0.1:" + std::to_string(port_) +
                         "\n" + console_);
    pump_console(20);
  }
}

bool QemuProcess::reap(int* status) {
  if (exited_) {
    *status = exit_status_;
    return true;
  }
  const pid_t r = waitpid(pid_, status, WNOHANG);
  if (r == pid_) {
    exited_ = true;
    exit_status_ = *status;
    return true;
  }
  return false;
}

void QemuProcess::pump_console(int timeout_ms) {
  if (console_fd_ < 0) return;
  pollfd p{console_fd_, POLLIN, 0};
  if (poll(&p, 1, timeout_ms) <= 0) return;
  char buf[4096];
  while (true) {
    const ssize_t n = read(console_fd_, buf, sizeof buf);
    if (n <= 0) break;
    console_.append(buf, static_cast<std::size_t>(n));
  }
  if (options_.echo_console) {
    std::size_t nl;
    while ((nl = console_.find('\n', echoed_)) != std::string::npos) {
      std::printf("  [qemu] %s\n", console_.substr(echoed_, nl - echoed_).c_str());
      echoed_ = nl + 1;
    }
    std::fflush(stdout);
  }
}

void QemuProcess::write(const std::uint8_t* data, std::size_t size) {
  std::size_t at = 0;
  while (at < size) {
    const ssize_t n = send(socket_fd_, data + at, size - at, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      pump_console(0);
      throw HarnessError(std::string("writing to QEMU's serial socket failed: ") +
                         std::strerror(errno) + "\n" + console_);
    }
    at += static_cast<std::size_t>(n);
  }
}

void QemuProcess::read_some(std::vector<std::uint8_t>* out, Clock::time_point deadline,
                            const std::string& what) {
  while (true) {
    // Checked first: a device that never stops sending must not outlive it.
    if (Clock::now() >= deadline)
      throw HarnessError("timeout while waiting for " + what + "\n" + console_);
    pollfd fds[2] = {{socket_fd_, POLLIN, 0}, {console_fd_, POLLIN, 0}};
    const int timeout = std::min(left_ms(deadline), 200);
    const int r = poll(fds, 2, timeout);
    if (r < 0 && errno != EINTR) throw HarnessError(std::string("poll: ") + std::strerror(errno));
    if (r > 0 && (fds[1].revents & (POLLIN | POLLHUP)) != 0) pump_console(0);
    if (r > 0 && (fds[0].revents & (POLLIN | POLLHUP | POLLERR)) != 0) {
      std::uint8_t buf[4096];
      const ssize_t n = recv(socket_fd_, buf, sizeof buf, 0);
      if (n > 0) {
        out->insert(out->end(), buf, buf + n);
        return;
      }
      if (n < 0 && errno == EINTR) continue;
      int status = 0;
      pump_console(100);
      const std::string how = reap(&status) ? " (QEMU ended: " + describe_status(status) + ")" : "";
      throw HarnessError("QEMU closed the serial connection while the harness waited for " + what +
                         how + "\n" + console_);
    }
    int status = 0;
    if (reap(&status)) {
      pump_console(0);
      throw HarnessError("QEMU ended (" + describe_status(status) +
                         ") while the harness waited for " + what + "\n" + console_);
    }
  }
}

int QemuProcess::wait_exit(Clock::time_point deadline) {
  int status = 0;
  while (!reap(&status)) {
    if (Clock::now() >= deadline) {
      pump_console(0);
      kill_qemu();
      throw HarnessError(
          "timeout: QEMU did not exit after the run (the image exits 2 s after the "
          "last sample)\n" +
          console_);
    }
    pump_console(50);
  }
  pump_console(0);
  // Drain what is left (QEMU closed its end).
  while (true) {
    char buf[4096];
    const ssize_t n = read(console_fd_, buf, sizeof buf);
    if (n <= 0) break;
    console_.append(buf, static_cast<std::size_t>(n));
  }
  if (options_.echo_console) pump_console(0);
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

}  // namespace ropegrip::firmware::qemu::harness
