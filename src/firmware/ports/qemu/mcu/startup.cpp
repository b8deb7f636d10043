// Reset and the vector table of the QEMU image: .data from flash, .bss
// zeroed, the stack painted (its high-water mark is reported at exit), the
// C++ constructors, the application. Faults report on the semihosting console and
// end QEMU with a non-zero exit code.
#include "startup.hpp"

#include <cstdint>

#include "semihosting.hpp"

extern "C" {
// From the linker script (stm32vldiscovery.ld).
extern std::uint32_t __data_load[];
extern std::uint32_t __data_start[];
extern std::uint32_t __data_end[];
extern std::uint32_t __bss_start[];
extern std::uint32_t __bss_end[];
extern std::uint32_t __stack_limit[];
extern std::uint32_t __stack_top[];
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();

[[noreturn]] void Reset_Handler();
void NMI_Handler();
void HardFault_Handler();
void Default_Handler();
void SysTick_Handler();
void USART1_IRQHandler();
}

namespace ropegrip::firmware::qemu::startup {
namespace {

using Handler = void (*)();
constexpr int kSystemVectors = 16;  // SP, reset and the 14 exceptions
constexpr int kIrqs = 61;           // QEMU's stm32f100 NVIC
constexpr int kUsart1Irq = 37;

struct VectorTable {
  const void* initial_sp;
  Handler handlers[kSystemVectors - 1 + kIrqs];
};

constexpr VectorTable make_vector_table() {
  VectorTable t{__stack_top, {}};
  for (Handler& h : t.handlers) h = Default_Handler;
  t.handlers[0] = Reset_Handler;  // vector 1
  t.handlers[1] = NMI_Handler;
  t.handlers[2] = HardFault_Handler;  // vector 3
  t.handlers[3] = HardFault_Handler;  // vectors 4-6: MemManage, BusFault, UsageFault,
  t.handlers[4] = HardFault_Handler;  // reported alike
  t.handlers[5] = HardFault_Handler;
  t.handlers[6] = nullptr;  // vectors 7-10, 13: reserved
  t.handlers[7] = nullptr;
  t.handlers[8] = nullptr;
  t.handlers[9] = nullptr;
  t.handlers[12] = nullptr;
  t.handlers[14] = SysTick_Handler;  // vector 15
  t.handlers[kSystemVectors - 1 + kUsart1Irq] = USART1_IRQHandler;
  return t;
}

}  // namespace

__attribute__((section(".isr_vector"), used)) constexpr VectorTable kVectorTable =
    make_vector_table();

std::uint32_t stack_bytes() {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__stack_top) -
                                    reinterpret_cast<std::uintptr_t>(__stack_limit));
}

std::uint32_t stack_used_bytes() {
  const std::uint32_t* p = __stack_limit;
  while (p < __stack_top && *p == kStackPaint) ++p;
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__stack_top) -
                                    reinterpret_cast<std::uintptr_t>(p));
}

}  // namespace ropegrip::firmware::qemu::startup

namespace semi = ropegrip::firmware::qemu::semihosting;

extern "C" {

void Reset_Handler() {
  for (std::uint32_t *src = __data_load, *dst = __data_start; dst < __data_end;) *dst++ = *src++;
  for (std::uint32_t* dst = __bss_start; dst < __bss_end;) *dst++ = 0;
  // Paint the stack below this frame (with a margin) for the high-water mark.
  std::uint32_t* sp = nullptr;
  asm volatile("mov %0, sp" : "=r"(sp));
  for (std::uint32_t* p = __stack_limit; p < sp - 16;)
    *p++ = ropegrip::firmware::qemu::startup::kStackPaint;
  for (void (**ctor)() = __init_array_start; ctor < __init_array_end; ++ctor) (*ctor)();
  // ISO C++ forbids calling main(): the image's entry has its own name.
  const int code = ropegrip::firmware::qemu::startup::application();
  semi::exit(code);
}

void NMI_Handler() {
  semi::write0("ropegrip-qemu: NMI\n");
  semi::exit(ropegrip::firmware::qemu::startup::kExitFault);
}

void HardFault_Handler() {
  semi::write0("ropegrip-qemu: hard fault\n");
  semi::exit(ropegrip::firmware::qemu::startup::kExitFault);
}

void Default_Handler() {
  semi::write0("ropegrip-qemu: unexpected interrupt\n");
  semi::exit(ropegrip::firmware::qemu::startup::kExitFault);
}

// A call through a vtable slot of an abstract class (a bug).
void __cxa_pure_virtual() {
  semi::write0("ropegrip-qemu: pure virtual call\n");
  semi::exit(ropegrip::firmware::qemu::startup::kExitFault);
}

}  // extern "C"
