#!/bin/sh
# Installs dependencies, builds from nothing, runs every Catch2 test through CTest.
set -e
cd "$(dirname "$0")/.."
GXL_BENCH=OFF ./scripts/build.sh
cd build && ctest --output-on-failure --timeout 1200
