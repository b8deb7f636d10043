// STM32F103 (medium density, RM0008 rev 21) register blocks as plain structs
// of volatile words, and the bits this port uses. A driver takes a block by
// reference: on the MCU the block at its bus address (devices.hpp), on the
// host a fake instance the tests inspect. Offsets are checked below.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ropegrip::firmware::stm32f103 {

using Reg = volatile std::uint32_t;

// ---- RCC (RM0008 §7.3), 0x4002'1000 ---------------------------------------
struct RccRegs {
  Reg CR, CFGR, CIR, APB2RSTR, APB1RSTR, AHBENR, APB2ENR, APB1ENR, BDCR, CSR;
};
namespace rcc {
inline constexpr std::uint32_t kCrHsiOn = 1u << 0;
inline constexpr std::uint32_t kCrHsiRdy = 1u << 1;
inline constexpr std::uint32_t kCrHseOn = 1u << 16;
inline constexpr std::uint32_t kCrHseRdy = 1u << 17;
inline constexpr std::uint32_t kCrHseByp = 1u << 18;
inline constexpr std::uint32_t kCrPllOn = 1u << 24;
inline constexpr std::uint32_t kCrPllRdy = 1u << 25;

inline constexpr std::uint32_t kCfgrSwShift = 0;  // SW[1:0]: 00 HSI, 01 HSE, 10 PLL
inline constexpr std::uint32_t kCfgrSwMask = 3u << 0;
inline constexpr std::uint32_t kCfgrSwsShift = 2;  // SWS[3:2], read only
inline constexpr std::uint32_t kCfgrSwsMask = 3u << 2;
inline constexpr std::uint32_t kCfgrHpreShift = 4;        // HPRE[7:4]
inline constexpr std::uint32_t kCfgrPpre1Shift = 8;       // PPRE1[10:8]
inline constexpr std::uint32_t kCfgrPpre2Shift = 11;      // PPRE2[13:11]
inline constexpr std::uint32_t kCfgrAdcpreShift = 14;     // ADCPRE[15:14]
inline constexpr std::uint32_t kCfgrPllSrc = 1u << 16;    // 1: HSE (through PLLXTPRE), 0: HSI/2
inline constexpr std::uint32_t kCfgrPllXtpre = 1u << 17;  // HSE/2 into the PLL
inline constexpr std::uint32_t kCfgrPllMulShift = 18;   // PLLMUL[21:18]: 0000 = ×2 … 1110 = ×16
inline constexpr std::uint32_t kCfgrUsbPre = 1u << 22;  // 1: USB = PLL, 0: PLL / 1.5
// Everything but SW/SWS and MCO: the clock tree's dividers and the PLL.
inline constexpr std::uint32_t kCfgrTreeMask = 0x007F'FFF0u;

inline constexpr std::uint32_t kSwHsi = 0, kSwHse = 1, kSwPll = 2;

inline constexpr std::uint32_t kAhbDma1 = 1u << 0;
inline constexpr std::uint32_t kAhbFlitf = 1u << 4;
inline constexpr std::uint32_t kApb2Afio = 1u << 0;
inline constexpr std::uint32_t kApb2GpioA = 1u << 2;
inline constexpr std::uint32_t kApb2GpioB = 1u << 3;
inline constexpr std::uint32_t kApb2GpioC = 1u << 4;
inline constexpr std::uint32_t kApb2Adc1 = 1u << 9;
inline constexpr std::uint32_t kApb2Tim1 = 1u << 11;
inline constexpr std::uint32_t kApb2Usart1 = 1u << 14;
inline constexpr std::uint32_t kApb1Tim2 = 1u << 0;
inline constexpr std::uint32_t kApb1Tim3 = 1u << 1;

inline constexpr std::uint32_t kCsrLsiOn = 1u << 0;
inline constexpr std::uint32_t kCsrLsiRdy = 1u << 1;
inline constexpr std::uint32_t kCsrRmvf = 1u << 24;  // write 1: clear the reset flags
inline constexpr std::uint32_t kCsrPinRstf = 1u << 26;
inline constexpr std::uint32_t kCsrPorRstf = 1u << 27;
inline constexpr std::uint32_t kCsrSftRstf = 1u << 28;
inline constexpr std::uint32_t kCsrIwdgRstf = 1u << 29;
inline constexpr std::uint32_t kCsrWwdgRstf = 1u << 30;
inline constexpr std::uint32_t kCsrLpwrRstf = 1u << 31;
}  // namespace rcc

