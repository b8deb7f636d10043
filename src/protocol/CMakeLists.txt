# ropegrip_protocol: framing and messages of the serial link (docs/protocol.md),
# shared by the firmware, the SIL, the QEMU harness and the studio.
# Freestanding-friendly C++17 only; the CRC-32 is the sensing library's.
ropegrip_component(ropegrip_protocol
  SOURCES framing.cpp messages.cpp
  DEPS ropegrip_sensing)
