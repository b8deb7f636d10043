#!/usr/bin/env bash
# Installs the Debian 12 packages ropegrip needs. Idempotent: installs only
# what is missing, and runs apt-get update only when something is.
# Usage: scripts/setup-debian.sh [--with-calculix]
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libcli11-dev libtomlplusplus-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  # Qt 6, charts and studio. Qt6Charts' CMake config needs Qt6OpenGL, which
  # qt6-base-dev only recommends; the GL headers (libgl-dev) it depends on.
  qt6-base-dev qt6-charts-dev qt6-serialport-dev libqt6opengl6-dev
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib
  # The emulated run of the firmware image (stm32vldiscovery, docs/qemu.md).
  qemu-system-arm
  # libFuzzer (clang's -fsanitize=fuzzer runtime) for the protocol decoder.
  clang libclang-rt-14-dev
)
for arg in "$@"; do
  case "$arg" in
    --with-calculix) packages+=(calculix-ccx) ;;
    *) echo "setup-debian.sh: unknown option '$arg' (expected --with-calculix)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup-debian.sh: all ${#packages[@]} packages present"
  exit 0
fi
if [ "$(id -u)" -ne 0 ]; then
  echo "setup-debian.sh: missing packages (${missing[*]}); run as root to install them" >&2
  exit 1
fi
echo "setup-debian.sh: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup-debian.sh: done"
