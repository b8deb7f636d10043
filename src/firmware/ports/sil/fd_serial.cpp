#include "ropegrip/firmware/ports/sil/fd_serial.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace ropegrip::firmware::sil {
namespace {

std::runtime_error errno_error(const std::string& what) {
  return std::runtime_error(what + ": " + std::strerror(errno));
}

void set_nonblocking(int fd) {
  const int flags = fcntl(fd, F_GETFL);
  if (flags < 0 || fcntl(fd, F_SETFL, flags | O_NONBLOCK) < 0) throw errno_error("fcntl");
}

}  // namespace

FdSerialPort::FdSerialPort(int in_fd, int out_fd, bool wait_for_reader, std::size_t queue_bytes)
    : in_fd_(in_fd), out_fd_(out_fd), wait_(wait_for_reader), capacity_(queue_bytes) {
  set_nonblocking(in_fd_);
  if (out_fd_ != in_fd_) set_nonblocking(out_fd_);
  rx_.reserve(4096);
  tx_.reserve(capacity_);
}

void FdSerialPort::fill() {
  if (input_closed_) return;
  std::uint8_t buffer[4096];
  const ssize_t n = ::read(in_fd_, buffer, sizeof buffer);
  if (n > 0) {
    rx_.erase(rx_.begin(), rx_.begin() + static_cast<std::ptrdiff_t>(rx_at_));
    rx_at_ = 0;
    rx_.insert(rx_.end(), buffer, buffer + n);
    bytes_in_ += static_cast<std::uint64_t>(n);
  } else if (n == 0) {
    input_closed_ = true;  // end of file (stdio) — a pty master never reads 0
  } else if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
    input_closed_ = true;
  }
}

bool FdSerialPort::read_byte(std::uint8_t* out) {
  if (rx_at_ == rx_.size()) fill();
  if (rx_at_ == rx_.size()) return false;
  *out = rx_[rx_at_++];
  return true;
}

void FdSerialPort::write(const std::uint8_t* data, std::size_t size) {
  // Shutting down (the abort flag): what is not sent is not a link loss.
  if (abort_ != nullptr && *abort_ != 0 && wait_) return;
  if (tx_.size() + size > capacity_) {
    if (wait_ && (abort_ == nullptr || *abort_ == 0)) flush();
    if (tx_.size() + size > capacity_) {
      ++dropped_frames_;  // whole frames only: the stream stays decodable
      return;
    }
  }
  tx_.insert(tx_.end(), data, data + size);
}

bool FdSerialPort::flush() {
  std::size_t sent = 0;
  while (sent < tx_.size() && !output_failed_) {
    const ssize_t n = ::write(out_fd_, tx_.data() + sent, tx_.size() - sent);
    if (n > 0) {
      sent += static_cast<std::size_t>(n);
      bytes_out_ += static_cast<std::uint64_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      if (!wait_ || (abort_ != nullptr && *abort_ != 0)) break;
      pollfd p{out_fd_, POLLOUT, 0};
      (void)::poll(&p, 1, 100);
      continue;
    }
    output_failed_ = true;
  }
  tx_.erase(tx_.begin(), tx_.begin() + static_cast<std::ptrdiff_t>(sent));
  if (output_failed_) tx_.clear();
  return !output_failed_;
}

bool FdSerialPort::wait_for_input(int timeout_ms) {
  if (rx_at_ < rx_.size()) return true;
  if (input_closed_) return false;
  pollfd p{in_fd_, POLLIN, 0};
  return ::poll(&p, 1, timeout_ms) > 0 && (p.revents & POLLIN) != 0;
}

void make_raw(int fd) {
  termios t{};
  if (tcgetattr(fd, &t) != 0) throw errno_error("tcgetattr");
  cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;
  if (tcsetattr(fd, TCSANOW, &t) != 0) throw errno_error("tcsetattr");
}

Pty open_raw_pty() {
  Pty pty;
  pty.master_fd = posix_openpt(O_RDWR | O_NOCTTY);
  if (pty.master_fd < 0) throw errno_error("posix_openpt");
  if (grantpt(pty.master_fd) != 0) throw errno_error("grantpt");
  if (unlockpt(pty.master_fd) != 0) throw errno_error("unlockpt");
  const char* name = ptsname(pty.master_fd);
  if (name == nullptr) throw errno_error("ptsname");
  pty.slave_path = name;
  // Held open by the SIL: no EIO on the master while no host is attached,
  // and the raw mode set here stays until a host sets its own.
  pty.slave_fd = ::open(name, O_RDWR | O_NOCTTY);
  if (pty.slave_fd < 0) throw errno_error(std::string("open ") + name);
  make_raw(pty.slave_fd);
  make_raw(pty.master_fd);
  return pty;
}

}  // namespace ropegrip::firmware::sil
