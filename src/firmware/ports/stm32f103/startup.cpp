// Start-up of the STM32F103 image: the vector table (PM0056 §2.3.4, RM0008
// table 63), the reset handler (stack paint, .data copy, .bss zero, static
// constructors, main) and the fault path. No C library start-up files
// (-nostartfiles); symbols come from stm32f103c8.ld.
#include "ropegrip/firmware/ports/stm32f103/startup.hpp"

#include <cstdint>

#include "ropegrip/firmware/ports/stm32f103/board.hpp"
#include "ropegrip/firmware/ports/stm32f103/devices.hpp"
#include "ropegrip/firmware/ports/stm32f103/gpio.hpp"

namespace board = ropegrip::firmware::stm32f103::board;
namespace devices = ropegrip::firmware::stm32f103::devices;
namespace stm = ropegrip::firmware::stm32f103;

extern "C" {
// From the linker script.
extern std::uint32_t __stack_start[];
extern std::uint32_t __stack_end[];
extern std::uint32_t __data_start[];
extern std::uint32_t __data_end[];
extern const std::uint32_t __data_load[];
extern std::uint32_t __bss_start[];
extern std::uint32_t __bss_end[];
using InitFunction = void (*)();
extern InitFunction __preinit_array_start[];
extern InitFunction __preinit_array_end[];
extern InitFunction __init_array_start[];
extern InitFunction __init_array_end[];

int main();

[[noreturn]] void Reset_Handler();
void Default_Handler();
void HardFault_Handler();
[[noreturn]] void ropegrip_fault(const std::uint32_t* frame, std::uint32_t kind);

// Weak: the image defines the ones it uses.
#define ROPEGRIP_WEAK_HANDLER(name) void name() __attribute__((weak, alias("Default_Handler")))
ROPEGRIP_WEAK_HANDLER(NMI_Handler);
ROPEGRIP_WEAK_HANDLER(MemManage_Handler);
ROPEGRIP_WEAK_HANDLER(BusFault_Handler);
ROPEGRIP_WEAK_HANDLER(UsageFault_Handler);
ROPEGRIP_WEAK_HANDLER(SVC_Handler);
ROPEGRIP_WEAK_HANDLER(DebugMon_Handler);
ROPEGRIP_WEAK_HANDLER(PendSV_Handler);
ROPEGRIP_WEAK_HANDLER(SysTick_Handler);
ROPEGRIP_WEAK_HANDLER(WWDG_IRQHandler);
ROPEGRIP_WEAK_HANDLER(PVD_IRQHandler);
ROPEGRIP_WEAK_HANDLER(TAMPER_IRQHandler);
ROPEGRIP_WEAK_HANDLER(RTC_IRQHandler);
ROPEGRIP_WEAK_HANDLER(FLASH_IRQHandler);
ROPEGRIP_WEAK_HANDLER(RCC_IRQHandler);
ROPEGRIP_WEAK_HANDLER(EXTI0_IRQHandler);
ROPEGRIP_WEAK_HANDLER(EXTI1_IRQHandler);
ROPEGRIP_WEAK_HANDLER(EXTI2_IRQHandler);
ROPEGRIP_WEAK_HANDLER(EXTI3_IRQHandler);
ROPEGRIP_WEAK_HANDLER(EXTI4_IRQHandler);
ROPEGRIP_WEAK_HANDLER(DMA1_Channel1_IRQHandler);
ROPEGRIP_WEAK_HANDLER(DMA1_Channel2_IRQHandler);
ROPEGRIP_WEAK_HANDLER(DMA1_Channel3_IRQHandler);
ROPEGRIP_WEAK_HANDLER(DMA1_Channel4_IRQHandler);
ROPEGRIP_WEAK_HANDLER(DMA1_Channel5_IRQHandler);
ROPEGRIP_WEAK_HANDLER(DMA1_Channel6_IRQHandler);
ROPEGRIP_WEAK_HANDLER(DMA1_Channel7_IRQHandler);
ROPEGRIP_WEAK_HANDLER(ADC1_2_IRQHandler);
ROPEGRIP_WEAK_HANDLER(USB_HP_CAN1_TX_IRQHandler);
ROPEGRIP_WEAK_HANDLER(USB_LP_CAN1_RX0_IRQHandler);
ROPEGRIP_WEAK_HANDLER(CAN1_RX1_IRQHandler);
ROPEGRIP_WEAK_HANDLER(CAN1_SCE_IRQHandler);
ROPEGRIP_WEAK_HANDLER(EXTI9_5_IRQHandler);
ROPEGRIP_WEAK_HANDLER(TIM1_BRK_IRQHandler);
ROPEGRIP_WEAK_HANDLER(TIM1_UP_IRQHandler);
ROPEGRIP_WEAK_HANDLER(TIM1_TRG_COM_IRQHandler);
ROPEGRIP_WEAK_HANDLER(TIM1_CC_IRQHandler);
ROPEGRIP_WEAK_HANDLER(TIM2_IRQHandler);
ROPEGRIP_WEAK_HANDLER(TIM3_IRQHandler);
ROPEGRIP_WEAK_HANDLER(TIM4_IRQHandler);
ROPEGRIP_WEAK_HANDLER(I2C1_EV_IRQHandler);
ROPEGRIP_WEAK_HANDLER(I2C1_ER_IRQHandler);
ROPEGRIP_WEAK_HANDLER(I2C2_EV_IRQHandler);
ROPEGRIP_WEAK_HANDLER(I2C2_ER_IRQHandler);
ROPEGRIP_WEAK_HANDLER(SPI1_IRQHandler);
ROPEGRIP_WEAK_HANDLER(SPI2_IRQHandler);
ROPEGRIP_WEAK_HANDLER(USART1_IRQHandler);
ROPEGRIP_WEAK_HANDLER(USART2_IRQHandler);
ROPEGRIP_WEAK_HANDLER(USART3_IRQHandler);
ROPEGRIP_WEAK_HANDLER(EXTI15_10_IRQHandler);
ROPEGRIP_WEAK_HANDLER(RTCAlarm_IRQHandler);
ROPEGRIP_WEAK_HANDLER(USBWakeUp_IRQHandler);
#undef ROPEGRIP_WEAK_HANDLER

// A pure virtual call cannot happen in a correct image; if it does, fault.
void __cxa_pure_virtual() {
  ropegrip_fault(nullptr, 3);
}
}

