// Hostile inputs (testdata/hostile/, written by scripts/make_hostile_inputs.py) and every crash input the
// fuzzers found (testdata/hostile/fuzz/): each gives exactly the expected error, or is handled correctly.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "core/error.h"
#include "core/safetensors.h"
#include "data/audio.h"
#include "data/bvh.h"
#include "data/genea_dataset.h"
#include "data/motion_resample.h"
#include "data/npy.h"
#include "data/transcript.h"
#include "data/word_vectors.h"
#include "tests/test_util.h"

using namespace gxl;
using gxl::test::error_of;
using gxl::test::slurp;
namespace fs = std::filesystem;

namespace {
const std::string kHostile = std::string(GXL_TESTDATA) + "/hostile/";
const std::string kFuzz = kHostile + "fuzz/";

fs::path temp_dir(const char* tag) {
  fs::path d = fs::temp_directory_path() / ("gxl_hostile_" + std::string(tag) + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
}  // namespace

TEST_CASE("hostile: BVH values near the double range are written and read back", "[hostile][bvh]") {
  const fs::path d = temp_dir("bvhbig");
  for (const char* name : {"bvh_value_1e308.bvh", "bvh_offset_1e300.bvh"}) {
    const Bvh b = read_bvh(kHostile + name);
    const std::string out = (d / name).string();
    write_bvh(out, b);  // overran a 64-byte stack buffer before
    const Bvh r = read_bvh(out);
    REQUIRE(r.num_frames == b.num_frames);
    CHECK(r.nodes[0].offset[0] == b.nodes[0].offset[0]);
    for (size_t k = 0; k < b.motion.size(); ++k) CHECK(r.motion[k] == Approx(b.motion[k]).epsilon(1e-12));
  }
  const Bvh b = read_bvh(kHostile + std::string("bvh_value_1e308.bvh"));
  CHECK(b.motion[5] == 1e308);
  char full[400];
  std::snprintf(full, sizeof full, "%.6f", 1e308);  // 316 characters
  CHECK(std::string(full).size() == 316);
  CHECK(format_bvh(b).find(std::string(" ") + full + "\n") != std::string::npos);
}

TEST_CASE("hostile: BVH header counts and frame times", "[hostile][bvh]") {
  const std::string f999 = kHostile + "bvh_frames_999999999.bvh";
  const Bvh b = read_bvh(f999);
  CHECK(b.num_frames == 1);
  REQUIRE(b.warnings.size() == 1);
  CHECK(b.warnings[0] == f999 + ":12: Frames: says 999999999 but 1 frame lines follow; using 1");
  CHECK(b.motion.capacity() < 1000);  // was a 48 GB reservation

  CHECK(error_of([&] { read_bvh(kHostile + "bvh_frame_time_1e-10.bvh"); }) ==
        kHostile + "bvh_frame_time_1e-10.bvh:13: Frame Time 1e-10 s is outside 0.0001 .. 1 s (1 to 10000 fps)");
  CHECK(error_of([&] { read_bvh(kHostile + "bvh_frame_time_1000.bvh"); }) ==
        kHostile + "bvh_frame_time_1000.bvh:13: Frame Time 1000 s is outside 0.0001 .. 1 s (1 to 10000 fps)");

  const Bvh slow = read_bvh(kHostile + "bvh_1fps_long.bvh");
  CHECK(slow.fps() == 1);
  CHECK(error_of([&] { resample_bvh(slow, 10000); }) ==
        "resample: 3000 frames at 1 fps resampled to 10000 fps would be 29990001 frames x 6 channels, more than "
        "134217728 values");
  CHECK(resample_bvh(slow, 30).num_frames == 89971);
}

TEST_CASE("hostile: the BVH writer refuses non-finite values and scales linearly with joints", "[hostile][bvh]") {
  Bvh b = read_bvh(kHostile + std::string("bvh_frames_999999999.bvh"));
  b.motion[3] = NAN;
  const fs::path d = temp_dir("bvhnan");
  const std::string out = (d / "nan.bvh").string();
  CHECK(error_of([&] { write_bvh(out, b); }) == out + ": format_bvh: frame 1, value 4 is not a finite number");
  CHECK_FALSE(fs::exists(out));
  CHECK(fs::is_empty(d));  // no temporary left behind

  // 100000 joints in one level: the old writer scanned every node for every parent (1e10 steps).
  Bvh wide;
  wide.nodes.resize(100001);
  wide.nodes[0].name = "root";
  for (size_t i = 1; i < wide.nodes.size(); ++i) {
    wide.nodes[i].name = "j" + std::to_string(i);
    wide.nodes[i].parent = 0;
    wide.nodes[i].end_site = true;
  }
  wide.nodes[0].channels = {BvhChannel::Xrotation};
  wide.layout_channels();
  wide.num_frames = 1;
  wide.motion = {0.0};
  const std::string text = format_bvh(wide);
  CHECK(parse_bvh(text, "wide").nodes.size() == wide.nodes.size());
}

TEST_CASE("hostile: audio headers and samples", "[hostile][audio]") {
  const std::string flac = kHostile + "flac_2e36_samples.flac";
  CHECK(error_of([&] { read_audio(flac); }) == "read_audio: '" + flac +
                                                   "': header claims 68719476735 frames x 1 channels, more than "
                                                   "1073741824 samples");
  const std::string wav = kHostile + "wav_nan.wav";
  CHECK(error_of([&] { read_audio(wav); }) == "read_audio: '" + wav + "': sample 3 (channel 0) is not a finite number");
}

TEST_CASE("hostile: fastText binaries", "[hostile][wordvec]") {
  const std::string rows = kHostile + "fasttext_rows_huge.bin";
  CHECK(error_of([&] { WordVectors::load(rows); }) ==
        "word vectors: '" + rows +
            "': field 'input rows' is 2305843009213693953 but only 2897 bytes follow (truncated file?)");
  const std::string dict = kHostile + "fasttext_dict_2e31.bin";
  CHECK(error_of([&] { WordVectors::load(dict); }) ==
        "word vectors: '" + dict + "': field 'dict size' is 2147483647 but only 3221 bytes follow (truncated file?)");
  const std::string ftz = kHostile + "ftz_rows_wrap.ftz";
  CHECK(error_of([&] { WordVectors::load(ftz); }) ==
        "word vectors: '" + ftz + "': field 'input rows' is 4611686018427387905");

  // bucket 0: no n-gram rows to hash into; known words still read their row, unknown ones are zeros.
  const auto ref = WordVectors::load(std::string(GXL_TESTDATA) + "/wordvec/gensim/toy-model.bin");
  const auto b0 = WordVectors::load(kHostile + "fasttext_bucket_0.bin");
  CHECK_FALSE(b0->has_subwords());
  CHECK(b0->vector("zzqx") == std::vector<float>(5, 0.f));
  CHECK(b0->vector("</s>") == ref->vector("</s>"));

  // The matrix at an odd byte offset (UBSan: misaligned float loads before): the first word is "thex"
  // instead of "the"; every other vector is the original's.
  const auto odd = WordVectors::load(kHostile + "fasttext_misaligned.bin");
  for (const char* w : {"of", "anarchism", "by", "zzqx"}) CHECK(odd->vector(w) == ref->vector(w));
  CHECK(odd->vector("the") != ref->vector("the"));
}

TEST_CASE("hostile: text and word2vec vector headers", "[hostile][wordvec]") {
  const std::string vec = kHostile + "vec_dim_2e9.vec";
  CHECK(error_of([&] { WordVectors::load(vec); }) ==
        "word vectors: '" + vec + "':1: header dimension is 2000000000, expected 1..100000");
  const std::string w2v = kHostile + "word2vec_dim_2e62.bin";
  CHECK(error_of([&] { WordVectors::load(w2v); }) ==
        "word vectors: '" + w2v + "':1: header dimension is 4611686018427387904, expected 1..100000");
}

TEST_CASE("hostile: TextGrid counts", "[hostile][transcript]") {
  const std::string a = kHostile + "textgrid_count_1e300.TextGrid";
  CHECK(error_of([&] { read_textgrid(a); }) ==
        a + ": tier count 1e+300 is not a whole number of tiers the file can hold (0 values follow)");
  const std::string b = kHostile + "textgrid_intervals_1e300.TextGrid";
  CHECK(error_of([&] { read_textgrid(b); }) ==
        b + ": unexpected end of file: tier 'words' declares 1e+300 items but only 0 values follow");
}

TEST_CASE("hostile: safetensors and npy headers", "[hostile][safetensors][npy]") {
  const std::string st = kHostile + "safetensors_deep.safetensors";
  CHECK(error_of([&] { SafetensorsFile::open(st); }) == st + ": header nests deeper than 64 levels");
  const std::string npy = kHostile + "npy_shape_huge.npy";
  CHECK(error_of([&] { read_npy(npy); }) == "read_npy: '" + npy +
                                                "': field 'shape' entry 99999999999999999999 is too large: "
                                                "(99999999999999999999,)");
}

TEST_CASE("hostile: metadata.csv rows", "[hostile][dataset]") {
  const std::string t = kHostile + "metadata_traversal.csv";
  CHECK(error_of([&] { read_metadata(t); }) ==
        t + ":2: field 'prefix': '../../x' is not a plain file name (no '/', '\\', '..', control characters; valid "
            "UTF-8)");
  const std::string d = kHostile + "metadata_duplicate.csv";
  CHECK(error_of([&] { read_metadata(d); }) == d + ":4: prefix 'a' repeats line 2 (each session is listed once)");
  const std::string i = kHostile + "metadata_id_huge.csv";
  CHECK(error_of([&] { read_metadata(i); }) ==
        i + ":2: field 'main-agent_id': speaker id '99999999999' is too large (at most 6 digits)");
  const std::string u = kHostile + "metadata_not_utf8.csv";
  CHECK(error_of([&] { read_metadata(u); }) ==
        u + ":2: field 'prefix': 'ab\xff\xfe' is not a plain file name (no '/', '\\', '..', control characters; " +
            "valid UTF-8)");
}

TEST_CASE("hostile: a writer never replaces an input named like its temporary", "[hostile][atomic]") {
  const fs::path d = temp_dir("tmpname");
  const Bvh b = read_bvh(kHostile + std::string("bvh_frames_999999999.bvh"));
  const std::string in = (d / "b.bvh.tmp").string(), out = (d / "b.bvh").string();
  write_bvh(in, b);
  const std::string before = slurp(in);
  write_bvh(out, b, BvhLayout::Original, {in});
  CHECK(slurp(in) == before);  // OUT.tmp used to be the temporary: the input was renamed away
  CHECK(fs::exists(out));
  int files = 0;
  for (const auto& e : fs::directory_iterator(d)) files += e.is_regular_file();
  CHECK(files == 2);
}

TEST_CASE("hostile: every fuzzer crash input stays fixed", "[hostile][fuzz]") {
  // testdata/hostile/fuzz/<harness>-<id>: replayed through the same loader as its harness; each must end in
  // its recorded gxl::Error message (the .expected file next to it) and nothing worse.
  if (!fs::is_directory(kFuzz)) return;
  int n = 0;
  for (const auto& e : fs::directory_iterator(kFuzz)) {
    const std::string p = e.path().string();
    if (e.path().extension() == ".expected" || e.path().filename() == "README.md") continue;
    const std::string name = e.path().filename().string();
    const std::string want = slurp(p + ".expected");
    std::string got;
    const std::string harness = name.substr(0, name.find('-'));
    if (harness == "bvh") {
      got = error_of([&] {
        const Bvh b = read_bvh(p);
        (void)parse_bvh(format_bvh(b), "roundtrip");
      });
    } else if (harness == "wordvec") {
      got = error_of([&] {
        auto w = WordVectors::load(p);
        for (const char* s : {"the", "</s>", "zzqx"}) (void)w->vector(s);
      });
    } else if (harness == "textgrid") {
      got = error_of([&] { (void)read_textgrid(p); });
    } else if (harness == "tsv") {
      got = error_of([&] { (void)read_tsv(p); });
    } else if (harness == "npy") {
      got = error_of([&] { (void)read_npy(p); });
    } else if (harness == "safetensors") {
      got = error_of([&] { (void)SafetensorsFile::open(p); });
    } else if (harness == "metadata") {
      got = error_of([&] { (void)read_metadata(p); });
    } else if (harness == "audio") {
      got = error_of([&] { (void)read_audio_at(p, 16000); });
    } else {
      FAIL("unknown harness prefix in " << name);
    }
    INFO(name);
    std::string w = want;
    const std::string tag = "{path}";
    for (size_t at; (at = w.find(tag)) != std::string::npos;) w.replace(at, tag.size(), p);
    while (!w.empty() && w.back() == '\n') w.pop_back();
    CHECK(got == w);
    ++n;
  }
  WARN(n << " fuzzer crash inputs replayed");
}
