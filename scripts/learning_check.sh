#!/bin/bash
# End to end: generate the synthetic dyadic set, train a small GestureXL on it, and measure whether
# each dependency is followed (docs/learning.md). Exits with learning_check's status (0 = all checks pass).
#   scripts/learning_check.sh [WORKDIR] [extra learning_check flags, e.g. --steps 600 --lr 1e-3]
# Env: BUILD (build folder, default build-learn), SEED (dataset seed, default 1).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
WORK="${1:-/tmp/gxl_learning}"
shift || true
BUILD="${BUILD:-$ROOT/build-learn}"
SEED="${SEED:-1}"
if [ ! -x "$BUILD/bench/learning_check" ]; then
  cmake -S "$ROOT" -B "$BUILD" -DGXL_BENCH=ON >/dev/null
  cmake --build "$BUILD" --target learning_check -j2
fi
mkdir -p "$WORK"
if [ ! -f "$WORK/synth/rules.json" ]; then
  # 12 trn sessions of 20-30 s, 2 val (ground truth BVH available) + 4 tst held out.
  /usr/bin/python3 "$ROOT/scripts/make_synthetic.py" --out "$WORK/synth" --seed "$SEED" \
    --trn 12 --val 2 --tst 4 --min-seconds 20 --max-seconds 30
fi
exec "$BUILD/bench/learning_check" --data "$WORK/synth" \
  --vectors "$ROOT/testdata/wordvec/gensim/lee_fasttext_new.bin" \
  --run "$WORK/run" --json "$WORK/learning.json" "$@"
