// The QEMU image's application, portable (docs/qemu.md §2): the firmware core
// and its link over one serial port, run in lock-step with the plant on the
// host. Each hil_sensor_sample runs exactly one control tick, then the tick's
// events and telemetry go out and, last, a hil_step_position with the drive
// position (every tick, in the fault state too, so the plant never waits
// forever). The ARM image (src/firmware/ports/qemu/mcu) wraps it with the
// UART, SysTick and semihosting; the harness's tests run it on the host.
#pragma once

#include <cstdint>

#include "ropegrip/firmware/core/core_link.hpp"
#include "ropegrip/firmware/core/gripper_core.hpp"
#include "ropegrip/firmware/core/hal.hpp"
#include "ropegrip/firmware/ports/qemu/hil_hal.hpp"
#include "ropegrip/sensing/sensing_tables.hpp"

namespace ropegrip::firmware::qemu {

// Telemetry period the image boots with (ticks); the host may change it
// (parameter 8, telemetry_every_ticks).
inline constexpr std::uint16_t kDefaultTelemetryEvery = 10;

// The paper preset's drive and timing, which the QEMU image has no config
// file to read: what sil::core_params(paper preset) gives, with the
// microstep scale from the tables (the harness checks both agree over the
// wire). control 1 kHz; closing 10 mm/s, 200 mm/s², 27 mm of travel.
inline constexpr float kPaperControlPeriodS = 1e-3f;
inline constexpr float kPaperClosingSpeedMmPerS = 10.0f;
inline constexpr float kPaperAccelerationMmPerS2 = 200.0f;
inline constexpr float kPaperMaxTravelMm = 27.0f;
core::CoreParams paper_core_params(const sensing::SensingTables& tables);

class HilFirmware {
 public:
  // `port` and `tables` must outlive it. Nothing is sent until send_banner().
  HilFirmware(core::SerialPort& port, const sensing::SensingTables& tables,
              const core::CoreParams& params,
              std::uint16_t telemetry_every = kDefaultTelemetryEvery);
  HilFirmware(const HilFirmware&) = delete;
  HilFirmware& operator=(const HilFirmware&) = delete;

  // The unsolicited hello that tells the host the line is up.
  void send_banner() { link_.send_hello(); }
  // Takes up to max_bytes received bytes, stopping right after a sensor
  // sample; for a sample: boots the core on the first one, then one tick,
  // its events and telemetry, and the step position. True if a tick ran.
  bool poll(int max_bytes);

  core::GripperCore& core() { return core_; }
  const core::GripperCore& core() const { return core_; }
  const core::CoreLink& link() const { return link_; }
  const HilHal& hal() const { return hal_; }
  bool booted() const { return booted_; }
  std::uint32_t ticks() const { return ticks_; }
  std::uint32_t bytes_in() const { return tap_.bytes_in; }

 private:
  // Tells poll() whether the link took a byte.
  struct PortTap final : core::SerialPort {
    explicit PortTap(core::SerialPort& port) : inner(port) {}
    bool read_byte(std::uint8_t* out) override {
      took = inner.read_byte(out);
      if (took) ++bytes_in;
      return took;
    }
    void write(const std::uint8_t* data, std::size_t size) override { inner.write(data, size); }
    core::SerialPort& inner;
    bool took = false;
    std::uint32_t bytes_in = 0;
  };
  void run_tick();

  const sensing::SensingTables& tables_;
  PortTap tap_;
  HilHal hal_;
  core::GripperCore core_;
  core::CoreLink link_;
  bool booted_ = false;
  std::uint32_t ticks_ = 0;
};

}  // namespace ropegrip::firmware::qemu