// ---- Flash interface (RM0008 §3.3.3, PM0075), 0x4002'2000 -----------------
struct FlashRegs {
  Reg ACR, KEYR, OPTKEYR, SR, CR, AR, reserved0, OBR, WRPR;
};
namespace flash {
inline constexpr std::uint32_t kAcrLatencyMask = 7u << 0;
inline constexpr std::uint32_t kAcrHlfcya = 1u << 3;
inline constexpr std::uint32_t kAcrPrftbe = 1u << 4;  // prefetch buffer on
inline constexpr std::uint32_t kKey1 = 0x4567'0123u;
inline constexpr std::uint32_t kKey2 = 0xCDEF'89ABu;
inline constexpr std::uint32_t kSrBsy = 1u << 0;
inline constexpr std::uint32_t kSrPgErr = 1u << 2;     // programming a cell that is not erased
inline constexpr std::uint32_t kSrWrprtErr = 1u << 4;  // write-protected page
inline constexpr std::uint32_t kSrEop = 1u << 5;       // end of operation (write 1 to clear)
inline constexpr std::uint32_t kCrPg = 1u << 0;
inline constexpr std::uint32_t kCrPer = 1u << 1;
inline constexpr std::uint32_t kCrMer = 1u << 2;
inline constexpr std::uint32_t kCrStrt = 1u << 6;
inline constexpr std::uint32_t kCrLock = 1u << 7;
}  // namespace flash

// ---- GPIO (RM0008 §9.2), A 0x4001'0800, B 0x4001'0C00, C 0x4001'1000 ------
struct GpioRegs {
  Reg CRL, CRH, IDR, ODR, BSRR, BRR, LCKR;
};

// ---- Advanced (TIM1) and general-purpose (TIM2–4) timers (§14, §15) -------
// One layout: RCR and BDTR exist on TIM1 only (reserved on TIM2–4).
struct TimRegs {
  Reg CR1, CR2, SMCR, DIER, SR, EGR, CCMR1, CCMR2, CCER, CNT, PSC, ARR, RCR, CCR1, CCR2, CCR3, CCR4,
      BDTR, DCR, DMAR;
};
namespace tim {
inline constexpr std::uint32_t kCr1Cen = 1u << 0;
inline constexpr std::uint32_t kCr1Udis = 1u << 1;
inline constexpr std::uint32_t kCr1Urs = 1u << 2;  // only over/underflow raises UIF
inline constexpr std::uint32_t kCr1Opm = 1u << 3;  // one-pulse: stop at the next update event
inline constexpr std::uint32_t kCr1Arpe = 1u << 7;
inline constexpr std::uint32_t kCr2MmsShift = 4;   // MMS[6:4]
inline constexpr std::uint32_t kMmsUpdate = 2;     // TRGO = update event
inline constexpr std::uint32_t kSmcrSmsShift = 0;  // SMS[2:0]
inline constexpr std::uint32_t kSmsExternalClock1 = 7;
inline constexpr std::uint32_t kSmcrTsShift = 4;  // TS[6:4]
inline constexpr std::uint32_t kTsItr1 = 1;       // for TIM3: ITR1 = TIM2 (RM0008 table 86)
inline constexpr std::uint32_t kEgrUg = 1u << 0;
inline constexpr std::uint32_t kSrUif = 1u << 0;
inline constexpr std::uint32_t kCcmrOc1mShift = 4;  // OC1M[6:4]
inline constexpr std::uint32_t kCcmrOc1mMask = 7u << 4;
inline constexpr std::uint32_t kOcModeForceInactive = 4;
inline constexpr std::uint32_t kOcModePwm2 = 7;  // inactive while CNT < CCR, active after
inline constexpr std::uint32_t kCcmrOc1pe = 1u << 3;
inline constexpr std::uint32_t kCcerCc1e = 1u << 0;
inline constexpr std::uint32_t kCcerCc1p = 1u << 1;
inline constexpr std::uint32_t kBdtrMoe = 1u << 15;  // main output enable (TIM1)
}  // namespace tim

