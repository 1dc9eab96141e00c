#!/bin/sh
# Installs dependencies, builds, and runs the GestureXL demo.
set -e
cd "$(dirname "$0")/.."
./scripts/build.sh
./build/apps/gesturexl demo "$@"
