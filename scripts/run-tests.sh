#!/usr/bin/env bash
# Every test: install, build release and sanitizer trees, run ctest in both,
# then cross-compile the MCU-portable libraries for the STM32F103.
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
# Cross-compile the MCU-portable libraries for the STM32F103 (no tests to run).
echo "== firmware-arm-cortex-m3"
cmake --preset firmware-arm-cortex-m3 >/dev/null
cmake --build --preset firmware-arm-cortex-m3
echo "run-tests.sh: all presets passed in $(( $(date +%s) - start )) s"