namespace {

using Handler = void (*)();

struct VectorTable {
  const void* initial_stack_pointer;
  Handler exceptions[15];  // Reset … SysTick
  Handler interrupts[stm::irq::kCount];
};

}  // namespace

// At 0x0800'0000 (KEEP in the linker script).
extern "C" __attribute__((section(".isr_vector"), used)) const VectorTable ropegrip_vector_table = {
    __stack_end,
    {Reset_Handler, NMI_Handler, HardFault_Handler, MemManage_Handler, BusFault_Handler,
     UsageFault_Handler, nullptr, nullptr, nullptr, nullptr, SVC_Handler, DebugMon_Handler, nullptr,
     PendSV_Handler, SysTick_Handler},
    {WWDG_IRQHandler,
     PVD_IRQHandler,
     TAMPER_IRQHandler,
     RTC_IRQHandler,
     FLASH_IRQHandler,
     RCC_IRQHandler,
     EXTI0_IRQHandler,
     EXTI1_IRQHandler,
     EXTI2_IRQHandler,
     EXTI3_IRQHandler,
     EXTI4_IRQHandler,
     DMA1_Channel1_IRQHandler,
     DMA1_Channel2_IRQHandler,
     DMA1_Channel3_IRQHandler,
     DMA1_Channel4_IRQHandler,
     DMA1_Channel5_IRQHandler,
     DMA1_Channel6_IRQHandler,
     DMA1_Channel7_IRQHandler,
     ADC1_2_IRQHandler,
     USB_HP_CAN1_TX_IRQHandler,
     USB_LP_CAN1_RX0_IRQHandler,
     CAN1_RX1_IRQHandler,
     CAN1_SCE_IRQHandler,
     EXTI9_5_IRQHandler,
     TIM1_BRK_IRQHandler,
     TIM1_UP_IRQHandler,
     TIM1_TRG_COM_IRQHandler,
     TIM1_CC_IRQHandler,
     TIM2_IRQHandler,
     TIM3_IRQHandler,
     TIM4_IRQHandler,
     I2C1_EV_IRQHandler,
     I2C1_ER_IRQHandler,
     I2C2_EV_IRQHandler,
     I2C2_ER_IRQHandler,
     SPI1_IRQHandler,
     SPI2_IRQHandler,
     USART1_IRQHandler,
     USART2_IRQHandler,
     USART3_IRQHandler,
     EXTI15_10_IRQHandler,
     RTCAlarm_IRQHandler,
     USBWakeUp_IRQHandler}};