// ---- ADC1 (RM0008 §11.12), 0x4001'2400 ------------------------------------
struct AdcRegs {
  Reg SR, CR1, CR2, SMPR1, SMPR2, JOFR1, JOFR2, JOFR3, JOFR4, HTR, LTR, SQR1, SQR2, SQR3, JSQR,
      JDR1, JDR2, JDR3, JDR4, DR;
};
namespace adc {
inline constexpr std::uint32_t kSrEoc = 1u << 1;
inline constexpr std::uint32_t kCr1Scan = 1u << 8;
inline constexpr std::uint32_t kCr2Adon = 1u << 0;
inline constexpr std::uint32_t kCr2Cont = 1u << 1;
inline constexpr std::uint32_t kCr2Cal = 1u << 2;     // cleared by hardware when done
inline constexpr std::uint32_t kCr2RstCal = 1u << 3;  // cleared by hardware when done
inline constexpr std::uint32_t kCr2Dma = 1u << 8;
inline constexpr std::uint32_t kCr2Align = 1u << 11;  // 0: right aligned
inline constexpr std::uint32_t kCr2ExtselShift = 17;  // EXTSEL[19:17]
inline constexpr std::uint32_t kExtselSwstart = 7;
inline constexpr std::uint32_t kCr2ExtTrig = 1u << 20;
inline constexpr std::uint32_t kCr2SwStart = 1u << 22;
inline constexpr std::uint32_t kSqr1LShift = 20;  // L[23:20]: sequence length − 1
}  // namespace adc

// ---- DMA1 (RM0008 §13.4), 0x4002'0000; channel n at 0x08 + 20 (n − 1) -----
struct DmaChannelRegs {
  Reg CCR, CNDTR, CPAR, CMAR, reserved0;
};
struct DmaRegs {
  Reg ISR, IFCR;
  DmaChannelRegs channel[7];  // channel[0] is DMA channel 1
};
namespace dma {
inline constexpr std::uint32_t kCcrEn = 1u << 0;
inline constexpr std::uint32_t kCcrTcie = 1u << 1;
inline constexpr std::uint32_t kCcrDir = 1u << 4;  // 1: memory → peripheral
inline constexpr std::uint32_t kCcrCirc = 1u << 5;
inline constexpr std::uint32_t kCcrPinc = 1u << 6;
inline constexpr std::uint32_t kCcrMinc = 1u << 7;
inline constexpr std::uint32_t kCcrPsize16 = 1u << 8;   // PSIZE[9:8] = 01
inline constexpr std::uint32_t kCcrMsize16 = 1u << 10;  // MSIZE[11:10] = 01
inline constexpr std::uint32_t kCcrPlHigh = 2u << 12;   // PL[13:12] = 10
}  // namespace dma

// ---- USART1 (RM0008 §27.6), 0x4001'3800 ----------------------------------
struct UsartRegs {
  Reg SR, DR, BRR, CR1, CR2, CR3, GTPR;
};
namespace usart {
inline constexpr std::uint32_t kSrPe = 1u << 0;
inline constexpr std::uint32_t kSrFe = 1u << 1;
inline constexpr std::uint32_t kSrNe = 1u << 2;
inline constexpr std::uint32_t kSrOre = 1u << 3;
inline constexpr std::uint32_t kSrRxne = 1u << 5;
inline constexpr std::uint32_t kSrTc = 1u << 6;
inline constexpr std::uint32_t kSrTxe = 1u << 7;
inline constexpr std::uint32_t kCr1Re = 1u << 2;
inline constexpr std::uint32_t kCr1Te = 1u << 3;
inline constexpr std::uint32_t kCr1RxneIe = 1u << 5;
inline constexpr std::uint32_t kCr1TxeIe = 1u << 7;
inline constexpr std::uint32_t kCr1Ue = 1u << 13;
}  // namespace usart

