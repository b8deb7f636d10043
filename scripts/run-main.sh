#!/usr/bin/env bash
# The main job: install, build (release) and run the paper's experiment on the
# digital twin with the default gripper; time series and Figs. 7-9 go to
# build/experiment/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-debian.sh
cmake --preset host-release >/dev/null
cmake --build --preset host-release --target ropegrip
./build/host-release/src/cli/ropegrip experiment --out build/experiment "$@"
