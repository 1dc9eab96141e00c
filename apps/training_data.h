// Training data: the sessions of a feature cache in memory, standardised, with what checkpoints record of them.
// Contract:
// - `data` is a feature cache (has manifest.json) or a GENEA-layout dataset folder; a dataset is first
//   prepared into RUN/cache with the word vectors `vectors` (data/feature_cache.h).
// - Every trn and val session with motion is loaded; each matrix must have the shape the manifest gives and
//   finite values (the error names the .npy file, row and column). There is at least one training session.
// - Targets are standardised per dimension with the mean and population std over all training frames
//   (pose_stats, docs/model-spec.md §6); audio features of both streams with those of both streams over all
//   training frames (audio_stats: raw log-mel, MFCC and log-F0 sit on very different scales and would swamp
//   the speaker embedding and the text); text vectors are used as is. Generation applies the same.
// - Every session's main speaker has a skeleton (docs/model-spec.md §7); the error names speaker and session.
// - Target mode "moving": every skeleton gets the cache's moving channels (data/skeleton.h), so the FK loss
//   reads those bones from the predicted frame.
// - fingers: the session's metadata flag; the loss leaves out finger joints of sessions without (nn/fk_loss.h).
// - bvh_template: the first frame of the first training session's main-agent BVH in the dataset the cache was
//   made from, as BVH text; "" when none is found (checkpoints then carry no template).
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/norm_stats.h"
#include "data/skeleton.h"

namespace gxl::app {

struct TrainingSession {  // one training or validation file; rows are frames
  std::string name;
  int64_t frames = 0;
  int64_t main_speaker = 0, inter_speaker = 0;  // dense indices
  std::vector<float> ma, mt, ia, it;            // main/interlocutor audio [frames, Da], text [frames, Dt]
  std::vector<float> target;                    // main agent's motion [frames, P], standardised
  bool fingers = true;                          // the main agent's fingers were captured (metadata.csv)
};

struct TrainingData {
  std::string cache_dir;
  int64_t audio_dim = 0, text_dim = 0, pose_dim = 0;
  std::vector<std::string> speakers;  // dataset ids, dense index = position
  std::vector<TrainingSession> trn, val;
  NormStats pose_stats, audio_stats;
  std::vector<Skeleton> skeletons;  // per dense speaker index (default-constructed where the cache has none)
  nlohmann::json skeletons_json;    // speaker id -> skeleton, for the checkpoint
  nlohmann::json features_json;     // the cache manifest's "config"
  std::string bvh_template;
  std::string target = "paper";  // the cache's target mode; skeletons carry its moving channels
  int64_t frames_with_fingers = 0, frames_without_fingers = 0;  // training frames
};

// `run` is the run folder (RUN/cache is made there when `data` is a dataset, in target mode `target`); log gets
// one line per message. A cache made in another target mode than `target` is an error.
TrainingData load_training_data(const std::string& data, const std::string& vectors, const std::string& run,
                                const std::function<void(const std::string&)>& log,
                                const std::string& target = "paper");

}  // namespace gxl::app
