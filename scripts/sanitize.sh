#!/bin/sh
# CI stage: the whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer (GCC), in build-asan/.
# Any finding aborts the test (-fno-sanitize-recover=all), so a run cannot pass over one. No suppressions.
set -e
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
start=$(date +%s)
# Debug keeps the reports readable; -O1 keeps the suite inside the CI budget.
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" -DGXL_SANITIZE=address,undefined \
  -DGXL_BENCH=OFF ${CMAKE_CXX_COMPILER_LAUNCHER:+-DCMAKE_CXX_COMPILER_LAUNCHER=$CMAKE_CXX_COMPILER_LAUNCHER} >/dev/null
cmake --build build-asan -j"$(nproc)"


ASAN_OPTIONS="abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1" \
UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
  sh -c 'cd build-asan && ctest --output-on-failure --timeout 1800'
echo "sanitize: $(($(date +%s) - start)) s"
