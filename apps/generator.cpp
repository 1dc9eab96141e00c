#include "apps/generator.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <unordered_set>

#include "core/error.h"
#include "data/audio.h"
#include "data/audio_features.h"
#include "data/motion_target.h"
#include "data/skeleton.h"
#include "nn/checkpoint.h"
#include "nn/inference.h"

namespace gxl::app {

namespace {
namespace fs = std::filesystem;
using nlohmann::json;

json meta_json(const std::string& ck, const std::map<std::string, std::string>& m, const std::string& key,
               bool required) {
  auto it = m.find(key);
  if (it == m.end()) {
    GXL_CHECK(!required, "checkpoint '", ck, "': metadata key \"", key, "\" is missing (not a gesturexl checkpoint?)");
    return json();
  }
  try {
    return json::parse(it->second);
  } catch (const std::exception& e) {
    fail("checkpoint '", ck, "': metadata \"", key, "\" is not valid JSON: ", e.what());
  }
}

bool all_digits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}
}  // namespace

std::string GeneratorModel::vectors_path() const {
  if (features.is_object() && features.contains("vectors") && features["vectors"].is_object() &&
      features["vectors"].contains("path") && features["vectors"]["path"].is_string())
    return features["vectors"]["path"].get<std::string>();
  return "";
}

