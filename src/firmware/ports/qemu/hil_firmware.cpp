#include "ropegrip/firmware/ports/qemu/hil_firmware.hpp"

#include <cmath>

namespace ropegrip::firmware::qemu {

core::CoreParams paper_core_params(const sensing::SensingTables& tables) {
  // In float: one product of two floats rounds as sil::core_params' double
  // product cast to float does, and no double arithmetic lands in the image.
  const float per_mm = tables.microsteps_per_mm;
  core::CoreParams p;
  p.control_period_s = kPaperControlPeriodS;
  p.max_speed_steps_per_s = kPaperClosingSpeedMmPerS * per_mm;
  p.acceleration_steps_per_s2 = kPaperAccelerationMmPerS2 * per_mm;
  p.max_travel_microsteps = static_cast<std::int32_t>(std::floor(kPaperMaxTravelMm * per_mm));
  return p;
}

HilFirmware::HilFirmware(core::SerialPort& port, const sensing::SensingTables& tables,
                         const core::CoreParams& params, std::uint16_t telemetry_every)
    : tables_(tables),
      tap_(port),
      core_(hal_, params),
      link_(core_, tap_, telemetry_every, core::TableUpload{}, &hal_) {}

bool HilFirmware::poll(int max_bytes) {
  for (int i = 0; i < max_bytes; ++i) {
    tap_.took = false;
    link_.poll(1);
    if (!tap_.took) return false;  // nothing waiting
    if (hal_.take_sample()) {
      run_tick();
      return true;
    }
  }
  return false;
}

void HilFirmware::run_tick() {
  if (!booted_) {
    // The first sample carries the clock and the switch the boot reads.
    core_.boot(tables_);
    booted_ = true;
  }
  // The control tick, then all of the sensing's background work before the
  // answer: its results are due at a fixed later update (docs/sensing.md
  // §8), so the image computes what the SIL does bit for bit; and the host
  // sends nothing while the image works, so no UART interrupt falls into a
  // measured window.
  core_.tick();
  ++ticks_;
  const std::uint32_t now = hal_.now_us();
  link_.after_tick(now);
  protocol::HilStepPosition step;
  step.time_us = now;
  step.microsteps = hal_.position();
  link_.send(step);
}

}  // namespace ropegrip::firmware::qemu
