#!/usr/bin/env bash
# Every test: install, build release and sanitizer trees, run ctest in both,
# cross-compile the MCU-portable libraries for the STM32F103, and fuzz the
# protocol decoder briefly.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-debian.sh
start=$(date +%s)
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
# The protocol decoder under libFuzzer for a short run (issue 5): any crash,
# sanitizer report or bad frame it accepts fails the run.
echo "== fuzz"
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz
corpus=$(mktemp -d)
./build/fuzz/fuzz/protocol_decoder_fuzz -max_total_time=20 -print_final_stats=1 "$corpus" fuzz/corpus
rm -rf "$corpus"
echo "run-tests.sh: all presets passed in $(( $(date +%s) - start )) s"
