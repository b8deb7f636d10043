// Test support: a ropegrip-sil child process on a pty, and a host end that
// talks the protocol to it through that pty exactly as the studio does.
#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "ropegrip/firmware/ports/sil/fd_serial.hpp"
#include "ropegrip/protocol/framing.hpp"
#include "ropegrip/protocol/messages.hpp"

namespace ropegrip::firmware::sil::testing {

class SilProcess {
 public:
  explicit SilProcess(const std::vector<std::string>& args) {
    int out[2];
    if (pipe(out) != 0) throw std::runtime_error("pipe");
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork");
    if (pid_ == 0) {
      dup2(out[1], 1);
      close(out[0]);
      close(out[1]);
      std::vector<char*> argv;
      std::string exe = ROPEGRIP_SIL_PATH;
      argv.push_back(exe.data());
      std::vector<std::string> copy = args;
      for (std::string& a : copy) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(exe.c_str(), argv.data());
      _exit(127);
    }
    close(out[1]);
    stdout_fd_ = out[0];
  }
  ~SilProcess() {
    if (fd_ >= 0) close(fd_);
    if (stdout_fd_ >= 0) close(stdout_fd_);
    if (pid_ > 0) {
      // SIGTERM, and SIGKILL if it has not ended 10 s later: a test must
      // never hang on its child (and report it if it had to).
      kill(pid_, SIGTERM);
      int status = 0;
      for (int k = 0; k < 1000; ++k) {
        if (waitpid(pid_, &status, WNOHANG) == pid_) return;
        usleep(10000);
      }
      ADD_FAILURE() << "ropegrip-sil did not end on SIGTERM within 10 s; killed";
      kill(pid_, SIGKILL);
      waitpid(pid_, &status, 0);
    }
  }
  SilProcess(const SilProcess&) = delete;
  SilProcess& operator=(const SilProcess&) = delete;

  // The child has not exited (yet).
  bool running() {
    int status = 0;
    if (pid_ <= 0) return false;
    if (waitpid(pid_, &status, WNOHANG) == 0) return true;
    pid_ = -1;  // reaped
    return false;
  }

  // Reads "pty: PATH" from the child's stdout and opens PATH (raw, 8N1).
  std::string connect(int timeout_ms = 20000) {
    std::string line;
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (line.find('\n') == std::string::npos) {
      pollfd p{stdout_fd_, POLLIN, 0};
      const int left = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                            end - std::chrono::steady_clock::now())
                                            .count());
      if (left <= 0 || poll(&p, 1, left) <= 0) throw std::runtime_error("no pty line: " + line);
      char c[256];
      const ssize_t n = read(stdout_fd_, c, sizeof c);
      if (n <= 0) throw std::runtime_error("ropegrip-sil exited: " + line);
      line.append(c, static_cast<std::size_t>(n));
    }
    if (line.rfind("pty: ", 0) != 0) throw std::runtime_error("unexpected line: " + line);
    const std::string path = line.substr(5, line.find('\n') - 5);
    fd_ = open(path.c_str(), O_RDWR | O_NOCTTY);
    if (fd_ < 0) throw std::runtime_error("open " + path);
    make_raw(fd_);
    return path;
  }

  template <class M>
  std::uint16_t send(const M& m) {
    std::uint8_t frame[protocol::kMaxFrameBytes];
    const protocol::EncodeResult r = protocol::encode_message(m, tx_seq_, frame, sizeof frame);
    if (r.status != protocol::Status::kOk) throw std::runtime_error("encode");
    write_bytes(frame, r.size);
    return tx_seq_++;
  }
  void write_bytes(const std::uint8_t* data, std::size_t size) {
    std::size_t at = 0;
    while (at < size) {
      const ssize_t n = write(fd_, data + at, size - at);
      if (n <= 0) throw std::runtime_error("write to the pty failed");
      at += static_cast<std::size_t>(n);
    }
  }
  // Feeds received frames to on_frame until it returns true (then true) or
  // the timeout passes (false). Bytes after that frame wait for the next call.
  bool receive(const std::function<bool(const protocol::Frame&)>& on_frame,
               int timeout_ms = 30000) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (true) {
      while (backlog_at_ < backlog_.size()) {
        if (decoder_.push(backlog_[backlog_at_++]) == protocol::Status::kFrame &&
            on_frame(decoder_.frame()))
          return true;
      }
      backlog_.clear();
      backlog_at_ = 0;
      if (std::chrono::steady_clock::now() >= end) return false;
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 100) <= 0) continue;
      std::uint8_t buf[4096];
      const ssize_t n = read(fd_, buf, sizeof buf);
      if (n <= 0) return false;
      backlog_.assign(buf, buf + n);
    }
  }
  const protocol::DecoderCounters& counters() const { return decoder_.counters(); }

 private:
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  int fd_ = -1;
  std::uint16_t tx_seq_ = 0;
  std::uint8_t rx_buffer_[protocol::kMaxPayloadBytes] = {};
  protocol::FrameDecoder decoder_{rx_buffer_, sizeof rx_buffer_};
  std::vector<std::uint8_t> backlog_;
  std::size_t backlog_at_ = 0;
};

}  // namespace ropegrip::firmware::sil::testing
