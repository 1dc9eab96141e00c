// Generator: everything `gesturexl generate` does between the files and the network, usable from tests.
// Contract:
// - load_generator(ckpt) reads a trainer checkpoint (nn/checkpoint.h; metadata gesturexl.config, .norm_stats,
//   .speakers required; .skeletons, .bvh_template, .features, .train_state optional), cross-checks the
//   metadata before any tensor is read (pose_dim vs the template's joints and the norm stats, speakers vs
//   n_speakers, feature dims and fps vs the config), then loads the weights; any missing or inconsistent
//   entry is a gxl::Error naming the checkpoint and the key. Without a template only raw output works.
// - Streams carry features in the feature cache's format (data/feature_cache.h): unstandardised audio
//   features [T, Da] and text features [T, Dt]. fit_stream pads with the features of silence (audio) and zero
//   vectors (text) or cuts, so the interlocutor follows the main agent's length.
// - generate_raw standardises the audio features with the checkpoint's audio statistics (when it has them,
//   as every trainer checkpoint does) and runs nn/inference.h on both streams and returns the standardised output [T,
//   P]; raw_to_bvh de-standardises it, decodes every 6D through Gram-Schmidt and writes Euler angles into the
//   checkpoint's BVH template (the training data's channel layout) whose bones are replaced by the speaker's
//   skeleton when the checkpoint has one.
#pragma once
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/bvh.h"
#include "data/motion_target.h"
#include "data/norm_stats.h"
#include "data/transcript.h"
#include "data/word_vectors.h"
#include "nn/config.h"
#include "nn/model.h"

namespace gxl::app {

struct GeneratorModel {
  std::string path;
  std::map<std::string, std::string> metadata;
  ModelConfig config;
  std::unique_ptr<GestureXL<float>> model;
  NormStats pose_stats;
  NormStats audio_stats;  // "gesturexl.audio_norm": applied to both streams' audio features before the model
  bool has_audio_stats = false;
  std::vector<std::string> speakers;  // dataset ids; dense index = position
  nlohmann::json skeletons;           // speaker id -> skeleton json (may lack some speakers)
  Bvh bvh_template;                   // no frames when the checkpoint has none (raw output only)
  nlohmann::json features;            // the feature cache's "config" object ({} if absent)
  int fps = 30;
  TargetLayout layout;  // the moving channels of a "moving" target (features.moving_channels); written back

  bool has_template() const { return bvh_template.num_frames > 0; }
  std::string vectors_path() const;  // features.vectors.path, or "" when not recorded
};

// raw_only (generate --raw-out): .norm_stats and .speakers become optional, as raw output needs neither; without
// .speakers the speakers are the dense indices "0" .. n_speakers-1.
GeneratorModel load_generator(const std::string& checkpoint, bool raw_only = false);

// Speaker given on the command line. A dataset id matches exactly or numerically ("2" is "02"); when
// allow_index, "index:N" or a bare integer that is no id selects the dense index N.
struct SpeakerRef {
  int64_t index = 0;
  std::string id;
};
SpeakerRef resolve_speaker(const std::vector<std::string>& speakers, const std::string& value, bool allow_index,
                           const std::string& flag);

struct Stream {
  std::vector<float> audio, text;  // [frames, Da], [frames, Dt]
  int64_t frames = 0;
  int64_t speaker = 0;  // dense index
};

// Audio features of digital silence, [frames, audio_feature_dim()].
std::vector<float> silence_audio_features(int64_t frames, int fps = 30);

// Cuts or pads s to T frames (audio: silence features, which need Da == audio_feature_dim(); text: zeros).
// Returns a note for the user ("" when nothing changed).
std::string fit_stream(Stream& s, int64_t T, int64_t audio_dim, int64_t text_dim, int fps = 30);

// A silent stream of T frames (monadic use: no interlocutor).
Stream silent_stream(int64_t T, int64_t audio_dim, int64_t text_dim, int64_t speaker, int fps = 30);

// Features of a WAV (any rate, resampled to 16 kHz) and its transcript for exactly `frames` frames, as
// `gesturexl prepare` computes them.
Stream stream_from_files(const std::string& wav, const std::string& transcript, int64_t frames, const WordVectors& wv,
                         int fps = 30);

// Whole frames of a sound file's audio (prepare's tst length rule).
int64_t audio_frames(const std::string& wav, int fps = 30);

// Loads word vectors keeping only the words of `transcripts` (text formats) and checks dim == text_dim.
std::unique_ptr<WordVectors> load_vectors_for(const std::string& path, const std::vector<std::string>& transcripts,
                                              int64_t text_dim, const std::string& flag);

// Standardised output [T, P]. progress(done, total) per segment.
std::vector<float> generate_raw(const GeneratorModel& g, const Stream& main, const Stream& inter,
                                const std::function<void(int64_t, int64_t)>& progress = {});

// The template with speaker `id`'s bones (OFFSETs and frame-0 position channels); the plain template when
// the checkpoint has no skeleton for it (*note says so).
Bvh speaker_template(const GeneratorModel& g, const std::string& id, std::string* note = nullptr);

// De-standardised, decoded motion of `raw` [T, P] for speaker `id`.
Bvh raw_to_bvh(const GeneratorModel& g, std::vector<float> raw, const std::string& id, std::string* note = nullptr);

}  // namespace gxl::app