GeneratorModel load_generator(const std::string& ck, bool raw_only) {
  GXL_CHECK(fs::exists(ck), "checkpoint '", ck, "' not found");
  GXL_CHECK(fs::is_regular_file(ck), "checkpoint '", ck, "' is not a file");
  // Header first: every metadata cross-check runs before the tensors are read.
  CheckpointInfo info = read_checkpoint_info(ck);
  GeneratorModel g;
  g.path = ck;
  g.metadata = info.metadata;
  g.config = info.config;
  const auto& m = g.metadata;
  g.config.validate();
  if (!raw_only || m.count("gesturexl.norm_stats")) {
    try {
      g.pose_stats = norm_stats_from_json(meta_json(ck, m, "gesturexl.norm_stats", true));
    } catch (const Error& e) {
      fail("checkpoint '", ck, "': gesturexl.norm_stats: ", e.what());
    }
  }
  GXL_CHECK((raw_only && !m.count("gesturexl.norm_stats")) || g.pose_stats.dim() == g.config.pose_dim, "checkpoint '",
            ck, "': gesturexl.norm_stats has ", g.pose_stats.dim(), " dims, the config's pose_dim is ",
            g.config.pose_dim);
  if (m.count("gesturexl.audio_norm")) {  // the trainer standardises audio features; generation must too
    try {
      g.audio_stats = norm_stats_from_json(meta_json(ck, m, "gesturexl.audio_norm", true));
    } catch (const Error& e) {
      fail("checkpoint '", ck, "': gesturexl.audio_norm: ", e.what());
    }
    GXL_CHECK(g.audio_stats.dim() == g.config.audio_dim, "checkpoint '", ck, "': gesturexl.audio_norm has ",
              g.audio_stats.dim(), " dims, the config's audio_dim is ", g.config.audio_dim);
    g.has_audio_stats = true;
  }
  json sp = raw_only && !m.count("gesturexl.speakers") ? json() : meta_json(ck, m, "gesturexl.speakers", true);
  if (sp.is_null())  // raw output: speakers are dense indices
    for (int64_t i = 0; i < g.config.n_speakers; ++i) sp.push_back(std::to_string(i));
  GXL_CHECK(sp.is_array() && !sp.empty(), "checkpoint '", ck, "': gesturexl.speakers must be a non-empty JSON array");
  for (const auto& s : sp) {
    GXL_CHECK(s.is_string() || s.is_number_integer(), "checkpoint '", ck,
              "': gesturexl.speakers entries must be strings or integers, got ", s.dump());
    g.speakers.push_back(s.is_string() ? s.get<std::string>() : std::to_string(s.get<long long>()));
  }
  GXL_CHECK(int64_t(g.speakers.size()) <= g.config.n_speakers, "checkpoint '", ck, "': gesturexl.speakers lists ",
            g.speakers.size(), " speakers, the config's n_speakers is ", g.config.n_speakers);
  g.skeletons = meta_json(ck, m, "gesturexl.skeletons", false);
  if (g.skeletons.is_null()) g.skeletons = json::object();
  GXL_CHECK(g.skeletons.is_object(), "checkpoint '", ck, "': gesturexl.skeletons must be a JSON object");
  // The template is needed for BVH output only; raw (.npy) generation works without it.
  auto tpl = m.find("gesturexl.bvh_template");
  if (tpl != m.end()) {
    g.bvh_template = parse_bvh(tpl->second, ck + ":gesturexl.bvh_template");
    GXL_CHECK(g.bvh_template.num_frames >= 1, "checkpoint '", ck, "': gesturexl.bvh_template has no frame");
  }
  g.features = meta_json(ck, m, "gesturexl.features", false);
  if (g.features.is_null()) g.features = json::object();
  GXL_CHECK(g.features.is_object(), "checkpoint '", ck, "': gesturexl.features must be a JSON object");
  if (g.has_template()) {
    const int J = g.bvh_template.num_joints();
    if (g.features.contains("moving_channels")) {
      std::vector<std::string> names;
      for (int n : g.bvh_template.joint_nodes()) names.push_back(g.bvh_template.nodes[size_t(n)].name);
      g.layout.moving = target_channels_from_json(g.features["moving_channels"], names,
                                                  "checkpoint '" + ck + "': gesturexl.features.moving_channels");
    }
    GXL_CHECK(g.layout.dim(J) == g.config.pose_dim, "checkpoint '", ck, "': gesturexl.bvh_template has ", J,
              " joints and ", g.layout.moving.size(), " moving channels (pose dim ", g.layout.dim(J),
              "), the config's pose_dim is ", g.config.pose_dim);
  }
  const int tpl_fps = g.has_template() ? g.bvh_template.fps() : 30;
  GXL_CHECK(!g.features.contains("fps") || g.features["fps"].is_number_integer(), "checkpoint '", ck,
            "': gesturexl.features.fps must be an integer");
  g.fps = g.features.value("fps", tpl_fps);
  GXL_CHECK(g.fps > 0 && (!g.has_template() || g.fps == tpl_fps), "checkpoint '", ck, "': gesturexl.features fps ",
            g.fps, " disagrees with the template's ", tpl_fps, " fps");
  for (const char* k : {"audio_dim", "text_dim"}) {
    if (!g.features.contains(k)) continue;
    GXL_CHECK(g.features[k].is_number_integer(), "checkpoint '", ck, "': gesturexl.features.", k,
              " must be an integer");
    const int64_t want = std::string(k) == "audio_dim" ? g.config.audio_dim : g.config.text_dim;
    GXL_CHECK(g.features[k].get<int64_t>() == want, "checkpoint '", ck, "': gesturexl.features.", k, " is ",
              g.features[k].get<int64_t>(), ", the config says ", want);
  }
  g.model = std::make_unique<GestureXL<float>>(g.config);
  load_checkpoint(ck, g.config, g.model->params());
  return g;
}

SpeakerRef resolve_speaker(const std::vector<std::string>& speakers, const std::string& value, bool allow_index,
                           const std::string& flag) {
  GXL_CHECK(!speakers.empty(), flag, ": the checkpoint lists no speakers");
  std::string list;
  for (const auto& s : speakers) list += (list.empty() ? "" : ", ") + s;
  if (allow_index && value.rfind("index:", 0) == 0) {
    const std::string n = value.substr(6);
    GXL_CHECK(all_digits(n), flag, ": '", value, "' is not index:N with an integer N");
    const long long i = std::atoll(n.c_str());
    GXL_CHECK(i < (long long)speakers.size(), flag, ": index ", i, " out of range: the checkpoint has ",
              speakers.size(), " speakers (", list, ")");
    return {i, speakers[size_t(i)]};
  }
  for (size_t i = 0; i < speakers.size(); ++i)
    if (speakers[i] == value) return {int64_t(i), speakers[i]};
  if (all_digits(value))
    for (size_t i = 0; i < speakers.size(); ++i)
      if (all_digits(speakers[i]) && std::atoll(speakers[i].c_str()) == std::atoll(value.c_str()))
        return {int64_t(i), speakers[i]};
  if (allow_index && all_digits(value)) {
    const long long i = std::atoll(value.c_str());
    GXL_CHECK(i < (long long)speakers.size(), flag, ": '", value, "' is neither a speaker id (", list,
              ") nor a dense index below ", speakers.size());
    return {i, speakers[size_t(i)]};
  }
  fail(flag, ": unknown speaker '", value, "'; the checkpoint's speakers are ", list);
}