static_assert(sizeof(VectorTable) == 4 * (16 + stm::irq::kCount));

// Kept across the watchdog reset (NOLOAD RAM, never zeroed): the last fault,
// for a debugger (`print ropegrip_last_fault`).
__attribute__((section(".noinit"))) stm::FaultRecord ropegrip_last_fault;

extern "C" [[noreturn]] void Reset_Handler() {
  // Paint the stack below this frame, to measure its peak use later.
  std::uint32_t* sp = nullptr;
  __asm__ volatile("mov %0, sp" : "=r"(sp));
  for (std::uint32_t* p = __stack_start; p < sp - 16; ++p) *p = stm::kStackPaint;
  const std::uint32_t* from = __data_load;
  for (std::uint32_t* p = __data_start; p < __data_end; ++p) *p = *from++;
  for (std::uint32_t* p = __bss_start; p < __bss_end; ++p) *p = 0;
  for (InitFunction* f = __preinit_array_start; f < __preinit_array_end; ++f) (*f)();
  for (InitFunction* f = __init_array_start; f < __init_array_end; ++f) (*f)();
    // ISO C++ reserves calling main to the implementation: this is it.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpedantic"
  main();
#pragma GCC diagnostic pop
  ropegrip_fault(nullptr, 4);  // main returned
}

// HardFault: first a fresh stack (the fault may be a stack overflow: the
// stack sits at the bottom of RAM, so an overflow runs into the reserved
// space below 0x2000'0000 and faults instead of corrupting data).
extern "C" __attribute__((naked)) void HardFault_Handler() {
  __asm__ volatile(
      "mrs r0, msp\n"
      "ldr r1, =__stack_end\n"
      "msr msp, r1\n"
      "movs r1, #1\n"
      "b ropegrip_fault\n"
      ".ltorg\n");
}

extern "C" void Default_Handler() {
  ropegrip_fault(nullptr, 2);
}

namespace ropegrip::firmware::stm32f103 {

std::uint32_t stack_size_bytes() {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__stack_end) -
                                    reinterpret_cast<std::uintptr_t>(__stack_start));
}

std::uint32_t stack_peak_bytes() {
  const std::uint32_t* p = __stack_start;
  while (p < __stack_end && *p == kStackPaint) ++p;
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__stack_end) -
                                    reinterpret_cast<std::uintptr_t>(p));
}

}  // namespace ropegrip::firmware::stm32f103

// The safe state without trusting any object: STEP timer stopped (output
// low), driver disabled, LED on; then the watchdog resets the chip (started
// here if main had not yet: a reload of 4095 at /4, ~0.4 s), and the next
// boot reports a watchdog reset.
extern "C" [[noreturn]] void ropegrip_fault(const std::uint32_t* frame, std::uint32_t kind) {
  stm::TimRegs& tim1 = devices::tim1();
  tim1.CR1 = 0;
  tim1.CNT = 0;
  stm::write_pin(devices::gpiob(), board::kEnablePin, board::kEnableActiveLow);
  stm::write_pin(devices::gpioc(), board::kLedPin, false);
  devices::iwdg().KR = stm::iwdg::kKeyStart;

  ropegrip_last_fault.magic = stm::FaultRecord::kMagic;
  ropegrip_last_fault.kind = kind;
  ropegrip_last_fault.cfsr = devices::scb().CFSR;
  ropegrip_last_fault.hfsr = devices::scb().HFSR;
  const auto f = reinterpret_cast<std::uintptr_t>(frame);
  const bool in_ram =
      f >= reinterpret_cast<std::uintptr_t>(__stack_start) && f + 32 <= 0x2000'0000u + 20 * 1024;
  ropegrip_last_fault.pc = in_ram ? frame[6] : 0;
  ropegrip_last_fault.lr = in_ram ? frame[5] : 0;
  for (;;) __asm__ volatile("" ::: "memory");
}
