// gesturexl generate: motion for the main agent from both speakers' speech, with a trained checkpoint.
// Three modes: precomputed features -> standardised .npy (--raw-out), one pair of WAV + transcript streams ->
// BVH (--out FILE.bvh), or a whole GENEA-layout split folder -> one BVH per session (--batch DIR --out DIR).
// Every input is checked before anything is read at length or written; outputs are atomic and never
// replace an input.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "apps/args.h"
#include "apps/commands.h"
#include "apps/generator.h"
#include "apps/progress.h"
#include "apps/viewer_page.h"
#include "core/error.h"
#include "data/audio_features.h"
#include "data/bvh.h"
#include "data/genea_dataset.h"
#include "data/npy.h"

namespace gxl::app {

namespace {
namespace fs = std::filesystem;

void need_file(const Args& a, const std::string& flag) {
  const std::string p = a.str(flag);
  GXL_CHECK(fs::exists(p), "generate: ", flag, " file '", p, "' not found");
  GXL_CHECK(fs::is_regular_file(p), "generate: ", flag, " '", p, "' is not a file");
}

// The output may be new, but its folder must exist and it must not be one of the inputs.
void check_output(const std::string& out, const std::string& flag, const std::vector<std::string>& inputs) {
  const fs::path parent = fs::absolute(out).parent_path();
  GXL_CHECK(fs::is_directory(parent), "generate: ", flag, " '", out, "': folder '", parent.string(),
            "' does not exist");
  GXL_CHECK(!fs::is_directory(out), "generate: ", flag, " '", out, "' is a folder, expected a file name");
  for (const auto& in : inputs)
    if (!in.empty()) check_not_same_file(out, in);
}

// Frame limit from --seconds (0 = none).
int64_t limit_frames(int64_t T, double seconds, int fps) {
  if (seconds <= 0) return T;
  const double f = std::floor(seconds * fps + 1e-9);  // compared as double: 1e300 s must not wrap an int64
  return f >= double(T) ? T : int64_t(f);
}

// generate --view: the HTML viewer next to the BVH (same name, .html), with both speakers' speech.
std::string view_path(const std::string& bvh) { return fs::path(bvh).replace_extension(".html").string(); }

void write_view(const std::string& bvh, const std::string& mw, const std::string& mt, const std::string& iw,
                const std::string& it) {
  ViewerInputs v;
  v.figures.push_back({bvh, fs::path(bvh).stem().string(), FigureRole::Main});
  v.main_speech = {"main agent", mw, mt};
  v.inter_speech = {iw.empty() && it.empty() ? "" : "interlocutor", iw, it};
  v.title = fs::path(bvh).filename().string();
  write_viewer_page(v, view_path(bvh));
}

SpeakerRef pick_speaker(const GeneratorModel& g, const Args& a, const std::string& flag, bool allow_index,
                        const char* role) {
  if (a.has(flag)) return resolve_speaker(g.speakers, a.str(flag), allow_index, flag);
  std::printf("note: no %s given; %s uses the checkpoint's first speaker '%s'\n", flag.c_str(), role,
              g.speakers[0].c_str());
  return {0, g.speakers[0]};
}

// A precomputed feature file [T, D] with D checked against the model.
NpyArray read_features(const std::string& path, const std::string& flag, int64_t dim) {
  NpyArray x;
  try {
    x = read_npy(path);
  } catch (const Error& e) {
    fail("generate: ", flag, ": ", e.what());
  }
  GXL_CHECK(x.shape.size() == 2, "generate: ", flag, " '", path, "' must be 2-D [frames, ", dim, "], has ",
            x.shape.size(), " axes");
  GXL_CHECK(x.shape[1] == dim, "generate: ", flag, " '", path, "' has ", x.shape[1],
            " features per frame, the model expects ", dim);
  GXL_CHECK(x.shape[0] > 0, "generate: ", flag, " '", path, "' has no frames");
  return x;
}

std::vector<float> fit_text(const NpyArray& text, int64_t frames, const std::string& path) {
  std::string warn;
  std::vector<float> t = fit_external_features(text, frames, path, &warn);
  if (!warn.empty()) std::printf("warning: %s\n", warn.c_str());
  return t;
}

int run_raw(const Args& a, double seconds) {
  for (const char* f : {"--main-wav", "--main-transcript", "--inter-wav", "--inter-transcript", "--out", "--batch",
                        "--vectors", "--view"})
    GXL_CHECK(!a.has(f), "generate: ", f, " cannot be combined with --main-audio/--main-text/--raw-out");
  for (const char* f : {"--main-audio", "--main-text", "--raw-out"}) a.str(f);
  for (const char* f : {"--checkpoint", "--main-audio", "--main-text"}) need_file(a, f);
  const std::string out = a.str("--raw-out");
  const bool inter = a.has("--inter-audio") || a.has("--inter-text");
  if (inter)
    for (const char* f : {"--inter-audio", "--inter-text"}) need_file(a, f);
  check_output(out, "--raw-out",
               {a.str("--checkpoint"), a.str("--main-audio"), a.str("--main-text"), a.str("--inter-audio", ""),
                a.str("--inter-text", "")});

  GeneratorModel g = load_generator(a.str("--checkpoint"), true);
  const ModelConfig& c = g.config;
  const NpyArray ma = read_features(a.str("--main-audio"), "--main-audio", c.audio_dim);
  const NpyArray mt = read_features(a.str("--main-text"), "--main-text", c.text_dim);
  const SpeakerRef ms = pick_speaker(g, a, "--main-speaker", true, "the main agent");
  Stream main;
  main.frames = ma.shape[0];
  main.audio = ma.data;
  main.text = fit_text(mt, main.frames, a.str("--main-text"));
  main.speaker = ms.index;
  const int64_t T = limit_frames(main.frames, seconds, g.fps);
  fit_stream(main, T, c.audio_dim, c.text_dim, g.fps);
  Stream other;
  if (inter) {
    const NpyArray ia = read_features(a.str("--inter-audio"), "--inter-audio", c.audio_dim);
    const NpyArray it = read_features(a.str("--inter-text"), "--inter-text", c.text_dim);
    other.frames = ia.shape[0];
    other.audio = ia.data;
    other.text = fit_text(it, other.frames, a.str("--inter-text"));
    other.speaker = pick_speaker(g, a, "--inter-speaker", true, "the interlocutor").index;
    const std::string n = fit_stream(other, T, c.audio_dim, c.text_dim, g.fps);
    if (!n.empty()) std::printf("note: interlocutor %s (the main agent's length wins)\n", n.c_str());
  } else {
    GXL_CHECK(c.audio_dim == audio_feature_dim(),
              "generate: without --inter-audio the interlocutor is silence, which "
              "needs the built-in ",
              audio_feature_dim(), "-dim audio features (this model uses ", c.audio_dim, ")");
    const int64_t isp = a.has("--inter-speaker")
                            ? resolve_speaker(g.speakers, a.str("--inter-speaker"), true, "--inter-speaker").index
                            : ms.index;
    other = silent_stream(T, c.audio_dim, c.text_dim, isp, g.fps);
    std::printf("note: no interlocutor given (monadic): the interlocutor stream is silence\n");
  }
  Progress bar(T, "generate", stdout);
  const std::vector<float> y = generate_raw(g, main, other, [&](int64_t d, int64_t) { bar.update(d); });
  bar.finish();
  write_npy(out, {T, c.pose_dim}, y.data());
  std::printf("generate: %lld frames x %lld (standardised) -> %s\n", (long long)T, (long long)c.pose_dim, out.c_str());
  return 0;
}

int run_files(const Args& a, double seconds) {
  for (const char* f : {"--inter-audio", "--inter-text", "--batch"})
    GXL_CHECK(!a.has(f), "generate: ", f, " cannot be combined with --main-wav");
  for (const char* f : {"--checkpoint", "--main-wav", "--main-transcript"}) need_file(a, f);
  const bool inter = a.has("--inter-wav") || a.has("--inter-transcript");
  if (inter)
    for (const char* f : {"--inter-wav", "--inter-transcript"}) need_file(a, f);
  const std::string out = a.str("--out");
  const std::vector<std::string> inputs{a.str("--checkpoint"),           a.str("--main-wav"),
                                        a.str("--main-transcript"),      a.str("--inter-wav", ""),
                                        a.str("--inter-transcript", ""), a.str("--vectors", "")};
  check_output(out, "--out", inputs);
  if (a.has("--view")) {
    check_output(view_path(out), "--view", inputs);
    viewer_dir();  // three.js installed: fail now, not after generating
  }

  GeneratorModel g = load_generator(a.str("--checkpoint"));
  const ModelConfig& c = g.config;
  GXL_CHECK(g.has_template(), "generate: checkpoint '", g.path,
            "' has no gesturexl.bvh_template (the trainer found no "
            "training BVH), so it cannot write BVH; use --main-audio/--main-text/--raw-out");
  GXL_CHECK(c.audio_dim == audio_feature_dim(), "generate: this checkpoint expects ", c.audio_dim,
            "-dim audio features, not the built-in ", audio_feature_dim(),
            "; use --main-audio/--raw-out with your own features");
  const std::string vectors = a.str("--vectors", g.vectors_path());
  GXL_CHECK(!vectors.empty(), "generate: the checkpoint records no word-vector model; pass --vectors MODEL");
  GXL_CHECK(fs::exists(vectors), "generate: word-vector model '", vectors, "' not found",
            a.has("--vectors") ? "" : " (path recorded in the checkpoint; pass --vectors MODEL)");
  const SpeakerRef ms = pick_speaker(g, a, "--main-speaker", false, "the main agent");
  const SpeakerRef is = inter ? pick_speaker(g, a, "--inter-speaker", false, "the interlocutor")
                              : (a.has("--inter-speaker")
                                     ? resolve_speaker(g.speakers, a.str("--inter-speaker"), false, "--inter-speaker")
                                     : ms);
  // Transcripts are parsed before the slow parts so a malformed one fails early.
  std::vector<std::string> transcripts{a.str("--main-transcript")};
  if (inter) transcripts.push_back(a.str("--inter-transcript"));
  for (const auto& t : transcripts) read_transcript(t);
  const int64_t full = audio_frames(a.str("--main-wav"), g.fps);
  GXL_CHECK(full > 0, "generate: --main-wav '", a.str("--main-wav"), "' is shorter than one frame");
  const int64_t T = limit_frames(full, seconds, g.fps);
  if (T < full) std::printf("note: --seconds %g: %lld of %lld frames\n", seconds, (long long)T, (long long)full);

  std::printf("loading word vectors %s\n", vectors.c_str());
  std::fflush(stdout);
  auto wv = load_vectors_for(vectors, transcripts, c.text_dim, a.has("--vectors") ? "--vectors" : "checkpoint vectors");
  Stream main = stream_from_files(a.str("--main-wav"), a.str("--main-transcript"), T, *wv, g.fps);
  main.speaker = ms.index;
  Stream other;
  if (inter) {
    // Features for exactly T frames: audio past its end reads as silence, beyond T is ignored (prepare's rule).
    const int64_t have = audio_frames(a.str("--inter-wav"), g.fps);
    if (have != T)
      std::printf("note: interlocutor audio has %lld frames, %s to the main agent's %lld\n", (long long)have,
                  have < T ? "padded with silence" : "cut", (long long)T);
    other = stream_from_files(a.str("--inter-wav"), a.str("--inter-transcript"), T, *wv, g.fps);
    other.speaker = is.index;
  } else {
    other = silent_stream(T, c.audio_dim, c.text_dim, is.index, g.fps);
    std::printf("note: no interlocutor given (monadic): the interlocutor stream is silence\n");
  }
  Progress bar(T, "generate", stdout);
  std::vector<float> y = generate_raw(g, main, other, [&](int64_t d, int64_t) { bar.update(d); });
  bar.finish();
  std::string note;
  const Bvh bvh = raw_to_bvh(g, std::move(y), ms.id, &note);
  if (!note.empty()) std::printf("note: %s\n", note.c_str());
  write_bvh(out, bvh, BvhLayout::Original, inputs);
  std::printf("generate: %d frames (%.2f s at %d fps), speaker %s -> %s\n", bvh.num_frames,
              bvh.num_frames / double(g.fps), g.fps, ms.id.c_str(), out.c_str());
  if (a.has("--view")) {
    write_view(out, a.str("--main-wav"), a.str("--main-transcript"), a.str("--inter-wav", ""),
               a.str("--inter-transcript", ""));
    std::printf("generate: viewer page -> %s (open it in a browser)\n", view_path(out).c_str());
  }
  return 0;
}

std::string two_digit(int id) { return (id >= 0 && id < 10 ? "0" : "") + std::to_string(id); }

int run_batch(const Args& a, double seconds) {
  for (const char* f : {"--main-wav", "--main-transcript", "--inter-wav", "--inter-transcript", "--main-speaker",
                        "--inter-speaker", "--main-audio", "--main-text", "--inter-audio", "--inter-text", "--raw-out"})
    GXL_CHECK(!a.has(f), "generate: ", f, " cannot be combined with --batch");
  need_file(a, "--checkpoint");
  const fs::path split = a.str("--batch");
  GXL_CHECK(fs::is_directory(split), "generate: --batch '", split.string(), "' is not a folder");
  const fs::path meta = split / "metadata.csv";
  GXL_CHECK(fs::exists(meta), "generate: --batch '", split.string(),
            "' has no metadata.csv (expected a GENEA split folder such as tst/)");
  const fs::path out = a.str("--out");
  GXL_CHECK(!fs::exists(out) || fs::is_directory(out), "generate: --out '", out.string(),
            "' exists and is not a folder");
  GXL_CHECK(fs::is_directory(fs::absolute(out).parent_path()), "generate: --out '", out.string(),
            "': parent folder does not exist");
  const std::vector<MetadataRow> rows = read_metadata(meta.string());
  if (a.has("--view")) viewer_dir();
  GeneratorModel g = load_generator(a.str("--checkpoint"));
  const ModelConfig& c = g.config;
  GXL_CHECK(g.has_template(), "generate: checkpoint '", g.path,
            "' has no gesturexl.bvh_template (the trainer found no "
            "training BVH), so it cannot write BVH; use --main-audio/--main-text/--raw-out");
  GXL_CHECK(c.audio_dim == audio_feature_dim(), "generate: this checkpoint expects ", c.audio_dim,
            "-dim audio features, not the built-in ", audio_feature_dim());
  const std::string vectors = a.str("--vectors", g.vectors_path());
  GXL_CHECK(!vectors.empty(), "generate: the checkpoint records no word-vector model; pass --vectors MODEL");
  GXL_CHECK(fs::exists(vectors), "generate: word-vector model '", vectors, "' not found",
            a.has("--vectors") ? "" : " (path recorded in the checkpoint; pass --vectors MODEL)");

  struct Job {
    MetadataRow row;
    std::string mw, mt, iw, it;
    SpeakerRef ms, is;
  };
  std::vector<Job> jobs;
  std::vector<std::string> failed;
  std::vector<std::string> transcripts;
  for (const auto& r : rows) {
    auto file = [&](const char* role, const char* kind) {
      return (split / role / kind / (r.prefix + "_" + role + "." + kind)).string();
    };
    Job j{r,
          file("main-agent", "wav"),
          file("main-agent", "tsv"),
          file("interloctr", "wav"),
          file("interloctr", "tsv"),
          {},
          {}};
    std::string why;
    for (const auto& p : {j.mw, j.mt, j.iw, j.it})
      if (why.empty() && !fs::exists(p)) why = "missing " + fs::relative(p, split).string();
    try {
      if (why.empty()) {
        j.ms = resolve_speaker(g.speakers, two_digit(r.main_id), false,
                               "metadata.csv:" + std::to_string(r.line) + " main agent");
        j.is = resolve_speaker(g.speakers, two_digit(r.inter_id), false,
                               "metadata.csv:" + std::to_string(r.line) + " interlocutor");
      }
    } catch (const Error& e) {
      why = e.what();
    }
    if (!why.empty()) {
      failed.push_back(r.prefix + ": " + why);
      continue;
    }
    transcripts.push_back(j.mt);
    transcripts.push_back(j.it);
    jobs.push_back(j);
  }
  for (const auto& f : failed) std::printf("skipped %s\n", f.c_str());
  GXL_CHECK(!jobs.empty(), "generate: no session of '", split.string(), "' can be generated");
  std::printf("loading word vectors %s\n", vectors.c_str());
  std::fflush(stdout);
  std::unique_ptr<WordVectors> wv;
  {
    // A malformed transcript should fail its session only, so parse them one by one for the word list.
    std::vector<std::string> ok;
    for (const auto& t : transcripts) {
      try {
        read_transcript(t);
        ok.push_back(t);
      } catch (const Error&) {
      }
    }
    wv = load_vectors_for(vectors, ok, c.text_dim, a.has("--vectors") ? "--vectors" : "checkpoint vectors");
  }
  fs::create_directories(out);
  Progress bar(int64_t(jobs.size()), "generate", stdout);
  int written = 0;
  for (size_t k = 0; k < jobs.size(); ++k) {
    const Job& j = jobs[k];
    const std::string dst = (out / (j.row.prefix + ".bvh")).string();
    try {
      const int64_t full = audio_frames(j.mw, g.fps);
      GXL_CHECK(full > 0, "main-agent audio is shorter than one frame");
      const int64_t T = limit_frames(full, seconds, g.fps);
      Stream main = stream_from_files(j.mw, j.mt, T, *wv, g.fps);
      main.speaker = j.ms.index;
      Stream other = stream_from_files(j.iw, j.it, T, *wv, g.fps);
      other.speaker = j.is.index;
      std::string note;
      const Bvh bvh = raw_to_bvh(g, generate_raw(g, main, other), j.ms.id, &note);
      if (!note.empty()) bar.note(j.row.prefix + ": " + note);
      write_bvh(dst, bvh, BvhLayout::Original, {j.mw, j.mt, j.iw, j.it, a.str("--checkpoint")});
      if (a.has("--view")) write_view(dst, j.mw, j.mt, j.iw, j.it);
      ++written;
    } catch (const std::exception& e) {
      failed.push_back(j.row.prefix + ": " + e.what());
      bar.note("failed " + j.row.prefix + ": " + e.what());
    }
    bar.update(int64_t(k + 1), j.row.prefix);
  }
  bar.finish();
  std::printf("generate: %d of %zu sessions written to %s\n", written, rows.size(), out.string().c_str());
  if (!failed.empty()) {
    std::printf("%zu session(s) not generated:\n", failed.size());
    for (const auto& f : failed) std::printf("  %s\n", f.c_str());
  }
  return failed.empty() ? 0 : 1;
}
}  // namespace

int cmd_generate(int argc, char** argv) {
  Args a("generate",
         {{"--checkpoint", true, "trained model (.safetensors written by gesturexl train)"},
          {"--main-wav", true, "main agent's speech (any libsndfile format and rate)"},
          {"--main-transcript", true, "main agent's words: GENEA .tsv or Praat .TextGrid"},
          {"--main-speaker", true, "main agent's speaker id as the dataset names it (default: the checkpoint's first)"},
          {"--inter-wav", true, "interlocutor's speech (omit both --inter-wav/--inter-transcript for monadic use)"},
          {"--inter-transcript", true, "interlocutor's words"},
          {"--inter-speaker", true, "interlocutor's speaker id"},
          {"--out", true, "output BVH (one-file mode) or output folder (--batch)"},
          {"--vectors", true, "word vectors (default: the model recorded in the checkpoint)"},
          {"--seconds", true, "generate at most this many seconds of the main agent's audio"},
          {"--batch", true, "GENEA split folder (metadata.csv, main-agent/, interloctr/): one BVH per session"},
          {"--main-audio", true, "precomputed main-agent audio features .npy [T, Da] (raw mode)"},
          {"--main-text", true, "precomputed main-agent text features .npy [T, Dt] (raw mode)"},
          {"--inter-audio", true, "precomputed interlocutor audio features .npy (raw mode)"},
          {"--inter-text", true, "precomputed interlocutor text features .npy (raw mode)"},
          {"--raw-out", true, "raw mode output: standardised network output .npy [T, P]"},
          {"--view", false, "also write the HTML viewer next to each BVH (same name, .html) with the input speech"}},
         argc, argv, 2);
  if (a.help() || argc <= 2) {
    std::printf(
        "%s",
        a.usage(
             "--checkpoint CK (--main-wav W --main-transcript T ... --out OUT.bvh | --batch SPLIT --out DIR |\n"
             "                   --main-audio A.npy --main-text E.npy ... --raw-out Y.npy)",
             "  gesturexl generate --checkpoint model.safetensors \\\n"
             "      --main-wav speech.wav --main-transcript speech.TextGrid --main-speaker 02 \\\n"
             "      --inter-wav other.wav --inter-transcript other.tsv --inter-speaker 03 --out motion.bvh\n"
             "  gesturexl generate --checkpoint model.safetensors --main-wav speech.wav \\\n"
             "      --main-transcript speech.tsv --out motion.bvh --seconds 60      # monadic, first 60 s\n"
             "  gesturexl generate ... --out motion.bvh --view   # and motion.html: open it in a browser\n"
             "  gesturexl generate --checkpoint model.safetensors --batch genea2023/tst --out submission/\n"
             "  gesturexl generate --checkpoint model.safetensors --main-audio a.npy --main-text e.npy \\\n"
             "      --main-speaker 0 --inter-audio a2.npy --inter-text e2.npy --inter-speaker 1 --raw-out y.npy\n"
             "\nSpeakers: dataset ids (\"02\" or \"2\"); in raw mode also a dense index (\"index:N\", or N when no id\n"
             "matches). The interlocutor follows the main agent's length: padded with silence or cut.\n"
             "--batch exits 1 if any session was skipped (they are listed by name; the others are written).")
            .c_str());
    return a.help() ? 0 : 2;
  }
  GXL_CHECK(a.positional().empty(), "generate: unexpected argument '", a.positional().empty() ? "" : a.positional()[0],
            "' (see gesturexl generate --help)");
  a.str("--checkpoint");  // required in every mode: fail first with its name
  const double seconds = a.real("--seconds", 0);
  GXL_CHECK(!a.has("--seconds") || (seconds > 0 && std::isfinite(seconds)),
            "generate: --seconds must be a finite number > 0, got ", seconds);
  const bool raw = a.has("--main-audio") || a.has("--main-text") || a.has("--raw-out");
  if (a.has("--batch")) {
    a.str("--out");
    return run_batch(a, seconds);
  }
  if (raw) {
    return run_raw(a, seconds);
  }
  GXL_CHECK(a.has("--main-wav"),
            "generate: give --main-wav (with --main-transcript and --out), --batch, or --main-audio "
            "(raw mode); see gesturexl generate --help");
  a.str("--main-transcript");
  a.str("--out");
  return run_files(a, seconds);
}

}  // namespace gxl::app
