#!/bin/sh
# Installs dependencies, builds the gesturexl binary, and runs the demo (see README).
set -e
cd "$(dirname "$0")/.."
./scripts/build.sh --target gesturexl
./build/apps/gesturexl demo "$@"
