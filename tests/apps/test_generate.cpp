// gesturexl generate: a real 60 s speech file to a valid 1800-frame BVH, the raw .npy mode against the
// in-process generator, monadic use, stream length fitting, speaker resolution, --batch over a GENEA split
// (with a broken session), and input validation that writes nothing.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "apps/generator.h"
#include "apps/trainer.h"
#include "data/audio.h"
#include "data/audio_features.h"
#include "data/bvh.h"
#include "data/npy.h"
#include "data/transcript.h"
#include "test_cli_util.h"

using namespace gxl;
using namespace gxl::app;
namespace fs = std::filesystem;

namespace {
const std::string kWav = std::string(GXL_TESTDATA) + "/speech/beat2/2_scott_0_2_2.wav";
const std::string kGrid = std::string(GXL_TESTDATA) + "/speech/beat2/2_scott_0_2_2.TextGrid";
const std::string kWav2 = std::string(GXL_TESTDATA) + "/speech/beat2/2_scott_0_3_3.wav";
const std::string kGrid2 = std::string(GXL_TESTDATA) + "/speech/beat2/2_scott_0_3_3.TextGrid";
const std::string kTst = std::string(GXL_TESTDATA) + "/genea_tiny/tst";

bool finite_motion(const Bvh& b) {
  for (double v : b.motion)
    if (!std::isfinite(v)) return false;
  return true;
}
}  // namespace

TEST_CASE("generate: 60 s of real speech -> a valid 1800-frame BVH in the training layout", "[generate]") {
  TempDir tmp("gen60");
  const std::string ck = test_checkpoint(tmp.path);
  const std::string out = tmp.path + "/scott.bvh";
  // The WAV is 62.0 s; --seconds 60 limits the main agent to 1800 frames. The interlocutor (68 s) is cut.
  const CliResult r = run_cli({"generate", "--checkpoint", ck, "--main-wav", kWav, "--main-transcript", kGrid,
                               "--main-speaker", "02", "--inter-wav", kWav2, "--inter-transcript", kGrid2,
                               "--inter-speaker", "3", "--seconds", "60", "--out", out});
  INFO(r.output);
  REQUIRE(r.status == 0);
  CHECK(r.output.find("cut to the main agent's 1800") != std::string::npos);
  const Bvh b = read_bvh(out);
  const Bvh ref = read_bvh(std::string(GXL_TESTDATA) + "/bvh/genea2023_skeleton/sample1.bvh");
  CHECK(b.num_frames == 1800);
  CHECK(b.warnings.empty());
  CHECK(b.frame_time == Approx(1.0 / 30).epsilon(1e-4));
  CHECK(b.fps() == 30);
  CHECK(b.num_joints() == 83);
  CHECK(b.num_channels == ref.num_channels);  // the training data's layout: 6 channels on every joint
  CHECK(b.nodes.size() == ref.nodes.size());
  for (size_t n = 0; n < b.nodes.size(); ++n) CHECK(b.nodes[n].channels == ref.nodes[n].channels);
  CHECK(finite_motion(b));
  // The motion is the network's, not a constant: the root moves and some joint angle changes.
  double spread = 0;
  for (int t = 1; t < b.num_frames; ++t)
    for (int c = 0; c < b.num_channels; ++c) spread = std::max(spread, std::fabs(b.frame(t)[c] - b.frame(0)[c]));
  CHECK(spread > 1e-3);
  CHECK(!fs::exists(out + ".tmp"));
}

TEST_CASE("generate: without a limit the whole 62.0 s file gives 1860 frames; no id -> first speaker, said so",
          "[generate]") {
  TempDir tmp("gen62");
  const std::string ck = test_checkpoint(tmp.path);
  const std::string out = tmp.path + "/full.bvh";
  const CliResult r =
      run_cli({"generate", "--checkpoint", ck, "--main-wav", kWav, "--main-transcript", kGrid, "--out", out});
  INFO(r.output);
  REQUIRE(r.status == 0);
  CHECK(r.output.find("first speaker '02'") != std::string::npos);
  CHECK(r.output.find("monadic") != std::string::npos);
  const Bvh b = read_bvh(out);
  CHECK(b.num_frames == 1860);
  CHECK(finite_motion(b));
}

