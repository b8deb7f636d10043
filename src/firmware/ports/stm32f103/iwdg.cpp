#include "ropegrip/firmware/ports/stm32f103/iwdg.hpp"

#include "ropegrip/firmware/ports/stm32f103/mmio.hpp"

namespace ropegrip::firmware::stm32f103 {

IwdgStatus start_iwdg(IwdgRegs& iwdg, const IwdgSetup& setup) {
  if (setup.status != IwdgStatus::kOk) return setup.status;
  iwdg.KR = iwdg::kKeyStart;   // LSI on, counting down from the reset reload (4095 at /4)
  iwdg.KR = iwdg::kKeyUnlock;  // PR and RLR writable
  iwdg.PR = setup.pr;
  iwdg.RLR = setup.rlr;
  // The values cross into the LSI domain (a few LSI cycles, RM0008 §19.4.4).
  const bool updated =
      wait_until(iwdg.SR, iwdg::kSrPvu | iwdg::kSrRvu, 0, Until::kEqual, budget::kIwdgUpdate);
  iwdg.KR = iwdg::kKeyReload;  // also write-protects PR/RLR again
  return updated ? IwdgStatus::kOk : IwdgStatus::kUpdateTimeout;
}

}  // namespace ropegrip::firmware::stm32f103
