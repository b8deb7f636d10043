// The firmware core's view of the hardware (DESIGN.md §4), modm style: a
// port implements this small interface once (stm32f103, sil, qemu, the
// tests' fake). No heap, no RTTI needed; the destructor is protected and
// non-virtual so that no deleting destructor (operator delete) is emitted.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ropegrip/sensing/finger_sensing.hpp"

namespace ropegrip::firmware::core {

inline constexpr int kFingerCount = sensing::kFingerCount;

class Hal {
 public:
  // Stepper driver enable. Off: the port emits no more step pulses.
  virtual void set_motor_enabled(bool on) = 0;
  // Called once per control tick while the motor runs: the absolute
  // microstep position the drive must reach by the end of this tick. The
  // STEP timer port sets DIR from the sign of the change and spreads |change|
  // pulses evenly over the tick. Not called in the safe state.
  virtual void command_position(std::int32_t microsteps) = 0;
  // The angle-sensor ADC code of each finger for this tick.
  virtual void read_adc(std::uint16_t (&codes)[kFingerCount]) = 0;
  // Free-running microsecond clock (wraps).
  virtual std::uint32_t now_us() = 0;
  virtual void kick_watchdog() = 0;
  // The last reset was caused by the (independent) watchdog.
  virtual bool watchdog_reset_at_boot() = 0;
  // The open-limit (home) switch is closed: the drive is at its open end.
  // Homing drives open until it closes and calls that position 0.
  virtual bool open_limit_active() = 0;

 protected:
  ~Hal() = default;
};

// The host link (UART / pty / TCP chardev): non-blocking, byte-oriented.
class SerialPort {
 public:
  // One received byte into *out, or false when none is waiting.
  virtual bool read_byte(std::uint8_t* out) = 0;
  // Queue bytes for sending (the port polls or buffers; may drop when full).
  virtual void write(const std::uint8_t* data, std::size_t size) = 0;

 protected:
  ~SerialPort() = default;
};

// Where an uploaded sensing-table blob is assembled (RAM on the host, a
// reserved flash area on the STM32 so it survives a reset). The blob must be
// readable in place (memory-mapped) once written.
class TableStore {
 public:
  virtual std::size_t capacity() const = 0;
  // Starts a new upload of total_bytes (erases what a port must erase);
  // false if it cannot hold that many.
  virtual bool begin(std::size_t total_bytes) = 0;
  // Bytes [offset, offset + size) of the blob; chunks arrive in order.
  virtual bool write(std::size_t offset, const std::uint8_t* data, std::size_t size) = 0;
  // Flushes a partly filled write unit after the last chunk.
  virtual bool finish() = 0;
  // The finished blob passed every check: keep it for the next boot. Until
  // then, and from the next begin(), committed() is false, so a reset never
  // boots a half-written or refused upload.
  virtual bool commit() = 0;
  virtual bool committed() const = 0;
  virtual const std::uint8_t* data() const = 0;

 protected:
  ~TableStore() = default;
};

}  // namespace ropegrip::firmware::core