TEST_CASE("generate: raw mode writes the standardised output, equal to the in-process generator", "[generate]") {
  TempDir tmp("genraw");
  const std::string ck = test_checkpoint(tmp.path);
  GeneratorModel g = load_generator(ck);
  // Features as prepare computes them, for 100 frames of the main agent and 70 of the interlocutor.
  auto wv = load_vectors_for(g.vectors_path(), {kGrid, kGrid2}, g.config.text_dim, "vectors");
  Stream m = stream_from_files(kWav, kGrid, 100, *wv);
  Stream i = stream_from_files(kWav2, kGrid2, 70, *wv);
  write_npy(tmp.path + "/ma.npy", {100, g.config.audio_dim}, m.audio.data());
  write_npy(tmp.path + "/mt.npy", {100, g.config.text_dim}, m.text.data());
  write_npy(tmp.path + "/ia.npy", {70, g.config.audio_dim}, i.audio.data());
  write_npy(tmp.path + "/it.npy", {70, g.config.text_dim}, i.text.data());
  const std::string y = tmp.path + "/y.npy";
  const CliResult r = run_cli({"generate", "--checkpoint", ck, "--main-audio", tmp.path + "/ma.npy", "--main-text",
                               tmp.path + "/mt.npy", "--main-speaker", "index:1", "--inter-audio", tmp.path + "/ia.npy",
                               "--inter-text", tmp.path + "/it.npy", "--inter-speaker", "02", "--raw-out", y});
  INFO(r.output);
  REQUIRE(r.status == 0);
  CHECK(r.output.find("padded with silence from 70 to 100") != std::string::npos);
  const NpyArray got = read_npy(y);
  REQUIRE(got.shape == std::vector<int64_t>{100, g.config.pose_dim});
  // Same result in process: interlocutor padded with the features of silence.
  m.speaker = 1;
  i.speaker = 0;
  fit_stream(i, 100, g.config.audio_dim, g.config.text_dim);
  const std::vector<float> want = generate_raw(g, m, i);
  double worst = 0;
  for (size_t k = 0; k < want.size(); ++k) worst = std::max(worst, double(std::fabs(want[k] - got.data[k])));
  CHECK(worst < 1e-5);
  // The interlocutor matters: a silent one gives a different output.
  Stream silent = silent_stream(100, g.config.audio_dim, g.config.text_dim, 0);
  const std::vector<float> other = generate_raw(g, m, silent);
  double diff = 0;
  for (size_t k = 0; k < want.size(); ++k) diff = std::max(diff, double(std::fabs(want[k] - other[k])));
  CHECK(diff > 1e-4);
}

TEST_CASE("generate: a checkpoint without a BVH template still generates raw output, and says why BVH cannot be",
          "[generate]") {
  TempDir tmp("gennotpl");
  const std::string ck = test_checkpoint(tmp.path, false, /*with_template=*/false);
  const GeneratorModel g = load_generator(ck);
  CHECK(!g.has_template());
  Stream m = silent_stream(40, g.config.audio_dim, g.config.text_dim, 0);
  write_npy(tmp.path + "/ma.npy", {40, g.config.audio_dim}, m.audio.data());
  write_npy(tmp.path + "/mt.npy", {40, g.config.text_dim}, m.text.data());
  const CliResult r = run_cli({"generate", "--checkpoint", ck, "--main-audio", tmp.path + "/ma.npy", "--main-text",
                               tmp.path + "/mt.npy", "--raw-out", tmp.path + "/y.npy"});
  INFO(r.output);
  CHECK(r.status == 0);
  CHECK(read_npy(tmp.path + "/y.npy").shape == std::vector<int64_t>{40, g.config.pose_dim});
  const CliResult b = run_cli(
      {"generate", "--checkpoint", ck, "--main-wav", kWav, "--main-transcript", kGrid, "--out", tmp.path + "/o.bvh"});
  CHECK(b.status != 0);
  CHECK(b.output.find("has no gesturexl.bvh_template") != std::string::npos);
  CHECK(!fs::exists(tmp.path + "/o.bvh"));
}

