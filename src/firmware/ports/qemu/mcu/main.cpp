// ropegrip-qemu.elf: the firmware core on QEMU's stm32vldiscovery with the
// plant on the host, in lock-step over USART1 (docs/qemu.md). SysTick
// (24 MHz core clock, free-running) times every sensing update; the
// semihosting console gets the state changes and, when the plant goes
// quiet, the figures, and QEMU's exit code tells how the run ended.
#include <cstdint>

#include "board.hpp"
#include "ropegrip/firmware/core/gripper_core.hpp"
#include "ropegrip/firmware/default_tables.hpp"
#include "ropegrip/firmware/ports/qemu/count_histogram.hpp"
#include "ropegrip/firmware/ports/qemu/hil_firmware.hpp"
#include "ropegrip/firmware/ports/qemu/usart.hpp"
#include "semihosting.hpp"
#include "startup.hpp"

extern "C" {
extern std::uint32_t __flash_end[];
extern std::uint32_t __bss_end[];
void SysTick_Handler();
void USART1_IRQHandler();
}

namespace ropegrip::firmware::qemu {
namespace {

namespace semi = semihosting;

// After the first sample, this long without one means the plant is done.
constexpr std::uint32_t kQuietExitMs = 2000;
// Before it, the host gets this long to start the plant.
constexpr std::uint32_t kNoPlantExitMs = 120'000;
constexpr std::uint32_t kCountsPerMs = board::kCoreClockHz / 1000;

volatile std::uint32_t g_systick_wraps = 0;
QemuUsart g_usart(board::usart1());

// SysTick as a 64-bit count of core-clock cycles (it wraps every 0.7 s and
// its interrupt counts the wraps).
std::uint64_t now_counts() {
  std::uint32_t wraps = 0;
  std::uint32_t value = 0;
  do {
    wraps = g_systick_wraps;
    value = board::systick().cvr;
  } while (wraps != g_systick_wraps);
  return (static_cast<std::uint64_t>(wraps) << 24) + (board::kSysTickMax - value);
}

// Sensing updates by what the gripper was doing (after the update): the
// drive still (baseline, holding), moving with no finger in contact, and
// with a contact.
enum Phase : std::uint32_t { kStill = 0, kMoving = 1, kContact = 2, kPhases = 3 };

// The background work (docs/sensing.md §8) by kind (sensing::FitWork less
// kNone): its steps, and its jobs (a job's steps summed).
constexpr std::uint32_t kWorkKinds = 3;

// Zero-initialised, so in .bss (an object with a vtable pointer would put
// its whole 1 KB in .data, and a copy of it in flash).
CountHistogram g_counts;
CountRange g_phase[kPhases];
CountRange g_work_steps[kWorkKinds];
CountRange g_work_jobs[kWorkKinds];
// A location fit's or a read-out's result is due kFitLatencyUpdates (2)
// after the update that asks for it: on a board the two ticks must hold
// that update, the job and the next update. Their sum, net, a job.
CountRange g_two_ticks;

// SysTick counts across GripperSensing::update, the window the core's probe
// brackets; a window a SysTick wrap interrupted is left out.
class SensingTimer final : public core::SensingProbe {
 public:
  void attach(const core::GripperCore* core) { core_ = core; }
  void before_sensing() override {
    wraps_ = g_systick_wraps;
    start_ = board::systick().cvr;
  }
  void after_sensing() override {
    const std::uint32_t end = board::systick().cvr;
    if (g_systick_wraps != wraps_ || end > start_) {
      ++interrupted_;
      return;
    }
    const std::uint32_t counts = start_ - end;
    g_counts.add(counts);
    const std::uint32_t net = counts > overhead_ ? counts - overhead_ : 0;
    if (two_ticks_pending_) g_two_ticks.add(two_ticks_ + net);
    two_ticks_pending_ = false;
    last_update_net_ = net;
    if (core_ == nullptr) return;
    const sensing::GripperSensing& s = core_->sensing();
    bool contact = false;
    for (int i = 0; i < core::kFingerCount; ++i) contact = contact || s.finger(i).contact;
    g_phase[contact ? kContact : s.drive().moving() ? kMoving : kStill].add(counts);
  }
  void before_background() override { before_sensing(); }
  void after_background(const sensing::BackgroundStep& step) override {
    const std::uint32_t end = board::systick().cvr;
    if (step.work == sensing::FitWork::kNone) return;  // nothing waited
    const auto kind = static_cast<std::uint32_t>(step.work) - 1;
    if (g_systick_wraps != wraps_ || end > start_) {
      ++interrupted_;
      job_cut_[kind] = true;
    } else {
      const std::uint32_t counts = start_ - end;
      g_work_steps[kind].add(counts);
      job_counts_[kind] += counts > overhead_ ? counts - overhead_ : 0;
    }
    if (!step.finished) return;
    if (!job_cut_[kind]) g_work_jobs[kind].add(job_counts_[kind]);
    if (step.work != sensing::FitWork::kObjectSweep && !job_cut_[kind]) {
      two_ticks_pending_ = true;
      two_ticks_ = last_update_net_ + job_counts_[kind];
    }
    job_counts_[kind] = 0;
    job_cut_[kind] = false;
  }
  std::uint32_t interrupted() const { return interrupted_; }
  void set_overhead(std::uint32_t counts) { overhead_ = counts; }