std::vector<float> silence_audio_features(int64_t frames, int fps) { return compute_audio_features({}, frames, fps); }

std::string fit_stream(Stream& s, int64_t T, int64_t Da, int64_t Dt, int fps) {
  GXL_CHECK(s.audio.size() == size_t(s.frames * Da) && s.text.size() == size_t(s.frames * Dt),
            "fit_stream: stream holds ", s.audio.size(), " audio / ", s.text.size(), " text values for ", s.frames,
            " frames of ", Da, " / ", Dt);
  if (s.frames == T) return "";
  const std::string note = (s.frames > T ? "cut from " : "padded with silence from ") + std::to_string(s.frames) +
                           " to " + std::to_string(T) + " frames";
  if (s.frames > T) {
    s.audio.resize(size_t(T * Da));
    s.text.resize(size_t(T * Dt));
  } else {
    // Silence features are constant per frame only for digital zeros; compute exactly the missing rows.
    GXL_CHECK(Da == audio_feature_dim(), "cannot pad audio features of dim ", Da, " with silence (only the built-in ",
              audio_feature_dim(), "-dim features); give both streams ", T, " frames");
    const std::vector<float> sil = silence_audio_features(T - s.frames, fps);
    s.audio.insert(s.audio.end(), sil.begin(), sil.end());
    s.text.resize(size_t(T * Dt), 0.0f);
  }
  s.frames = T;
  return note;
}

Stream silent_stream(int64_t T, int64_t Da, int64_t Dt, int64_t speaker, int fps) {
  Stream s;
  s.frames = 0;
  s.speaker = speaker;
  fit_stream(s, T, Da, Dt, fps);
  return s;
}

int64_t audio_frames(const std::string& wav, int fps) {
  const Audio a = read_audio(wav);
  return frames_in(int64_t(a.samples.size()), a.sample_rate, fps);
}

Stream stream_from_files(const std::string& wav, const std::string& transcript, int64_t frames, const WordVectors& wv,
                         int fps) {
  Stream s;
  s.frames = frames;
  const Audio a = read_audio_at(wav, kFeatureRate);
  s.audio = compute_audio_features(a.samples, frames, fps);
  s.text = text_features(read_transcript(transcript), frames, wv, fps);
  return s;
}

std::unique_ptr<WordVectors> load_vectors_for(const std::string& path, const std::vector<std::string>& transcripts,
                                              int64_t text_dim, const std::string& flag) {
  GXL_CHECK(!path.empty(), flag, ": no word-vector model given and none recorded in the checkpoint");
  GXL_CHECK(fs::exists(path), flag, ": word-vector model '", path, "' not found");
  std::unordered_set<std::string> words;
  for (const auto& t : transcripts)
    for (const auto& w : read_transcript(t)) words.insert(w.text);
  auto wv = WordVectors::load(path, &words);
  GXL_CHECK(wv->dim() == text_dim, flag, ": word vectors '", path, "' have dim ", wv->dim(), ", the model expects ",
            text_dim);
  return wv;
}

