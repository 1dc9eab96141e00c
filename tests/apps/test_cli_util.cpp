#include "test_cli_util.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <map>

#include <nlohmann/json.hpp>

#include "data/audio_features.h"
#include "data/bvh.h"
#include "data/motion_target.h"
#include "data/norm_stats.h"
#include "data/skeleton.h"
#include "data/word_vectors.h"
#include "nn/checkpoint.h"
#include "nn/model.h"

namespace fs = std::filesystem;
using nlohmann::json;

TempDir::TempDir(const std::string& name) {
  path = (fs::temp_directory_path() / ("gxl_test_" + name + "_" + std::to_string(::getpid()))).string();
  fs::remove_all(path);
  fs::create_directories(path);
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path, ec);
}

namespace {
std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}
}  // namespace

CliResult run_cli(const std::vector<std::string>& args) {
  std::string cmd = quote(GXL_BINARY);
  for (const auto& a : args) cmd += " " + quote(a);
  cmd += " 2>&1";
  CliResult r;
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int st = ::pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::string test_checkpoint(const std::string& dir, bool longer_bones_for_03, bool with_template) {
  using namespace gxl;
  const std::string vectors = fs::absolute(std::string(GXL_TESTDATA) + "/wordvec/gensim/lee_fasttext_new.bin").string();
  const int text_dim = WordVectors::load(vectors)->dim();
  Bvh bvh = read_bvh(std::string(GXL_TESTDATA) + "/bvh/genea2023_skeleton/sample1.bvh");
  const MotionTarget y = extract_target(bvh);
  NormAccumulator acc(y.dim);
  acc.add(y.data.data(), size_t(y.frames));
  const NormStats stats = acc.finish();
  const Skeleton s = skeleton_from_bvh(bvh);
  Skeleton s3 = s;
  if (longer_bones_for_03) {
    for (auto& t : s3.local_translation)
      for (auto& c : t) c *= 1.25;
    for (auto& t : s3.end_site_offset)
      for (auto& c : t) c *= 1.25;
  }
  Bvh tpl = bvh;
  tpl.num_frames = 1;
  tpl.motion.resize(size_t(tpl.num_channels));

  ModelConfig c;
  c.d_model = 16;
  c.n_head = 2;
  c.d_head = 8;
  c.d_inner = 32;
  c.n_self = 1;
  c.n_cross = 1;
  c.dropout = 0.2;
  c.dropatt = 0.0;
  c.mem_len = 60;
  c.seg_len = 30;
  c.speaker_dim = 4;
  c.n_speakers = 3;
  c.audio_dim = audio_feature_dim();
  c.text_dim = text_dim;
  c.pose_dim = y.dim;
  GestureXL<float> model(c);
  model.init(3);
  const json features = {{"fps", 30},
                         {"sample_rate", kFeatureRate},
                         {"audio_features", kAudioFeatureVersion},
                         {"audio_dim", audio_feature_dim()},
                         {"text_dim", text_dim},
                         {"pose_dim", y.dim},
                         {"vectors", {{"path", vectors}, {"size", fs::file_size(vectors)}, {"mtime", 0}}}};
  std::map<std::string, std::string> meta = {
      {"gesturexl.norm_stats", norm_stats_to_json(stats).dump()},
      {"gesturexl.speakers", json::array({"02", "03", "05"}).dump()},
      {"gesturexl.skeletons", json{{"02", skeleton_to_json(s)}, {"03", skeleton_to_json(s3)}}.dump()},
      {"gesturexl.bvh_template", format_bvh(tpl)},
      {"gesturexl.features", features.dump()},
      {"gesturexl.train_state",
       json{{"epoch", 3}, {"global_step", 120}, {"step_in_epoch", 20}, {"best_val", 0.75}, {"lanes", 2}}.dump()}};
  if (!with_template) meta.erase("gesturexl.bvh_template");
  const std::string path = dir + (with_template ? "/tiny.safetensors" : "/tiny_notemplate.safetensors");
  save_checkpoint(path, c, model.params(), meta);
  return path;
}
