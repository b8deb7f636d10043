// The SIL's serial line on a POSIX file descriptor pair: a pseudo-terminal
// (what the studio opens like a USB serial port) or stdin/stdout.
#pragma once

#include <csignal>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ropegrip/firmware/core/hal.hpp"

namespace ropegrip::firmware::sil {

// Non-blocking reads. Writes go to a bounded transmit queue flushed by
// flush(): like a UART nobody reads, whole frames are dropped (and counted)
// when it is full; with wait_for_reader, flush() blocks instead, so a run
// faster than real time never loses a frame to a slow reader.
class FdSerialPort : public core::SerialPort {
 public:
  FdSerialPort(int in_fd, int out_fd, bool wait_for_reader, std::size_t queue_bytes = 1 << 16);
  virtual ~FdSerialPort() = default;
  bool read_byte(std::uint8_t* out) override;
  void write(const std::uint8_t* data, std::size_t size) override;
  // Writes what the descriptor takes now (all of it, with wait_for_reader,
  // unless the abort flag is raised meanwhile: then the rest is dropped).
  // False once the descriptor failed (the reader went away for good).
  bool flush();
  // A flag (set by a signal handler) that ends a wait for the reader: a
  // reader that went away must not keep the SIL from exiting.
  void set_abort_flag(const volatile std::sig_atomic_t* flag) { abort_ = flag; }
  // Waits up to timeout_ms for input; true if some is waiting.
  bool wait_for_input(int timeout_ms);
  bool input_closed() const { return input_closed_; }
  std::uint64_t dropped_frames() const { return dropped_frames_; }
  std::uint64_t bytes_in() const { return bytes_in_; }
  std::uint64_t bytes_out() const { return bytes_out_; }

 private:
  void fill();
  int in_fd_;
  int out_fd_;
  bool wait_;
  std::size_t capacity_;
  std::vector<std::uint8_t> rx_;
  std::size_t rx_at_ = 0;
  std::vector<std::uint8_t> tx_;
  const volatile std::sig_atomic_t* abort_ = nullptr;
  bool input_closed_ = false;
  bool output_failed_ = false;
  std::uint64_t dropped_frames_ = 0;
  std::uint64_t bytes_in_ = 0;
  std::uint64_t bytes_out_ = 0;
};

// A pseudo-terminal in raw mode. The SIL keeps the slave side open itself,
// so a host may come and go without the line closing.
struct Pty {
  int master_fd = -1;
  int slave_fd = -1;
  std::string slave_path;
};
// Throws std::runtime_error with the failing call and errno text.
Pty open_raw_pty();
// Raw mode (no echo, no line editing, 8N1) on a terminal descriptor.
void make_raw(int fd);

}  // namespace ropegrip::firmware::sil
