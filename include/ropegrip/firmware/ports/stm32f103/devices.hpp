// The register blocks at their bus addresses (RM0008 table 3, PM0056 §4).
// MCU only: the host tests hand the drivers fake blocks instead.
#pragma once

#include <cstdint>

#include "ropegrip/firmware/ports/stm32f103/registers.hpp"

namespace ropegrip::firmware::stm32f103::devices {

inline constexpr std::uintptr_t kTim2 = 0x4000'0000;
inline constexpr std::uintptr_t kTim3 = 0x4000'0400;
inline constexpr std::uintptr_t kIwdg = 0x4000'3000;
inline constexpr std::uintptr_t kGpioA = 0x4001'0800;
inline constexpr std::uintptr_t kGpioB = 0x4001'0C00;
inline constexpr std::uintptr_t kGpioC = 0x4001'1000;
inline constexpr std::uintptr_t kAdc1 = 0x4001'2400;
inline constexpr std::uintptr_t kTim1 = 0x4001'2C00;
inline constexpr std::uintptr_t kUsart1 = 0x4001'3800;
inline constexpr std::uintptr_t kDma1 = 0x4002'0000;
inline constexpr std::uintptr_t kRcc = 0x4002'1000;
inline constexpr std::uintptr_t kFlash = 0x4002'2000;
inline constexpr std::uintptr_t kSysTick = 0xE000'E010;
inline constexpr std::uintptr_t kNvic = 0xE000'E100;
inline constexpr std::uintptr_t kScb = 0xE000'ED00;
inline constexpr std::uintptr_t kDbgmcuCr = 0xE004'2004;

template <class Block>
inline Block& at(std::uintptr_t address) {
  return *reinterpret_cast<Block*>(address);
}

inline RccRegs& rcc() {
  return at<RccRegs>(kRcc);
}
inline FlashRegs& flash() {
  return at<FlashRegs>(kFlash);
}
inline GpioRegs& gpioa() {
  return at<GpioRegs>(kGpioA);
}
inline GpioRegs& gpiob() {
  return at<GpioRegs>(kGpioB);
}
inline GpioRegs& gpioc() {
  return at<GpioRegs>(kGpioC);
}
inline TimRegs& tim1() {
  return at<TimRegs>(kTim1);
}
inline TimRegs& tim2() {
  return at<TimRegs>(kTim2);
}
inline TimRegs& tim3() {
  return at<TimRegs>(kTim3);
}
inline AdcRegs& adc1() {
  return at<AdcRegs>(kAdc1);
}
inline DmaRegs& dma1() {
  return at<DmaRegs>(kDma1);
}
inline UsartRegs& usart1() {
  return at<UsartRegs>(kUsart1);
}
inline IwdgRegs& iwdg() {
  return at<IwdgRegs>(kIwdg);
}
inline SysTickRegs& systick() {
  return at<SysTickRegs>(kSysTick);
}
inline NvicRegs& nvic() {
  return at<NvicRegs>(kNvic);
}
inline ScbRegs& scb() {
  return at<ScbRegs>(kScb);
}
inline Reg& dbgmcu_cr() {
  return at<Reg>(kDbgmcuCr);
}

}  // namespace ropegrip::firmware::stm32f103::devices