std::vector<float> generate_raw(const GeneratorModel& g, const Stream& main, const Stream& inter,
                                const std::function<void(int64_t, int64_t)>& progress) {
  const ModelConfig& c = g.config;
  GXL_CHECK(
      main.audio.size() == size_t(main.frames * c.audio_dim) && main.text.size() == size_t(main.frames * c.text_dim),
      "generate: main-agent features do not match the model (", c.audio_dim, " audio, ", c.text_dim, " text dims)");
  GXL_CHECK(inter.audio.size() == size_t(inter.frames * c.audio_dim) &&
                inter.text.size() == size_t(inter.frames * c.text_dim),
            "generate: interlocutor features do not match the model (", c.audio_dim, " audio, ", c.text_dim,
            " text dims)");
  // A NaN in is a NaN out: say which input holds it instead of writing a file of nan.
  auto finite = [](const std::vector<float>& v, int64_t width, const char* what) {
    for (size_t k = 0; k < v.size(); ++k)
      GXL_CHECK(std::isfinite(v[k]), "generate: ", what, " hold a non-finite value at frame ", int64_t(k) / width,
                ", dim ", int64_t(k) % width);
  };
  finite(main.audio, c.audio_dim, "the main-agent audio features");
  finite(main.text, c.text_dim, "the main-agent text features");
  finite(inter.audio, c.audio_dim, "the interlocutor audio features");
  finite(inter.text, c.text_dim, "the interlocutor text features");
  std::vector<float> ma = main.audio, ia = inter.audio;
  if (g.has_audio_stats) {
    g.audio_stats.standardise(ma.data(), size_t(main.frames));
    g.audio_stats.standardise(ia.data(), size_t(inter.frames));
  }
  StreamFeatures m{ma.data(), main.text.data(), main.frames, main.speaker};
  StreamFeatures i{ia.data(), inter.text.data(), inter.frames, inter.speaker};
  std::vector<float> y = run_inference(*g.model, m, i, progress);
  for (size_t k = 0; k < y.size(); ++k)
    GXL_CHECK(std::isfinite(y[k]), "generate: checkpoint '", g.path, "' produced a non-finite pose at frame ",
              int64_t(k) / c.pose_dim, ", dim ", int64_t(k) % c.pose_dim, " (are its weights finite?)");
  return y;
}

Bvh speaker_template(const GeneratorModel& g, const std::string& id, std::string* note) {
  GXL_CHECK(g.has_template(), "checkpoint '", g.path,
            "' has no gesturexl.bvh_template, so it cannot write BVH; use --main-audio/--main-text/--raw-out");
  Bvh t = g.bvh_template;
  if (!g.skeletons.contains(id)) {
    if (note) *note = "no skeleton for speaker " + id + " in the checkpoint; using the template's bones";
    return t;
  }
  Skeleton s;
  try {
    s = skeleton_from_json(g.skeletons[id]);
  } catch (const Error& e) {
    fail("checkpoint '", g.path, "': gesturexl.skeletons.", id, ": ", e.what());
  }
  const std::vector<int> joints = t.joint_nodes();
  GXL_CHECK(s.num_joints() == int(joints.size()) && s.num_nodes() == int(t.nodes.size()), "checkpoint '", g.path,
            "': skeleton of speaker ", id, " has ", s.num_joints(), " joints / ", s.num_nodes(),
            " nodes, the template ", joints.size(), " / ", t.nodes.size());
  // Position channels replace OFFSET (docs/model-spec.md §7), so both carry the speaker's bone.
  for (size_t j = 1; j < joints.size(); ++j) {
    BvhNode& nd = t.nodes[size_t(joints[j])];
    GXL_CHECK(nd.name == s.names[j], "checkpoint '", g.path, "': skeleton of speaker ", id, " joint ", j, " is '",
              s.names[j], "', the template's is '", nd.name, "'");
    nd.offset = s.local_translation[j];
    for (size_t c = 0; c < nd.channels.size(); ++c)
      if (is_position(nd.channels[c]))
        t.frame(0)[nd.first_channel + c] = s.local_translation[j][channel_axis(nd.channels[c])];
  }
  int e = 0;
  for (auto& nd : t.nodes)
    if (nd.end_site) nd.offset = s.end_site_offset[size_t(e++)];
  return t;
}

Bvh raw_to_bvh(const GeneratorModel& g, std::vector<float> raw, const std::string& id, std::string* note) {
  const int64_t P = g.config.pose_dim;
  GXL_CHECK(!raw.empty() && raw.size() % size_t(P) == 0, "generate: output holds ", raw.size(),
            " values, not a multiple of pose_dim ", P);
  MotionTarget y;
  y.frames = int(raw.size() / size_t(P));
  y.dim = int(P);
  g.pose_stats.destandardise(raw.data(), size_t(y.frames));
  y.data = std::move(raw);
  return target_to_bvh(y, speaker_template(g, id, note), g.layout);
}

}  // namespace gxl::app