 private:
  const core::GripperCore* core_ = nullptr;
  std::uint32_t wraps_ = 0;
  std::uint32_t start_ = 0;
  std::uint32_t interrupted_ = 0;
  std::uint32_t overhead_ = 0;
  std::uint32_t job_counts_[kWorkKinds] = {};  // the running job's steps so far, net
  bool job_cut_[kWorkKinds] = {};              // a step of it was cut by a wrap
  std::uint32_t last_update_net_ = 0;          // the last update, net
  bool two_ticks_pending_ = false;             // the next update closes a two-tick window
  std::uint32_t two_ticks_ = 0;
};

SensingTimer g_timer;

// The window with nothing in it: the probe's own cost, in counts.
std::uint32_t probe_overhead_counts() {
  std::uint32_t least = 0xFFFF'FFFFu;
  for (int i = 0; i < 16; ++i) {
    core::SensingProbe& probe = g_timer;
    const std::uint32_t wraps = g_systick_wraps;
    const std::uint32_t start = board::systick().cvr;
    probe.before_sensing();
    probe.after_sensing();
    const std::uint32_t end = board::systick().cvr;
    if (wraps == g_systick_wraps && end <= start && start - end < least) least = start - end;
  }
  g_counts.reset();  // the calibration windows are no sensing updates
  return least == 0xFFFF'FFFFu ? 0 : least;
}

// A loop of exactly 2 × 12,000 instructions (subs, bne), timed: 576 counts
// if SysTick counts instructions as -icount shift=0 promises.
constexpr std::uint32_t kCalibrationInstructions = 24'000;
std::uint32_t calibration_counts() {
  std::uint32_t least = 0xFFFF'FFFFu;
  for (int i = 0; i < 4; ++i) {
    std::uint32_t n = kCalibrationInstructions / 2;
    const std::uint32_t wraps = g_systick_wraps;
    const std::uint32_t start = board::systick().cvr;
    asm volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
    const std::uint32_t end = board::systick().cvr;
    if (wraps == g_systick_wraps && end <= start && start - end < least) least = start - end;
  }
  return least == 0xFFFF'FFFFu ? 0 : least;
}

std::uint32_t address(const void* p) {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(p));
}

std::uint32_t net(std::uint32_t counts, std::uint32_t overhead) {
  return counts > overhead ? counts - overhead : 0;
}

// Instructions of a window, the probe's overhead taken off.
std::uint32_t instructions(std::uint32_t counts, std::uint32_t overhead) {
  return instructions_from_counts(net(counts, overhead));
}

void report_and_exit(const HilFirmware& fw, std::uint32_t overhead, std::uint32_t calibration,
                     int code) {
  const CountHistogram& h = g_counts;
  const core::CoreLink& link = fw.link();
  const UsartCounters& u = g_usart.counters();
  const std::uint32_t stack_used = startup::stack_used_bytes();
  if (code == startup::kExitOk && stack_used >= startup::stack_bytes()) code = startup::kExitStack;
  if (code == startup::kExitOk &&
      (link.tx_failures() != 0 || u.tx_timeouts != 0 || u.rx_overflows != 0 || u.rx_errors != 0))
    code = startup::kExitLink;
  // 2,000 instructions (the target) are 48 counts.
  const std::uint32_t target_counts = 2000u * (board::kCoreClockHz / 1000u) / 1'000'000u;
  semi::Line line;
  line << "ropegrip-qemu: stats ticks=" << fw.ticks() << " sensing_updates=" << h.count()
       << " interrupted=" << g_timer.interrupted() << " overhead_counts=" << overhead
       << " calibration_counts=" << calibration
       << " calibration_instructions=" << kCalibrationInstructions
       << " saturated=" << static_cast<std::uint32_t>(h.saturated() ? 1 : 0);
  line.end();
  line << "ropegrip-qemu: stats counts_min=" << h.min() << " counts_median=" << h.median()
       << " counts_p90=" << h.percentile(90) << " counts_p99=" << h.percentile(99)
       << " counts_max=" << h.max() << " over_2000=" << h.count_above(target_counts + overhead);
  line.end();
  line << "ropegrip-qemu: stats instructions_min=" << instructions(h.min(), overhead)
       << " instructions_median=" << instructions(h.median(), overhead)
       << " instructions_p90=" << instructions(h.percentile(90), overhead)
       << " instructions_p99=" << instructions(h.percentile(99), overhead)
       << " instructions_max=" << instructions(h.max(), overhead);
  line.end();
  const char* names[kPhases] = {"still", "moving", "contact"};
  for (std::uint32_t ph = 0; ph < kPhases; ++ph) {
    const CountRange& r = g_phase[ph];
    line << "ropegrip-qemu: stats " << names[ph] << "_updates=" << r.count() << " " << names[ph]
         << "_min=" << instructions(r.min(), overhead) << " " << names[ph]
         << "_mean=" << instructions(r.mean(), overhead) << " " << names[ph]
         << "_max=" << instructions(r.max(), overhead);
    line.end();
  }
  // The background's steps (overhead off each) and its jobs (the sums of
  // their steps, net already).
  const char* kinds[kWorkKinds] = {"location_fit", "readout", "object_sweep"};
  for (std::uint32_t k = 0; k < kWorkKinds; ++k) {
    const CountRange& st = g_work_steps[k];
    const CountRange& jb = g_work_jobs[k];
    line << "ropegrip-qemu: stats " << kinds[k] << "_steps=" << st.count() << " " << kinds[k]
         << "_step_mean=" << instructions(st.mean(), overhead) << " " << kinds[k]
         << "_step_max=" << instructions(st.max(), overhead) << " " << kinds[k]
         << "_jobs=" << jb.count() << " " << kinds[k]
         << "_job_mean=" << instructions_from_counts(jb.mean()) << " " << kinds[k]
         << "_job_max=" << instructions_from_counts(jb.max());
    line.end();
  }
  line << "ropegrip-qemu: stats two_ticks_jobs=" << g_two_ticks.count()
       << " two_ticks_mean=" << instructions_from_counts(g_two_ticks.mean())
       << " two_ticks_max=" << instructions_from_counts(g_two_ticks.max());
  line.end();
  line << "ropegrip-qemu: stats late_results=" << fw.core().sensing().late_results();
  line.end();
  line << "ropegrip-qemu: stats flash_bytes=" << (address(__flash_end) - 0x0800'0000u)
       << " ram_static_bytes=" << (address(__bss_end) - 0x2000'0000u)
       << " stack_bytes=" << startup::stack_bytes() << " stack_used_bytes=" << stack_used;
  line.end();
  line << "ropegrip-qemu: stats rx_bytes=" << fw.bytes_in() << " tx_bytes=" << u.bytes_out
       << " decoder_errors=" << link.counters().errors() << " tx_failures=" << link.tx_failures()
       << " tx_timeouts=" << u.tx_timeouts << " rx_overflows=" << u.rx_overflows
       << " rx_errors=" << u.rx_errors << " exit=" << static_cast<std::uint32_t>(code);
  line.end();
  semi::exit(code);
}

void log_state(const core::GripperCore& core, core::State was, std::uint32_t time_us) {
  semi::Line line;
  line << "ropegrip-qemu: t=" << time_us / 1000 << " ms " << core::to_string(was) << " -> "
       << core::to_string(core.state());
  if (core.state() == core::State::kFault)
    line << " (fault " << static_cast<std::uint32_t>(core.fault()) << ", "
         << core::to_string(core.fault()) << ")";
  line.end();
}

int run() {
  // A board needs these clocks and pins; QEMU accepts the writes and ignores them.
  board::rcc_apb2enr() = board::rcc_apb2enr() | board::kApb2EnIopa | board::kApb2EnUsart1;
  board::gpioa_crh() = (board::gpioa_crh() & ~0x0000'0FF0u) | 0x0000'04A0u;

  board::SysTickRegisters& st = board::systick();
  st.rvr = board::kSysTickMax;
  st.cvr = 0;
  st.csr = board::kSysTickEnable | board::kSysTickInterrupt | board::kSysTickCoreClock;

  // ropegrip-qemu-paper-method.elf runs the paper method too (its cost,
  // docs/qemu.md §4); the image the harness checks by default does not, as
  // no port does.
  static HilFirmware fw(g_usart, kDefaultTables, [] {
    core::CoreParams p = paper_core_params(kDefaultTables);
    p.paper_method = ROPEGRIP_QEMU_PAPER_METHOD != 0;
    return p;
  }());
  const std::uint32_t calibration = calibration_counts();
  const std::uint32_t overhead = probe_overhead_counts();
  g_timer.set_overhead(overhead);
  g_timer.attach(&fw.core());
  fw.core().set_sensing_probe(&g_timer);

  if (!g_usart.enable(board::kPclk2Hz, board::kBaud)) {
    semi::write0("ropegrip-qemu: USART1 divisor out of range\n");
    return startup::kExitSetup;
  }
  board::nvic_enable(board::kUsart1Irq);
  {
    semi::Line line;
    line << "ropegrip-qemu: " << core::kFirmwareVersion << " ready on USART1; flash "
         << (address(__flash_end) - 0x0800'0000u) << " B, RAM "
         << (address(__bss_end) - 0x2000'0000u) << " B + " << startup::stack_bytes() << " B stack";
    line.end();
  }
  fw.send_banner();

  std::uint64_t last_sample = now_counts();
  core::State state = fw.core().state();
  for (;;) {
    if (fw.poll(64)) {
      last_sample = now_counts();
      if (fw.ticks() == 1) {
        semi::Line line;
        line << "ropegrip-qemu: first sample, booted: " << core::to_string(fw.core().state());
        line.end();
      } else if (fw.core().state() != state) {
        log_state(fw.core(), state, fw.hal().sample().time_us);
      }
      state = fw.core().state();
      continue;
    }
    board::disable_interrupts();
    if (g_usart.rx_empty()) board::wait_for_interrupt();  // wakes on RX or a SysTick wrap
    board::enable_interrupts();
    const std::uint64_t quiet_ms = (now_counts() - last_sample) / kCountsPerMs;
    if (fw.booted() && quiet_ms >= kQuietExitMs)
      report_and_exit(fw, overhead, calibration, startup::kExitOk);
    if (!fw.booted() && quiet_ms >= kNoPlantExitMs) {
      semi::write0("ropegrip-qemu: no sensor sample from the plant\n");
      report_and_exit(fw, overhead, calibration, startup::kExitNoPlant);
    }
  }
}

}  // namespace
}  // namespace ropegrip::firmware::qemu

extern "C" {
void SysTick_Handler() {
  ropegrip::firmware::qemu::g_systick_wraps = ropegrip::firmware::qemu::g_systick_wraps + 1;
}
void USART1_IRQHandler() {
  ropegrip::firmware::qemu::g_usart.on_interrupt();
}
}

int ropegrip::firmware::qemu::startup::application() {
  return ropegrip::firmware::qemu::run();
}
