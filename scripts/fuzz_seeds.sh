#!/bin/sh
# Seed corpora for the fuzz/ harnesses, from testdata/: small files as they are, the first 16 KB of big
# ones (a cut file is an interesting input too), plus the hostile inputs. Usage: fuzz_seeds.sh OUTDIR
set -e
cd "$(dirname "$0")/.."
O=${1:?usage: fuzz_seeds.sh OUTDIR}
rm -rf "$O"
for c in bvh audio tsv textgrid wordvec npy safetensors metadata config; do mkdir -p "$O/$c"; done
seed() {  # corpus file...
  c=$1
  shift
  for f in "$@"; do
    [ -f "$f" ] || continue
    n=$(echo "$f" | tr '/' '_')
    if [ "$(stat -c %s "$f")" -le 65536 ]; then cp "$f" "$O/$c/$n"; else head -c 16384 "$f" >"$O/$c/$n"; fi
  done
}
seed bvh testdata/bvh/*/*.bvh testdata/hostile/*.bvh
# A whole small BVH: the first frames of a real file with Frames: fixed up.
awk '/^Frames:/ {print "Frames: 3"; next} {print} /^Frame Time:/ {n=1; next} n {if (++k >= 3) exit}' \
  testdata/bvh/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh >"$O/bvh/pymo_3frames.bvh"
seed audio testdata/speech/mfa/mfa_michael.flac testdata/hostile/*.wav testdata/hostile/*.flac
python3 - "$O/audio" <<'PY'
import struct, sys, wave
for rate, ch, width in ((16000, 1, 2), (44100, 2, 2), (8000, 1, 1)):
    with wave.open("%s/pcm_%d_%d_%d.wav" % (sys.argv[1], rate, ch, width), "wb") as w:
        w.setnchannels(ch); w.setsampwidth(width); w.setframerate(rate)
        w.writeframes(bytes((i * 37) % 256 for i in range(400 * ch * width)))
PY
seed tsv testdata/speech/*/*.tsv testdata/genea_tiny/*/*/tsv/*.tsv
seed textgrid testdata/speech/*/*.TextGrid testdata/hostile/*.TextGrid
seed wordvec testdata/wordvec/gensim/toy-model.bin testdata/wordvec/gensim/toy-model.vec \
  testdata/wordvec/gensim/test_glove.txt testdata/wordvec/gensim/euclidean_vectors.bin testdata/hostile/*.bin \
  testdata/hostile/*.ftz testdata/hostile/*.vec
if command -v fasttext >/dev/null 2>&1; then  # a real quantised model (.ftz), as the word-vector tests build it
  t=$(mktemp -d)
  head -c 20000 testdata/wordvec/gensim/lee_background.cor | awk '{print (NR % 2 ? "__label__a " : "__label__b ") $0}' >"$t/train.txt"
  (cd "$t" && fasttext supervised -input train.txt -output sup -dim 4 -epoch 1 -minn 2 -maxn 3 -bucket 200 -thread 1 \
    -verbose 0 >/dev/null 2>&1 && fasttext quantize -input train.txt -output sup -qnorm -cutoff 300 -dsub 2 -thread 1 \
    -verbose 0 >/dev/null 2>&1) && cp "$t/sup.ftz" "$O/wordvec/real.ftz" || true
  rm -rf "$t"
fi
seed npy testdata/hostile/*.npy
python3 - "$O/npy" <<'PY'
import struct, sys
def save(name, descr, shape, payload):
    h = "{'descr': '%s', 'fortran_order': False, 'shape': %s, }" % (descr, shape)
    h += " " * ((64 - (10 + len(h) + 1) % 64) % 64) + "\n"
    open(sys.argv[1] + "/" + name, "wb").write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(h)) + h.encode() + payload)
save("f4.npy", "<f4", "(3, 4)", b"".join(struct.pack("<f", i) for i in range(12)))
save("f8.npy", "<f8", "(5,)", b"".join(struct.pack("<d", i / 4) for i in range(5)))
save("empty.npy", "<f4", "(0, 3)", b"")
PY
seed safetensors testdata/safetensors/*.safetensors
seed metadata testdata/genea_tiny/*/metadata.csv testdata/hostile/*.csv
seed config configs/*.json testdata/hostile/*.json
