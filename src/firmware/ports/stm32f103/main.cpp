// The STM32F103 image: bring the board up, pick the sensing tables, boot
// the core, then one loop. The SysTick handler only counts ticks; the loop
// runs core.control_tick() + link.after_tick() once per tick, link.poll()
// and the sensing's background work (bounded steps, docs/sensing.md §8) in
// between, so the core, the link and the table store live in one context
// (no locks). Only the UART ring and the tick count cross from handlers.
#include <cstdint>

#include "ropegrip/firmware/core/core_link.hpp"
#include "ropegrip/firmware/core/gripper_core.hpp"
#include "ropegrip/firmware/default_tables.hpp"
#include "ropegrip/firmware/ports/stm32f103/board.hpp"
#include "ropegrip/firmware/ports/stm32f103/devices.hpp"
#include "ropegrip/firmware/ports/stm32f103/flash.hpp"
#include "ropegrip/firmware/ports/stm32f103/gpio.hpp"
#include "ropegrip/firmware/ports/stm32f103/nvic.hpp"
#include "ropegrip/firmware/ports/stm32f103/port_hal.hpp"
#include "ropegrip/firmware/ports/stm32f103/startup.hpp"
#include "ropegrip/firmware/ports/stm32f103/table_store.hpp"
#include "ropegrip/sensing/sensing_tables.hpp"

namespace core = ropegrip::firmware::core;
namespace sensing = ropegrip::sensing;
namespace board = ropegrip::firmware::stm32f103::board;
namespace devices = ropegrip::firmware::stm32f103::devices;
using namespace ropegrip::firmware::stm32f103;

namespace {

// The large state in .bss, not on the 2 KB stack: the tables the core runs
// on and the staging copy an upload is parsed into (5.7 KB each).
sensing::SensingTables g_active_tables;
sensing::SensingTables g_staging_tables;
volatile std::uint16_t g_adc_samples[core::kFingerCount * board::kAdcScansAveraged];
volatile std::uint32_t g_ticks = 0;
UsartPort* g_serial = nullptr;

constexpr std::uint32_t kDbgSleep = 1u << 0;     // DBGMCU_CR: debug clocks on in sleep (WFI)
constexpr std::uint32_t kDbgIwdgStop = 1u << 8;  // watchdog frozen while the core is halted

std::uint32_t bus_address(const volatile void* p) {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(p));
}

ClockTree bring_up_clocks() {
  ClockTree tree = kTreeHse72;
  if (configure_clocks(devices::rcc(), devices::flash(), tree) == ClockStatus::kOk) return tree;
  tree = compute_clock_tree(kClockHsi64);  // no crystal: the HSI through the PLL
  if (configure_clocks(devices::rcc(), devices::flash(), tree) == ClockStatus::kOk) return tree;
  return compute_clock_tree(kClockHsi8);  // a failed attempt leaves the reset clock
}

// The sensing's fits in the tick's spare time, a step at a time (at most
// about 15 k instructions, 0.3 ms: a tick or a byte waits at most that
// long), until a tick or a byte is due; their results are due some updates
// later (docs/sensing.md §8). Not inlined: main's frame stays small; no
// UsartPort in its signature: cmake/stack-depth.py takes functions named
// after the ports for the targets of indirect calls.
__attribute__((noinline)) void run_background(core::GripperCore& gripper, std::uint32_t done) {
  while (g_ticks == done && !(g_serial != nullptr && g_serial->rx_pending()) &&
         gripper.background_step().work != sensing::FitWork::kNone) {
  }
}

}  // namespace

namespace ropegrip::firmware::stm32f103 {
// What the start-up found, for a debugger (`print ropegrip_diag`).
struct Diagnostics {
  ClockStatus clock = ClockStatus::kOk;
  std::uint32_t sysclk_hz = 0;
  BaudStatus baud = BaudStatus::kOk;
  AdcStatus adc = AdcStatus::kOk;
  IwdgStatus watchdog = IwdgStatus::kOk;
  bool stored_committed = false;  // the table area holds a committed upload
  sensing::TablesStatus stored_tables = sensing::TablesStatus::kOk;  // kOk: the upload runs
  std::uint32_t reset_csr = 0;
  // Updated about once a second:
  std::uint32_t missed_ticks = 0;   // ticks the loop was too busy to take
  std::uint32_t step_overruns = 0;  // STEP bursts that found the last one running
  std::uint32_t late_fits = 0;      // sensing results the background did not finish in time
  UsartCounters uart;               // receive overflows/errors, dropped frames
  std::uint32_t stack_peak_bytes = 0;
};
}  // namespace ropegrip::firmware::stm32f103

ropegrip::firmware::stm32f103::Diagnostics ropegrip_diag;

extern "C" void SysTick_Handler() {
  g_ticks = g_ticks + 1;
}
extern "C" void USART1_IRQHandler() {
  if (g_serial != nullptr) g_serial->on_interrupt();
}