TEST_CASE("generate: streams are fitted to the main agent's length with the features of silence", "[generate]") {
  const int64_t Da = audio_feature_dim(), Dt = 4;
  Stream s;
  s.frames = 3;
  s.audio.assign(size_t(3 * Da), 7.0f);
  s.text.assign(size_t(3 * Dt), 1.0f);
  CHECK(fit_stream(s, 3, Da, Dt).empty());
  CHECK(fit_stream(s, 5, Da, Dt) == "padded with silence from 3 to 5 frames");
  REQUIRE(s.audio.size() == size_t(5 * Da));
  const std::vector<float> sil = compute_audio_features(std::vector<float>(16000, 0.0f), 2);
  for (int64_t k = 0; k < 2 * Da; ++k) CHECK(s.audio[size_t(3 * Da + k)] == sil[size_t(k)]);
  CHECK(s.audio[0] == 7.0f);
  CHECK(s.text[size_t(3 * Dt)] == 0.0f);
  CHECK(fit_stream(s, 2, Da, Dt) == "cut from 5 to 2 frames");
  CHECK(s.audio.size() == size_t(2 * Da));
  CHECK(s.text.size() == size_t(2 * Dt));
  // External features of another width cannot be padded with silence.
  Stream e;
  e.frames = 1;
  e.audio.assign(8, 0.0f);
  e.text.assign(4, 0.0f);
  CHECK_THROWS_WITH(fit_stream(e, 4, 8, 4), Catch::Contains("cannot pad audio features of dim 8"));
}

TEST_CASE("generate: speakers resolve by dataset id, numerically, or by dense index where allowed", "[generate]") {
  const std::vector<std::string> sp{"02", "03", "10"};
  CHECK(resolve_speaker(sp, "03", false, "--main-speaker").index == 1);
  CHECK(resolve_speaker(sp, "3", false, "--main-speaker").index == 1);
  CHECK(resolve_speaker(sp, "10", true, "--main-speaker").index == 2);  // an id wins over an index
  CHECK(resolve_speaker(sp, "1", true, "--main-speaker").index == 1);   // no id 1: dense index
  CHECK(resolve_speaker(sp, "index:0", true, "--main-speaker").id == "02");
  CHECK_THROWS_WITH(resolve_speaker(sp, "1", false, "--main-speaker"),
                    Catch::Contains("--main-speaker") && Catch::Contains("02, 03, 10"));
  CHECK_THROWS_WITH(resolve_speaker(sp, "7", true, "--x"), Catch::Contains("neither a speaker id"));
  CHECK_THROWS_WITH(resolve_speaker(sp, "index:3", true, "--x"), Catch::Contains("out of range"));
  CHECK_THROWS_WITH(resolve_speaker(sp, "bob", true, "--x"), Catch::Contains("unknown speaker 'bob'"));
}

TEST_CASE("generate: the speaker's skeleton replaces the template's bones", "[generate]") {
  TempDir tmp("genskel");
  const std::string ck = test_checkpoint(tmp.path, /*longer_bones_for_03=*/true);
  GeneratorModel g = load_generator(ck);
  const Bvh t2 = speaker_template(g, "02"), t3 = speaker_template(g, "03");
  std::string note;
  speaker_template(g, "99", &note);
  CHECK(note.find("no skeleton for speaker 99") != std::string::npos);
  const auto joints = t2.joint_nodes();
  const Vec3 a = t2.local_translation(joints[5], 0), b = t3.local_translation(joints[5], 0);
  CHECK(b[0] == Approx(1.25 * a[0]));
  CHECK(b[1] == Approx(1.25 * a[1]));
  // and the generated BVH carries it
  std::vector<float> raw(size_t(2 * g.config.pose_dim), 0.0f);
  const Bvh out = raw_to_bvh(g, raw, "03");
  CHECK(out.local_translation(joints[5], 1)[1] == Approx(b[1]));
}

