#!/bin/sh
# Static checks: clang-format (no diff) and clang-tidy (.clang-tidy's checks) over the project's own C++.
# Needs a configured build/ (compile_commands.json); ./scripts/build.sh makes one.
set -e
cd "$(dirname "$0")/.."
for p in clang-format clang-tidy; do
  command -v $p >/dev/null || { SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"; $SUDO apt-get install -y -q $p; }
done
files=$(git ls-files 'core/*.cpp' 'core/*.h' 'data/*.cpp' 'data/*.h' 'nn/*.cpp' 'nn/*.h' 'apps/*.cpp' 'apps/*.h' 'metrics/*.cpp' 'metrics/*.h' \
  'tests/*.cpp' 'tests/*.h' 'bench/*.cpp' 'examples/*.cpp' 'fuzz/*.cpp' 'fuzz/*.h')
echo "lint: clang-format on $(echo "$files" | wc -w) files"
clang-format --dry-run --Werror $files
echo "lint: clang-tidy"
srcs=$(echo "$files" | tr ' ' '\n' | grep '\.cpp$' | grep -v '^tests/compile_fail/')
run-clang-tidy -quiet -p build -j "$(nproc)" -extra-arg=-Wno-error -extra-arg=-Wno-unknown-warning-option $srcs >/tmp/gxl_tidy.log 2>&1 || { grep -E 'error:|warning:' /tmp/gxl_tidy.log | sort -u | head -50; echo "lint: clang-tidy failed (full log /tmp/gxl_tidy.log)"; exit 1; }
echo "lint: ok"