int main() {
  RccRegs& rcc = devices::rcc();
  const ResetCause reset = read_and_clear_reset_cause(rcc);
  ropegrip_diag.reset_csr = reset.csr;
  devices::scb().VTOR = board::kFlashBase;
  devices::dbgmcu_cr() = devices::dbgmcu_cr() | kDbgSleep | kDbgIwdgStop;

  const ClockTree tree = bring_up_clocks();
  ropegrip_diag.clock = tree.status;
  ropegrip_diag.sysclk_hz = tree.sysclk_hz;
  enable_peripheral_clocks(rcc);

  // Outputs at their safe level before they become outputs: driver off,
  // DIR low, LED off.
  GpioRegs& gpioa = devices::gpioa();
  GpioRegs& gpiob = devices::gpiob();
  GpioRegs& gpioc = devices::gpioc();
  write_pin(gpiob, board::kEnablePin, board::kEnableActiveLow);
  configure_pin(gpiob, board::kEnablePin, PinMode::kOutput2MHz);
  write_pin(gpiob, board::kDirPin, false);
  configure_pin(gpiob, board::kDirPin, PinMode::kOutput2MHz);
  write_pin(gpioc, board::kLedPin, true);
  configure_pin(gpioc, board::kLedPin, PinMode::kOutput2MHz);
  configure_pin(gpiob, board::kHomePin,
                board::kHomeActiveLow ? PinMode::kInputPullUp : PinMode::kInputPullDown);
  for (const int pin : board::kAdcPins) configure_pin(gpioa, pin, PinMode::kAnalog);
  configure_pin(gpioa, board::kUsartRxPin, PinMode::kInputPullUp);  // idles high unplugged

  ropegrip_diag.watchdog = start_iwdg(devices::iwdg(), board::kWatchdog);

  static MicrosClock micros(devices::tim2(), devices::tim3());
  micros.start(tree.tim2_hz);

  static StepTimer step(devices::tim1(), gpiob, board::kDirPin);
  StepConfig step_config = board::kStepConfig;
  step_config.timer_hz = tree.tim1_hz;
  step.init(step_config);
  configure_pin(gpioa, board::kStepPin, PinMode::kAltOutput50MHz);  // TIM1 holds it low

  static AdcScanner adc(devices::adc1(), devices::dma1().channel[0]);
  ropegrip_diag.adc =
      adc.start(board::kAdcSequence, g_adc_samples, sizeof g_adc_samples / sizeof g_adc_samples[0],
                bus_address(&devices::adc1().DR), bus_address(g_adc_samples));

  static UsartPort serial(devices::usart1());
  ropegrip_diag.baud = serial.configure(tree.pclk2_hz, board::kBaud);
  if (ropegrip_diag.baud != BaudStatus::kOk)
    ropegrip_diag.baud = serial.configure(tree.pclk2_hz, board::kFallbackBaud);
  configure_pin(gpioa, board::kUsartTxPin, PinMode::kAltOutput50MHz);
  g_serial = &serial;
  nvic_set_priority(devices::nvic(), irq::kUsart1, board::kUsartPriority);
  nvic_enable(devices::nvic(), irq::kUsart1);

  // The tables: a stored upload if it parses and checks out, else the
  // built-in ones (the paper preset's).
  static FlashController table_flash(
      devices::flash(), reinterpret_cast<volatile std::uint16_t*>(board::kTableAreaBase),
      board::kTableAreaBase, board::kTableAreaBytes);
  static FlashTableStore store(table_flash);
  // Only a committed upload: one that was cut off, refused or never
  // committed (begin() erased the marker) falls back to the built-in tables.
  ropegrip_diag.stored_committed = store.committed();
  ropegrip_diag.stored_tables = ropegrip_diag.stored_committed
                                    ? sensing::parse_tables(store.data(), store.capacity(),
                                                            &g_staging_tables, &g_active_tables)
                                          .status
                                    : sensing::TablesStatus::kTooShort;
  if (ropegrip_diag.stored_tables != sensing::TablesStatus::kOk)
    g_active_tables = ropegrip::firmware::kDefaultTables;

  PortHalParts parts;
  parts.step = &step;
  parts.adc = adc.running() ? &adc : nullptr;
  parts.clock = &micros;
  parts.iwdg = &devices::iwdg();
  parts.enable = {&gpiob, board::kEnablePin, board::kEnableActiveLow};
  parts.home = {&gpiob, board::kHomePin, board::kHomeActiveLow};
  parts.home_debounce_ticks = board::kHomeDebounceTicks;
  parts.watchdog_reset_at_boot = reset.independent_watchdog;
  static PortHal hal(parts);
  static const core::CoreParams params{};  // not a temporary on main's 256-byte frame
  static core::GripperCore gripper(hal, params);
  static core::CoreLink link(gripper, serial, board::kTelemetryEveryTicks,
                             core::TableUpload{&store, &g_staging_tables, &g_active_tables});
  gripper.boot(g_active_tables);

  set_systick_priority(devices::scb(), board::kSysTickPriority);
  start_systick(devices::systick(), tree.hclk_hz, board::kTickHz);

  std::uint32_t done = g_ticks;
  for (;;) {
    const std::uint32_t ticks = g_ticks;
    if (ticks != done) {
      ropegrip_diag.missed_ticks += ticks - done - 1;  // ticks that found the loop busy
      done = ticks;
      hal.sample_inputs();
      gripper.control_tick();
      link.after_tick(hal.now_us());
      // LED: on in the safe state, else blinking at 1 Hz.
      const bool fault = gripper.state() == core::State::kFault;
      write_pin(gpioc, board::kLedPin, !(fault || (ticks / 500) % 2 == 0));
      if (ticks % 1024 == 0) {
        ropegrip_diag.step_overruns = step.overruns();
        ropegrip_diag.late_fits = gripper.sensing().late_results();
        ropegrip_diag.uart = serial.counters();
        ropegrip_diag.stack_peak_bytes = stack_peak_bytes();
      }
    }
    link.poll(64);
    run_background(gripper, done);
    // Sleep until the next interrupt unless work is waiting. With PRIMASK
    // set, an interrupt pending since the check still wakes the WFI.
    __asm__ volatile("cpsid i" ::: "memory");
    if (g_ticks == done && !serial.rx_pending() && !gripper.sensing().background_waiting())
      __asm__ volatile("wfi");
    __asm__ volatile("cpsie i" ::: "memory");
  }
}
