#!/usr/bin/env bash
# Every test: install, build release and sanitizer trees, run ctest in both,
# cross-compile the MCU-portable libraries and the firmware images, run the
# QEMU image against the twin, and fuzz the protocol decoder briefly.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-debian.sh
start=$(date +%s)
# The host-asan test preset leaves out four tests that build the full
# sensing tables several times (minutes each under the sanitizers): the
# release run has them, and smaller tests take the same code through ASan.
for preset in host-release host-asan; do
  echo "== $preset"
  cmake --preset "$preset" >/dev/null
  cmake --build --preset "$preset"
  ctest --preset "$preset"
done
# Cross-compile the MCU-portable libraries and the STM32F103 image (.elf,
# .bin, .hex); the build fails if malloc/new would link or the image is over
# its 48 KB flash budget. Then its memory once more, at the end of the log.
echo "== firmware-arm-cortex-m3"
cmake --preset firmware-arm-cortex-m3 >/dev/null
cmake --build --preset firmware-arm-cortex-m3
cmake --build --preset firmware-arm-cortex-m3 --target ropegrip-stm32f103-memory-report
# The QEMU image (built above) under qemu-system-arm, the twin on the host in
# lock-step, against the SIL (docs/qemu.md): a force-limit grasp, a stuck
# sensor, a lost link. Fails on a mismatch, a fault not seen on the wire or
# a timeout; prints instructions per sensing update, sizes and run times.
echo "== qemu"
timeout 600 ./build/host-release/src/firmware/ports/qemu/host/ropegrip-qemu-run \
  --elf build/firmware-arm-cortex-m3/src/firmware/ports/qemu/ropegrip-qemu.elf
# The same grasp on the image that runs the paper method too (no port does:
# its cost, docs/qemu.md §4); its model-method forces must still be the SIL's.
echo "== qemu, with the paper method"
timeout 600 ./build/host-release/src/firmware/ports/qemu/host/ropegrip-qemu-run --case grasp \
  --elf build/firmware-arm-cortex-m3/src/firmware/ports/qemu/ropegrip-qemu-paper-method.elf
# The profile of the sensing update by function (tools/qemu_profile, QEMU's
# instruction trace) on the short lost-link case: its mean must agree with
# the harness's SysTick figure.
echo "== qemu profile"
timeout 600 /usr/bin/python3 tools/qemu_profile/profile.py --case lost-link --updates all --check \
  --harness build/host-release/src/firmware/ports/qemu/host/ropegrip-qemu-run \
  --elf build/firmware-arm-cortex-m3/src/firmware/ports/qemu/ropegrip-qemu.elf
# The protocol decoder under libFuzzer for a short run (issue 5): any crash,
# sanitizer report or bad frame it accepts fails the run.
echo "== fuzz"
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz
corpus=$(mktemp -d)
./build/fuzz/fuzz/protocol_decoder_fuzz -max_total_time=20 -print_final_stats=1 "$corpus" fuzz/corpus
rm -rf "$corpus"
echo "run-tests.sh: all presets passed in $(( $(date +%s) - start )) s"