TEST_CASE("generate --batch: one BVH per session of a GENEA split; a broken session is reported and skipped",
          "[generate]") {
  TempDir tmp("genbatch");
  const std::string ck = test_checkpoint(tmp.path);
  // A copy of the tiny tst split with one extra metadata row whose files do not exist.
  const fs::path split = fs::path(tmp.path) / "tst";
  fs::copy(kTst, split, fs::copy_options::recursive);
  for (auto& e : fs::recursive_directory_iterator(split))
    fs::permissions(e.path(), fs::perms::owner_write, fs::perm_options::add);
  fs::permissions(split, fs::perms::owner_write, fs::perm_options::add);
  {
    std::ofstream m(split / "metadata.csv", std::ios::app);
    m << "tst_2023_v0_002,02,fingers_incl,03,fingers_excl\n";
    m << "tst_2023_v0_003,02,fingers_incl,03,fingers_excl\n";
  }
  // Recording 003 has every file, but its interlocutor transcript is malformed: it fails while generating.
  for (const char* role : {"main-agent", "interloctr"})
    for (const char* kind : {"wav", "tsv"})
      fs::copy_file(split / role / kind / (std::string("tst_2023_v0_001_") + role + "." + kind),
                    split / role / kind / (std::string("tst_2023_v0_003_") + role + "." + kind));
  std::ofstream(split / "interloctr" / "tsv" / "tst_2023_v0_003_interloctr.tsv", std::ios::trunc)
      << "0.5\tabc\thello\n";
  const std::string out = tmp.path + "/submission";
  const CliResult r = run_cli({"generate", "--checkpoint", ck, "--batch", split.string(), "--out", out});
  INFO(r.output);
  CHECK(r.status == 1);  // not every session could be generated
  CHECK(r.output.find("tst_2023_v0_002: missing main-agent/wav/tst_2023_v0_002_main-agent.wav") != std::string::npos);
  CHECK(r.output.find("tst_2023_v0_003: ") != std::string::npos);
  CHECK(r.output.find("tst_2023_v0_003_interloctr.tsv:1") != std::string::npos);
  CHECK(r.output.find("1 of 3 sessions written") != std::string::npos);
  CHECK(!fs::exists(out + "/tst_2023_v0_003.bvh"));
  REQUIRE(fs::exists(out + "/tst_2023_v0_001.bvh"));
  CHECK(!fs::exists(out + "/tst_2023_v0_002.bvh"));
  const Bvh b = read_bvh(out + "/tst_2023_v0_001.bvh");
  // tst length rule: whole frames of the main-agent audio (8 s)
  const Audio a = read_audio(kTst + "/main-agent/wav/tst_2023_v0_001_main-agent.wav");
  CHECK(b.num_frames == frames_in(int64_t(a.samples.size()), a.sample_rate));
  CHECK(b.num_frames == 240);
  CHECK(finite_motion(b));

  // The unmodified split generates every session and exits 0.
  const CliResult ok = run_cli({"generate", "--checkpoint", ck, "--batch", kTst, "--out", tmp.path + "/all"});
  INFO(ok.output);
  CHECK(ok.status == 0);
  CHECK(fs::exists(tmp.path + "/all/tst_2023_v0_001.bvh"));
}

TEST_CASE("generate: bad inputs are clear errors and nothing is written", "[generate]") {
  TempDir tmp("generr");
  const std::string ck = test_checkpoint(tmp.path);
  const std::string out = tmp.path + "/o.bvh";
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"generate", "--checkpoint", ck, "--main-wav", kWav, "--main-transcript", kGrid, "--out", out, "--bogus"},
       "unknown flag '--bogus'"},
      {{"generate", "--checkpoint", tmp.path + "/none.safetensors", "--main-wav", kWav, "--main-transcript", kGrid,
        "--out", out},
       "--checkpoint file"},
      {{"generate", "--checkpoint", ck, "--main-wav", tmp.path + "/none.wav", "--main-transcript", kGrid, "--out", out},
       "--main-wav file"},
      {{"generate", "--checkpoint", ck, "--main-wav", kWav, "--main-transcript", kGrid, "--out", out, "--seconds",
        "abc"},
       "--seconds expects a number"},
      {{"generate", "--checkpoint", ck, "--main-wav", kWav, "--main-transcript", kGrid, "--out", out, "--main-speaker",
        "42"},
       "--main-speaker: unknown speaker '42'"},
      {{"generate", "--checkpoint", ck, "--main-wav", kWav, "--main-transcript", kGrid, "--out", kGrid},
       "refusing to overwrite the input"},
      {{"generate", "--checkpoint", ck, "--main-wav", kWav, "--main-transcript", kGrid, "--out",
        tmp.path + "/no/dir/o.bvh"},
       "does not exist"},
      {{"generate", "--checkpoint", ck, "--main-wav", kWav, "--main-transcript", kGrid, "--out", out, "--inter-wav",
        kWav2},
       "--inter-transcript"},
      {{"generate", "--checkpoint", ck, "--main-wav", kWav, "--main-transcript", kGrid, "--out", out, "--vectors",
        tmp.path + "/none.bin"},
       "word-vector model"},
      {{"generate", "--checkpoint", kWav, "--main-wav", kWav, "--main-transcript", kGrid, "--out", out}, kWav},
      {{"generate", "--checkpoint", ck, "--main-audio", kWav, "--main-text", kWav, "--raw-out", tmp.path + "/y.npy"},
       "--main-audio"},
      {{"generate", "--checkpoint", ck, "--main-wav", kWav, "--main-transcript", kGrid, "--raw-out",
        tmp.path + "/y.npy"},
       "cannot be combined"},
      {{"generate", "--checkpoint", ck, "--batch", tmp.path, "--out", tmp.path + "/b"}, "no metadata.csv"},
  };
  for (const auto& c : cases) {
    const CliResult r = run_cli(c.args);
    INFO(r.output);
    CHECK(r.status != 0);
    CHECK(r.output.find(c.message) != std::string::npos);
  }
  CHECK(!fs::exists(out));
  CHECK(!fs::exists(tmp.path + "/y.npy"));
  CHECK(!fs::exists(tmp.path + "/b"));
  // --help explains the modes with examples and succeeds.
  const CliResult h = run_cli({"generate", "--help"});
  CHECK(h.status == 0);
  CHECK(h.output.find("examples:") != std::string::npos);
  CHECK(h.output.find("--batch") != std::string::npos);
}