// ---- IWDG (RM0008 §19.4), 0x4000'3000 ------------------------------------
struct IwdgRegs {
  Reg KR, PR, RLR, SR;
};
namespace iwdg {
inline constexpr std::uint32_t kKeyUnlock = 0x5555;
inline constexpr std::uint32_t kKeyReload = 0xAAAA;
inline constexpr std::uint32_t kKeyStart = 0xCCCC;
inline constexpr std::uint32_t kSrPvu = 1u << 0;
inline constexpr std::uint32_t kSrRvu = 1u << 1;
}  // namespace iwdg

// ---- Cortex-M3 core peripherals (PM0056) ---------------------------------
struct SysTickRegs {  // 0xE000'E010
  Reg CTRL, LOAD, VAL, CALIB;
};
namespace systick {
inline constexpr std::uint32_t kCtrlEnable = 1u << 0;
inline constexpr std::uint32_t kCtrlTickInt = 1u << 1;
inline constexpr std::uint32_t kCtrlClkSource = 1u << 2;  // 1: the processor clock (HCLK)
inline constexpr std::uint32_t kMaxReload = 0x00FF'FFFFu;
}  // namespace systick

struct NvicRegs {  // 0xE000'E100
  Reg ISER[8];
  Reg reserved0[24];
  Reg ICER[8];
  Reg reserved1[24];
  Reg ISPR[8];
  Reg reserved2[24];
  Reg ICPR[8];
  Reg reserved3[24];
  Reg IABR[8];
  Reg reserved4[56];
  volatile std::uint8_t IP[240];  // one priority byte an interrupt
};

struct ScbRegs {  // 0xE000'ED00
  Reg CPUID, ICSR, VTOR, AIRCR, SCR, CCR, SHPR1, SHPR2, SHPR3, SHCSR, CFSR, HFSR, DFSR, MMFAR, BFAR,
      AFSR;
};

// The STM32F1 implements the top 4 bits of each priority byte.
inline constexpr int kPriorityBits = 4;

// Medium-density interrupt numbers (RM0008 table 63) this port uses.
namespace irq {
inline constexpr int kDma1Channel1 = 11;
inline constexpr int kTim1Up = 25;
inline constexpr int kUsart1 = 37;
inline constexpr int kCount = 43;  // WWDG (0) … USBWakeUp (42)
}  // namespace irq

// Layout checks against RM0008's offset tables.
static_assert(offsetof(RccRegs, CSR) == 0x24);
static_assert(offsetof(FlashRegs, AR) == 0x14 && offsetof(FlashRegs, WRPR) == 0x20);
static_assert(offsetof(GpioRegs, LCKR) == 0x18);
static_assert(offsetof(TimRegs, CNT) == 0x24 && offsetof(TimRegs, RCR) == 0x30);
static_assert(offsetof(TimRegs, CCR1) == 0x34 && offsetof(TimRegs, BDTR) == 0x44);
static_assert(offsetof(TimRegs, DMAR) == 0x4C);
static_assert(offsetof(AdcRegs, SQR1) == 0x2C && offsetof(AdcRegs, SQR3) == 0x34);
static_assert(offsetof(AdcRegs, DR) == 0x4C);
static_assert(offsetof(DmaRegs, channel) == 0x08 && sizeof(DmaChannelRegs) == 20);
static_assert(offsetof(UsartRegs, CR1) == 0x0C && offsetof(UsartRegs, GTPR) == 0x18);
static_assert(offsetof(IwdgRegs, SR) == 0x0C);
static_assert(offsetof(NvicRegs, ICER) == 0x80 && offsetof(NvicRegs, IP) == 0x300);
static_assert(offsetof(ScbRegs, VTOR) == 0x08 && offsetof(ScbRegs, SHPR3) == 0x20);
static_assert(offsetof(ScbRegs, CFSR) == 0x28 && offsetof(ScbRegs, BFAR) == 0x38);

}  // namespace ropegrip::firmware::stm32f103
