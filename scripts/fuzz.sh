#!/bin/sh
# CI stage: builds the libFuzzer harnesses of fuzz/ with Debian's clang (-fsanitize=fuzzer,address,undefined),
# seeds each from testdata/ and runs it for FUZZ_SECONDS (default 60), FUZZ_JOBS (default 2) at a time, with a
# fixed libFuzzer seed so that a CI run repeats the same mutations.
# A crash, a sanitizer report, a leak, an allocation over 2 GB or an input slower than 10 s fails the stage;
# libFuzzer leaves the input in build-fuzz/findings/ (keep it as a regression test: testdata/hostile/README.md).
set -e
cd "$(dirname "$0")/.."
FUZZ_SECONDS=${FUZZ_SECONDS:-60}
FUZZ_JOBS=${FUZZ_JOBS:-2}
./scripts/install-deps.sh
# clang with its libFuzzer/sanitizer runtimes and OpenMP runtime, fasttext for an .ftz seed.
missing=""
for p in clang libclang-rt-dev libomp-dev fasttext python3; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "installing:$missing"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q $missing
fi
start=$(date +%s)
B=build-fuzz
CXX=clang++ cmake -S . -B $B -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DGXL_FUZZ=ON \
  -DGXL_TESTS=OFF -DGXL_BENCH=OFF ${CMAKE_CXX_COMPILER_LAUNCHER:+-DCMAKE_CXX_COMPILER_LAUNCHER=$CMAKE_CXX_COMPILER_LAUNCHER} \
  >/dev/null
cmake --build $B -j"$(nproc)" --target fuzzers
built=$(date +%s)
./scripts/fuzz_seeds.sh $B/seeds
mkdir -p $B/findings $B/logs
run() {  # harness corpus-name
  mkdir -p $B/corpus/$1
  # Stage output: the last stats line of each run (execs, cov, ft) goes to the log.
  ASAN_OPTIONS="abort_on_error=1:detect_leaks=1" UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
    OMP_NUM_THREADS=1 TMPDIR=$B \
    $B/fuzz/$1 -max_total_time="$FUZZ_SECONDS" -max_len=65536 -rss_limit_mb=2048 -malloc_limit_mb=2048 -timeout=10 -seed=1 \
    -artifact_prefix=$B/findings/$1- -print_final_stats=1 $B/corpus/$1 $B/seeds/$2 >$B/logs/$1.log 2>&1
}
status=0
set -- "fuzz_bvh bvh" "fuzz_audio audio" "fuzz_tsv tsv" "fuzz_textgrid textgrid" "fuzz_word_vectors wordvec" \
  "fuzz_npy npy" "fuzz_safetensors safetensors" "fuzz_metadata metadata" "fuzz_config config"
pids=""
for h in "$@"; do
  # shellcheck disable=SC2086
  run $h &
  pids="$pids $!:${h%% *}"
  if [ "$(echo $pids | wc -w)" -ge "$FUZZ_JOBS" ]; then
    for p in $pids; do
      wait "${p%%:*}" || { echo "FAIL: ${p#*:} (see $B/logs/${p#*:}.log)"; status=1; }
    done
    pids=""
  fi
done
for p in $pids; do
  wait "${p%%:*}" || { echo "FAIL: ${p#*:} (see $B/logs/${p#*:}.log)"; status=1; }
done
for h in "$@"; do
  n=${h%% *}
  echo "$n: $(grep -E '^#[0-9]+' $B/logs/$n.log | tail -1 | sed 's/ *$//')"
done
echo "fuzz: build $((built - start)) s, total $(($(date +%s) - start)) s"
exit $status