TEST_CASE("generate and info read a checkpoint written by the real trainer", "[generate]") {
  TempDir tmp("gentrainer");
  {
    std::ofstream(tmp.path + "/cfg.json") << R"({"d_model": 16, "n_head": 2, "d_head": 8, "d_inner": 32, "n_self": 1,
      "n_cross": 1, "dropout": 0.1, "dropatt": 0.0, "mem_len": 60, "seg_len": 30, "speaker_dim": 4, "n_speakers": 3,
      "audio_dim": 1, "text_dim": 1, "pose_dim": 1})";
  }
  TrainOptions o;
  o.data = std::string(GXL_TESTDATA) + "/genea_tiny";
  o.vectors = std::string(GXL_TESTDATA) + "/wordvec/gensim/lee_fasttext_new.bin";
  o.config = tmp.path + "/cfg.json";
  o.out = tmp.path + "/run";
  o.steps = 2;
  o.lanes = 2;
  o.seed = 5;
  o.quiet = true;
  const TrainResult tr = train(o, {});
  REQUIRE(fs::exists(tr.last_ckpt));
  const CliResult info = run_cli({"info", tr.last_ckpt});
  INFO(info.output);
  CHECK(info.status == 0);
  CHECK(info.output.find("0:01* 1:02*") != std::string::npos);
  const CliResult r = run_cli({"generate", "--checkpoint", tr.last_ckpt, "--batch", kTst, "--out", tmp.path + "/gen"});
  INFO(r.output);
  REQUIRE(r.status == 0);
  const Bvh b = read_bvh(tmp.path + "/gen/tst_2023_v0_001.bvh");
  CHECK(b.num_frames == 240);
  CHECK(b.num_joints() == 83);
  CHECK(finite_motion(b));
}

TEST_CASE("generate --view: the HTML viewer next to the BVH, with the generated motion and both speakers' speech",
          "[generate][view]") {
  TempDir tmp("genview");
  const std::string ck = test_checkpoint(tmp.path);
  const std::string out = tmp.path + "/scott.bvh";
  const CliResult r = run_cli({"generate", "--checkpoint",    ck,   "--main-wav",  kWav,  "--main-transcript",
                               kGrid,      "--main-speaker",  "02", "--inter-wav", kWav2, "--inter-transcript",
                               kGrid2,     "--inter-speaker", "3",  "--seconds",   "4",   "--out",
                               out,        "--view"});
  INFO(r.output);
  REQUIRE(r.status == 0);
  const std::string page = tmp.path + "/scott.html";
  CHECK(r.output.find("viewer page -> " + page) != std::string::npos);
  REQUIRE(fs::exists(page));
  std::ifstream f(page);
  const std::string html((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  CHECK(html.find("<script type=\"importmap\">{\"imports\"") != std::string::npos);
  CHECK(html.find("MOTION\\nFrames: 120\\n") != std::string::npos);  // the generated 4 s, embedded
  size_t audios = 0;
  for (size_t p = 0; (p = html.find("data:audio/wav;base64,", p)) != std::string::npos; ++p) ++audios;
  CHECK(audios == 2);
  CHECK(run_cli({"generate", "--checkpoint", ck, "--main-audio", "a.npy", "--main-text", "e.npy", "--raw-out", "y.npy",
                 "--view"})
            .output.find("--view cannot be combined") != std::string::npos);
}
