#!/bin/sh
# Configures and builds GestureXL (Release) into build/. Environment: GXL_TESTS, GXL_BENCH (ON/OFF, default
# ON), GXL_WERROR (default OFF; CI turns it on); arguments are passed to `cmake --build` (e.g. --target gesturexl).
set -e
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DGXL_TESTS="${GXL_TESTS:-ON}" -DGXL_BENCH="${GXL_BENCH:-ON}" -DGXL_WERROR="${GXL_WERROR:-OFF}" >/dev/null
cmake --build build -j"$(nproc)" "$@"
