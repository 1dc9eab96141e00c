// gesturexl features: per-file audio or text features as .npy, the same computation prepare uses.
#include <cstdio>
#include <string>
#include <unordered_set>

#include "apps/args.h"
#include "apps/commands.h"
#include "core/error.h"
#include "data/audio.h"
#include "data/audio_features.h"
#include "data/bvh.h"
#include "data/npy.h"
#include "data/transcript.h"
#include "data/word_vectors.h"

namespace gxl::app {

int cmd_features(int argc, char** argv) {
  Args a("features",
         {{"--out", true, "output .npy"},
          {"--fps", true, "motion frame rate (default 30)"},
          {"--frames", true, "number of frames (text: required; audio: default = whole frames of the audio)"},
          {"--channel", true, "audio channel, 0-based (default: downmix all channels)"},
          {"--vectors", true, "word vectors for text features"}},
         argc, argv, 2);
  const auto& pos = a.positional();
  if (a.help() || pos.size() != 2 || (pos[0] != "audio" && pos[0] != "text")) {
    std::printf("%s", a.usage("audio WAV --out A.npy [--fps 30] [--frames N] | text TSV|TextGrid --vectors MODEL "
                              "--frames N --out E.npy",
                              "  gesturexl features audio speech.wav --out a.npy\n"
                              "  gesturexl features text words.tsv --vectors cc.en.300.bin --frames 900 --out e.npy")
                          .c_str());
    return a.help() ? 0 : 2;
  }
  const int fps = int(a.integer("--fps", 30));
  GXL_CHECK(fps > 0, "features: --fps must be positive");
  const std::string out = a.str("--out");
  check_not_same_file(out, pos[1]);  // by file identity: ./m.flac, ../x/m.flac, links
  if (a.has("--vectors")) check_not_same_file(out, a.str("--vectors"));
  if (pos[0] == "audio") {
    const Audio x = read_audio_at(pos[1], kFeatureRate, int(a.integer("--channel", kDownmix)));
    const int64_t T = a.integer("--frames", frames_in(int64_t(x.samples.size()), kFeatureRate, fps));
    GXL_CHECK(T >= 0, "features: --frames must be >= 0");
    const auto f = compute_audio_features(x.samples, T, fps);
    write_npy(out, {T, audio_feature_dim()}, f.data());
    std::printf("%s: [%lld, %d] audio features (%s) from %.2f s\n", out.c_str(), (long long)T, audio_feature_dim(),
                kAudioFeatureVersion, x.seconds());
  } else {
    const int64_t T = a.integer("--frames", -1);
    GXL_CHECK(T >= 0, "features: text needs --frames N (the motion length)");
    const auto words = read_transcript(pos[1]);
    std::unordered_set<std::string> vocab;
    for (const auto& w : words) vocab.insert(w.text);
    const auto wv = WordVectors::load(a.str("--vectors"), &vocab);
    const auto f = text_features(words, T, *wv, fps);
    write_npy(out, {T, int64_t(wv->dim())}, f.data());
    std::printf("%s: [%lld, %d] text features (%s) from %zu words\n", out.c_str(), (long long)T, wv->dim(),
                wv->format().c_str(), words.size());
  }
  return 0;
}

}  // namespace gxl::app
