// qemu-system-arm running the QEMU image (docs/qemu.md §3), as the harness's
// byte stream: USART1 on a TCP chardev (binary-safe) that QEMU serves on a
// free loopback port and waits on before the guest starts; the semihosting
// console (QEMU's stdout and stderr) is collected as it comes, so QEMU never
// blocks on a full pipe. The destructor kills QEMU if it still runs, and
// QEMU dies with the harness (PR_SET_PDEATHSIG) if the harness is killed.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

#include "ropegrip/firmware/ports/qemu/harness.hpp"

namespace ropegrip::firmware::qemu::harness {

struct QemuOptions {
  std::string qemu = "qemu-system-arm";
  std::string elf;
  bool echo_console = false;  // print the firmware's console lines as they come
};

// The command line for `port` (also printed by the harness).
std::vector<std::string> qemu_command(const QemuOptions& options, int port);

class QemuProcess final : public ByteStream {
 public:
  // Starts QEMU and connects; HarnessError if it cannot (the console says why).
  QemuProcess(const QemuOptions& options, Clock::time_point deadline);
  ~QemuProcess() override;
  QemuProcess(const QemuProcess&) = delete;
  QemuProcess& operator=(const QemuProcess&) = delete;

  void write(const std::uint8_t* data, std::size_t size) override;
  void read_some(std::vector<std::uint8_t>* out, Clock::time_point deadline,
                 const std::string& what) override;

  // Waits for QEMU to end by itself (the image exits once the plant is
  // quiet); returns its exit status, or HarnessError at the deadline.
  int wait_exit(Clock::time_point deadline);
  const std::string& console() const { return console_; }
  int port() const { return port_; }
  double boot_s() const { return boot_s_; }

 private:
  bool start(const QemuOptions& options, Clock::time_point deadline);  // false: port taken
  void pump_console(int timeout_ms);  // reads what the console has (waits up to timeout_ms)
  bool reap(int* status);             // true if QEMU has exited
  void kill_qemu();

  QemuOptions options_;
  pid_t pid_ = -1;
  int console_fd_ = -1;
  int socket_fd_ = -1;
  int port_ = 0;
  bool exited_ = false;
  int exit_status_ = -1;
  std::string console_;
  std::size_t echoed_ = 0;
  double boot_s_ = 0.0;
};

}  // namespace ropegrip::firmware::qemu::harness
