#include "apps/trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>

#include "apps/loss_plot.h"
#include "apps/memory_sidecar.h"
#include "core/gemm.h"
#include "core/safetensors.h"
#include "data/bvh.h"
#include "data/feature_cache.h"
#include "data/norm_stats.h"
#include "data/npy.h"
#include "data/skeleton.h"
#include "nn/adamw.h"
#include "nn/checkpoint.h"
#include "nn/model.h"

namespace fs = std::filesystem;

namespace gxl::app {

namespace {

struct Session {  // one training or validation file, in memory
  std::string name;
  int64_t frames = 0;
  int64_t main_speaker = 0, inter_speaker = 0;
  std::vector<float> ma, mt, ia, it, target;  // target standardised
};

std::vector<float> load_matrix(const std::string& path, int64_t frames, int64_t dim) {
  NpyArray a = read_npy(path);
  GXL_CHECK(a.shape.size() == 2 && a.shape[0] == frames && a.shape[1] == dim, path, ": expected shape [", frames, ", ",
            dim, "], got ",
            a.shape.size() == 2 ? std::to_string(a.shape[0]) + "x" + std::to_string(a.shape[1]) : "other");
  for (size_t i = 0; i < a.data.size(); ++i)
    GXL_CHECK(std::isfinite(a.data[i]), path, ": non-finite value at row ", i / size_t(dim), ", column ",
              i % size_t(dim));
  return std::move(a.data);
}

Session load_session(const CachedSession& c, const FeatureCache& fc) {
  Session s;
  s.name = c.name;
  s.frames = c.frames;
  s.main_speaker = c.main_speaker;
  s.inter_speaker = c.inter_speaker;
  s.ma = load_matrix(c.main_audio, c.frames, fc.audio_dim);
  s.mt = load_matrix(c.main_text, c.frames, fc.text_dim);
  s.ia = load_matrix(c.inter_audio, c.frames, fc.audio_dim);
  s.it = load_matrix(c.inter_text, c.frames, fc.text_dim);
  s.target = load_matrix(c.main_target, c.frames, fc.pose_dim);
  return s;
}

// Per epoch: files dealt to lanes. Lane b walks plan[b] in order; segment k of a file covers frames
// [k Q, (k+1) Q).
struct LanePlan {
  std::vector<std::vector<int>> files;  // per lane, session indices
  int64_t steps = 0;                    // steps in the epoch = longest lane
};

LanePlan plan_epoch(const std::vector<Session>& sessions, int64_t lanes, int64_t Q, uint64_t seed, int64_t epoch) {
  std::vector<int> order(sessions.size());
  std::iota(order.begin(), order.end(), 0);
  Rng rng(splitmix64(seed) ^ splitmix64(uint64_t(epoch) + 0x51ull));
  for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[size_t(rng.next_u64() % i)]);
  LanePlan p;
  p.files.assign(size_t(lanes), {});
  std::vector<int64_t> load(size_t(lanes), 0);
  for (int f : order) {
    const int64_t segs = sessions[size_t(f)].frames / Q;
    if (segs == 0) continue;
    size_t best = size_t(std::min_element(load.begin(), load.end()) - load.begin());
    p.files[best].push_back(f);
    load[best] += segs;
  }
  p.steps = *std::max_element(load.begin(), load.end());
  return p;
}

// Where lane b is at a given step of the epoch: (file index into plan, segment within file) or inactive.
struct LanePos {
  int file = -1;  // session index, -1 = idle
  int64_t seg = 0;
  bool new_file = false;  // first segment of a file: memory must be empty
};

LanePos lane_position(const LanePlan& p, const std::vector<Session>& sessions, int64_t b, int64_t step, int64_t Q) {
  int64_t k = step;
  for (int f : p.files[size_t(b)]) {
    const int64_t segs = sessions[size_t(f)].frames / Q;
    if (k < segs) return {f, k, k == 0};
    k -= segs;
  }
  return {};
}

std::string ckpt_name(const fs::path& run, const std::string& base) { return (run / (base + ".safetensors")).string(); }

void append_line(const std::string& path, const std::string& line) {
  std::ofstream f(path, std::ios::app);
  f << line << "\n";
}

// Memory sidecar: the lane memories at a mid-epoch checkpoint, in a safetensors file named after the step.
void save_memory(const std::string& path, const Memory<float>& mem) {
  std::vector<SafetensorsTensorRef> t;
  for (size_t s = 0; s < mem.slots.size(); ++s)
    t.push_back({"memory." + std::to_string(s), {mem.lanes, mem.mem_len, mem.d}, mem.slots[s].data()});
  std::vector<float> counts(mem.count.begin(), mem.count.end());
  t.push_back({"memory.count", {mem.lanes}, counts.data()});
  write_safetensors(path, t, {});
}

void load_memory(const std::string& path, Memory<float>& mem) {
  SafetensorsFile f = SafetensorsFile::open(path);
  for (size_t s = 0; s < mem.slots.size(); ++s) {
    const std::string key = "memory." + std::to_string(s);
    GXL_CHECK(f.entry(key).numel() == int64_t(mem.slots[s].size()), path, ": ", key, " has the wrong size");
    f.read_f32(key, mem.slots[s].data());
  }
  std::vector<float> c = f.read_f32("memory.count");
  restore_lane_counts(mem, c, path);
}

}  // namespace

TrainResult train(const TrainOptions& opt, const TrainCallbacks& cb) {
  auto log = [&](const std::string& s) {
    if (cb.log && !opt.quiet) cb.log(s);
  };
  if (opt.threads > 0) set_compute_threads(opt.threads);
  log(startup_banner());
  GXL_CHECK(opt.epochs > 0 || opt.steps > 0, "train: give --epochs N or --steps N");
  GXL_CHECK(opt.lanes > 0, "train: --lanes must be positive");
  validate(opt.loss);
  const fs::path run = opt.out;

  // ---- data ----
  std::string cache_dir = opt.data;
  if (!fs::exists(fs::path(opt.data) / "manifest.json")) {
    GXL_CHECK(fs::is_directory(opt.data), "train: --data '", opt.data,
              "' is neither a feature cache nor a dataset folder");
    GXL_CHECK(!opt.vectors.empty(),
              "train: --data is a dataset folder; pass --vectors MODEL to extract text features "
              "(or run gesturexl prepare first)");
    cache_dir = (run / "cache").string();
    PrepareOptions po;
    po.data = opt.data;
    po.out = cache_dir;
    po.vectors = opt.vectors;
    log("preparing feature cache " + cache_dir);
    PrepareReport rep = prepare_cache(po, [&](const std::string&) {});
    log("prepare: " + std::to_string(rep.computed) + " files extracted, " + std::to_string(rep.kept) + " up to date");
    for (const auto& s : rep.skipped) log("skipped: " + s);
  }
  FeatureCache fc = load_cache(cache_dir);
  std::vector<Session> trn, val;
  for (const auto& c : fc.sessions) {
    if (c.split == "trn" && !c.main_target.empty()) trn.push_back(load_session(c, fc));
    if (c.split == "val" && !c.main_target.empty()) val.push_back(load_session(c, fc));
  }
  GXL_CHECK(!trn.empty(), "train: no training sessions with motion in ", cache_dir);

  // ---- config: sizes of the data override the file's ----
  ModelConfig cfg = opt.config.empty() ? ModelConfig{} : ModelConfig::load(opt.config);
  auto take = [&](const char* key, int64_t& field, int64_t v) {
    if (field != v)
      log(std::string("config: ") + key + " " + std::to_string(field) + " -> " + std::to_string(v) +
          " (from the data)");
    field = v;
  };
  take("audio_dim", cfg.audio_dim, fc.audio_dim);
  take("text_dim", cfg.text_dim, fc.text_dim);
  take("pose_dim", cfg.pose_dim, fc.pose_dim);
  take("n_speakers", cfg.n_speakers, int64_t(fc.speakers.size()));
  cfg.validate();
  const int64_t Q = cfg.seg_len, P = cfg.pose_dim;

  // ---- standardisation (docs/model-spec.md §6) over all training frames ----
  NormAccumulator acc{static_cast<int>(P)};
  for (auto& s : trn) acc.add(s.target.data(), size_t(s.frames));
  NormStats stats = acc.finish();
  for (auto* set : {&trn, &val})
    for (auto& s : *set) stats.standardise(s.target.data(), size_t(s.frames));

  // ---- audio features: standardised per dimension over both streams of all training frames. Raw log-mel,
  // MFCC and log-F0 values sit on very different scales and would swamp the speaker embedding and the text.
  NormAccumulator audio_acc{static_cast<int>(cfg.audio_dim)};
  for (auto& s : trn) {
    audio_acc.add(s.ma.data(), size_t(s.frames));
    audio_acc.add(s.ia.data(), size_t(s.frames));
  }
  NormStats audio_stats = audio_acc.finish();
  for (auto* set : {&trn, &val})
    for (auto& s : *set) {
      audio_stats.standardise(s.ma.data(), size_t(s.frames));
      audio_stats.standardise(s.ia.data(), size_t(s.frames));
    }

  // ---- skeletons per speaker (docs/model-spec.md §7) ----
  std::vector<Skeleton> skel(fc.speakers.size());
  std::vector<bool> have_skel(fc.speakers.size(), false);
  for (size_t i = 0; i < fc.speakers.size(); ++i)
    if (fc.skeletons.contains(fc.speakers[i])) {
      skel[i] = skeleton_from_json(fc.skeletons[fc.speakers[i]]);
      have_skel[i] = true;
    }
  for (auto* set : {&trn, &val})
    for (auto& s : *set)
      GXL_CHECK(have_skel[size_t(s.main_speaker)], "train: no skeleton for speaker ",
                fc.speakers[size_t(s.main_speaker)], " (session ", s.name, ")");
  // BVH template for generation: first frame of the first training file's main-agent BVH.
  const nlohmann::json manifest = nlohmann::json::parse(std::ifstream(fs::path(cache_dir) / "manifest.json"));
  std::string bvh_template;
  {
    std::string dataset = manifest.value("dataset", std::string());
    for (const auto& c : fc.sessions) {
      if (c.split != "trn" || c.main_target.empty()) continue;
      fs::path bvh = fs::path(dataset) / c.split / "main-agent" / "bvh" / (c.name + "_main-agent.bvh");
      if (fs::exists(bvh)) {
        Bvh b = read_bvh(bvh.string());
        b.num_frames = 1;
        b.motion.resize(size_t(b.num_channels));
        b.warnings.clear();
        bvh_template = format_bvh(b);
        break;
      }
    }
    if (bvh_template.empty()) log("note: no training BVH found next to the cache; checkpoints carry no BVH template");
  }

  // ---- model, optimiser ----
  GestureXL<float> model(cfg);
  model.init(opt.seed);
  AdamWOptions ao;
  ao.lr = opt.lr;
  AdamW<float> adam(model.params(), ao);
  const int64_t lanes = std::min<int64_t>(opt.lanes, int64_t(trn.size()));
  if (lanes < opt.lanes)
    log("lanes: " + std::to_string(opt.lanes) + " -> " + std::to_string(lanes) + " (one file per lane at most)");
  Memory<float> mem = model.make_memory(lanes);
  Rng drop_rng(splitmix64(opt.seed + 0xD0));
  int64_t epoch = 0, step_in_epoch = 0, global_step = 0;
  double best_val = INFINITY;
  std::vector<double> epoch_train_loss;
  double epoch_loss_sum = 0;  // running sum of this epoch's step losses
  int64_t epoch_loss_n = 0;
  fs::create_directories(run);
  const std::string metrics = (run / "metrics.jsonl").string();
  const std::string last = ckpt_name(run, "last"), best = ckpt_name(run, "best");

  nlohmann::json skeletons_json = nlohmann::json::object();
  for (size_t i = 0; i < skel.size(); ++i)
    if (have_skel[i]) skeletons_json[fc.speakers[i]] = skeleton_to_json(skel[i]);
  const nlohmann::json features_json = manifest["config"];

  if (opt.resume) {
    GXL_CHECK(fs::exists(last), "train --resume: no checkpoint ", last);
    std::map<std::string, std::string> meta;
    load_checkpoint(last, cfg, model.params(), &adam, &meta);
    nlohmann::json st = nlohmann::json::parse(meta.at("gesturexl.train_state"));
    GXL_CHECK(st["lanes"].get<int64_t>() == lanes && st["seed"].get<uint64_t>() == opt.seed,
              "train --resume: the checkpoint was made with lanes ", st["lanes"].dump(), " and seed ",
              st["seed"].dump(), "; pass the same --lanes and --seed");
    epoch = st["epoch"];
    step_in_epoch = st["step_in_epoch"];
    global_step = st["global_step"];
    best_val = st["best_val"].is_null() ? INFINITY : st["best_val"].get<double>();
    drop_rng.counter = st["dropout_counter"];
    epoch_train_loss = st["epoch_train_loss"].get<std::vector<double>>();
    epoch_loss_sum = st["epoch_loss_sum"];
    epoch_loss_n = st["epoch_loss_n"];
    if (st.contains("memory") && !st["memory"].get<std::string>().empty())
      load_memory((run / st["memory"].get<std::string>()).string(), mem);
    log("resumed at epoch " + std::to_string(epoch) + ", step " + std::to_string(global_step));
  } else {
    if (!opt.init.empty()) {
      load_checkpoint(opt.init, cfg, model.params(), nullptr, nullptr);
      log("initialised from " + opt.init);
    }
    std::ofstream(metrics, std::ios::trunc);  // a fresh run starts a fresh log
  }

  auto save = [&](const std::string& path, bool with_memory) {
    nlohmann::json st;
    st["epoch"] = epoch;
    st["step_in_epoch"] = step_in_epoch;
    st["global_step"] = global_step;
    st["best_val"] = std::isfinite(best_val) ? nlohmann::json(best_val) : nlohmann::json();
    st["dropout_counter"] = drop_rng.counter;
    st["seed"] = opt.seed;
    st["lanes"] = lanes;
    st["lr"] = opt.lr;
    st["epoch_train_loss"] = epoch_train_loss;
    st["epoch_loss_sum"] = epoch_loss_sum;
    st["epoch_loss_n"] = epoch_loss_n;
    std::string memfile;
    if (with_memory && step_in_epoch > 0) {  // at an epoch start every lane's memory is empty anyway
      memfile = "memory-step" + std::to_string(global_step) + ".safetensors";
      save_memory((run / memfile).string(), mem);
    }
    st["memory"] = memfile;
    std::map<std::string, std::string> meta = {
        {"gesturexl.norm_stats", norm_stats_to_json(stats).dump()},
        {"gesturexl.audio_norm", norm_stats_to_json(audio_stats).dump()},
        {"gesturexl.speakers", nlohmann::json(fc.speakers).dump()},
        {"gesturexl.skeletons", skeletons_json.dump()},
        {"gesturexl.features", features_json.dump()},
        {"gesturexl.train_state", st.dump()},
    };
    if (!bvh_template.empty()) meta["gesturexl.bvh_template"] = bvh_template;
    save_checkpoint(path, cfg, model.params(), meta, with_memory ? &adam : nullptr);
    if (with_memory)  // drop sidecars no checkpoint points to any more
      for (const auto& e : fs::directory_iterator(run)) {
        const std::string n = e.path().filename().string();
        if (n.rfind("memory-step", 0) == 0 && n != memfile) fs::remove(e.path());
      }
  };

  // Validation: every val file from empty memory, eval mode, no-grad; mean of the per-segment total loss.
  auto validate_now = [&]() {
    if (val.empty()) return std::nan("");
    double sum = 0;
    int64_t n = 0;
    Tape<float> tape;
    NoGradGuard<float> ng(tape);
    Rng r(0);
    Context<float> ctx{tape, model.params(), r, false};
    for (const auto& s : val) {
      Memory<float> m = model.make_memory(1);
      for (int64_t t0 = 0; t0 + Q <= s.frames; t0 += Q) {
        SegmentInput<float> in;
        in.lanes = 1;
        in.frames = Q;
        in.main_audio = s.ma.data() + t0 * cfg.audio_dim;
        in.main_text = s.mt.data() + t0 * cfg.text_dim;
        in.inter_audio = s.ia.data() + t0 * cfg.audio_dim;
        in.inter_text = s.it.data() + t0 * cfg.text_dim;
        in.main_speaker = {s.main_speaker};
        in.inter_speaker = {s.inter_speaker};
        Var<float> y = model.forward(ctx, in, m);
        Var<float> tgt = tape.input({1, Q, P}, s.target.data() + t0 * P, false);
        FkLossTerms<float> l = fk_loss(y, tgt, stats, {&skel[size_t(s.main_speaker)]}, opt.loss);
        sum += l.total.item();
        ++n;
        tape.clear();
      }
    }
    return n ? sum / double(n) : std::nan("");
  };

  // ---- the loop ----
  TrainResult res;
  res.run_dir = run.string();
  res.metrics = metrics;
  res.last_ckpt = last;
  res.best_ckpt = best;
  std::vector<float> ma(size_t(lanes * Q * cfg.audio_dim)), mt(size_t(lanes * Q * cfg.text_dim)),
      ia(size_t(lanes * Q * cfg.audio_dim)), it(size_t(lanes * Q * cfg.text_dim)), tg(size_t(lanes * Q * P));
  Tape<float> tape;
  const auto t_start = std::chrono::steady_clock::now();
  bool done = opt.steps > 0 && global_step >= opt.steps;
  if (opt.epochs > 0 && epoch >= opt.epochs) done = true;
  while (!done) {
    LanePlan plan = plan_epoch(trn, lanes, Q, opt.seed, epoch);
    GXL_CHECK(plan.steps > 0, "train: no file has a full segment of ", Q, " frames");
    if (step_in_epoch == 0) {
      mem.reset();
      epoch_loss_sum = 0;
      epoch_loss_n = 0;
    }
    for (; step_in_epoch < plan.steps && !done; ++step_in_epoch) {
      const auto t0 = std::chrono::steady_clock::now();
      std::vector<int64_t> active, ms(size_t(lanes), 0), is(size_t(lanes), 0);
      std::vector<const Skeleton*> sk;
      for (int64_t b = 0; b < lanes; ++b) {
        LanePos pos = lane_position(plan, trn, b, step_in_epoch, Q);
        if (pos.new_file || pos.file < 0) mem.reset_lane(b);
        auto fill = [&](std::vector<float>& dst, const std::vector<float>* src, int64_t dim) {
          float* d = dst.data() + b * Q * dim;
          if (!src)
            std::memset(d, 0, sizeof(float) * size_t(Q * dim));
          else
            std::memcpy(d, src->data() + pos.seg * Q * dim, sizeof(float) * size_t(Q * dim));
        };
        const Session* s = pos.file >= 0 ? &trn[size_t(pos.file)] : nullptr;
        fill(ma, s ? &s->ma : nullptr, cfg.audio_dim);
        fill(mt, s ? &s->mt : nullptr, cfg.text_dim);
        fill(ia, s ? &s->ia : nullptr, cfg.audio_dim);
        fill(it, s ? &s->it : nullptr, cfg.text_dim);
        fill(tg, s ? &s->target : nullptr, P);
        if (s) {
          active.push_back(b);
          ms[size_t(b)] = s->main_speaker;
          is[size_t(b)] = s->inter_speaker;
          sk.push_back(&skel[size_t(s->main_speaker)]);
        }
      }
      SegmentInput<float> in;
      in.lanes = lanes;
      in.frames = Q;
      in.main_audio = ma.data();
      in.main_text = mt.data();
      in.inter_audio = ia.data();
      in.inter_text = it.data();
      in.main_speaker = ms;
      in.inter_speaker = is;
      Context<float> ctx{tape, model.params(), drop_rng, true};
      Var<float> y = model.forward(ctx, in, mem);
      Var<float> target = tape.input({lanes, Q, P}, tg.data(), false);
      if (int64_t(active.size()) < lanes) {  // idle lanes take no part in the loss
        y = reshape(index_select(reshape(y, Shape{lanes, Q * P}), active), Shape{int64_t(active.size()), Q, P});
        target =
            reshape(index_select(reshape(target, Shape{lanes, Q * P}), active), Shape{int64_t(active.size()), Q, P});
      }
      FkLossTerms<float> l = fk_loss(y, target, stats, sk, opt.loss);
      const double loss = l.total.item();
      tape.backward(l.total);
      const double gnorm = adam.clip_grad_norm(opt.clip > 0 ? opt.clip : INFINITY);
      if (!std::isfinite(loss) || !std::isfinite(gnorm)) {
        std::string where = tape.find_nonfinite();
        fail("train: non-finite ", std::isfinite(loss) ? "gradient norm" : "loss", " at step ", global_step + 1,
             " (epoch ", epoch, "); first non-finite: ", where.empty() ? "none on the tape" : where,
             "; last good checkpoint: ", fs::exists(last) ? last : std::string("none"));
      }
      adam.step();
      model.params().zero_grad();
      StepInfo si{epoch,        global_step + 1, step_in_epoch + 1, plan.steps,   opt.steps, loss, l.rot.item(),
                  l.pos.item(), l.vel.item(),    l.acc.item(),      l.kin.item(), gnorm,     0,    0};
      tape.clear();
      ++global_step;
      epoch_loss_sum += loss;
      ++epoch_loss_n;
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      si.frames_per_s = double(active.size() * size_t(Q)) / dt;
      si.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
      nlohmann::json j = {{"type", "train"},
                          {"epoch", epoch},
                          {"step", global_step},
                          {"loss", loss},
                          {"rot", si.rot},
                          {"pos", si.pos},
                          {"vel", si.vel},
                          {"acc", si.acc},
                          {"kin", si.kin},
                          {"grad_norm", gnorm},
                          {"frames_per_s", si.frames_per_s}};
      append_line(metrics, j.dump());
      if (cb.step) cb.step(si);
      if (opt.steps > 0 && global_step >= opt.steps) done = true;
      if (opt.save_steps > 0 && global_step % opt.save_steps == 0 && step_in_epoch + 1 < plan.steps) {
        ++step_in_epoch;  // the state saved is "about to run the next step"
        save(last, true);
        --step_in_epoch;
      }
    }
    if (step_in_epoch >= plan.steps) {  // epoch complete: validate, checkpoint
      const double train_loss = epoch_loss_n ? epoch_loss_sum / double(epoch_loss_n) : std::nan("");
      epoch_train_loss.push_back(train_loss);
      const double vl = validate_now();
      const bool is_best = std::isfinite(vl) && vl < best_val;
      if (is_best) best_val = vl;
      ++epoch;
      step_in_epoch = 0;
      nlohmann::json j = {{"type", "val"},
                          {"epoch", epoch - 1},
                          {"step", global_step},
                          {"train_loss", train_loss},
                          {"val_loss", std::isfinite(vl) ? nlohmann::json(vl) : nlohmann::json()}};
      append_line(metrics, j.dump());
      if (cb.validation) cb.validation({epoch - 1, global_step, train_loss, vl, is_best});
      save(last, true);
      if (is_best) save(best, false);
      if (opt.save_every > 0 && epoch % opt.save_every == 0) {
        char name[32];
        std::snprintf(name, sizeof name, "epoch_%04lld", (long long)epoch);
        save(ckpt_name(run, name), false);
      }
      if (opt.epochs > 0 && epoch >= opt.epochs) done = true;
    } else {
      save(last, true);  // stopped mid-epoch by --steps: keep the exact state
    }
  }
  res.steps = global_step;
  res.epochs = epoch;
  res.first_loss = epoch_train_loss.empty() ? std::nan("") : epoch_train_loss.front();
  res.last_loss = epoch_train_loss.empty() ? std::nan("") : epoch_train_loss.back();
  res.best_val = best_val;
  res.plot = (run / "loss.png").string();
  try {
    write_loss_plot(metrics, res.plot);
  } catch (const std::exception& e) {
    log(std::string("note: no loss plot: ") + e.what());
    res.plot.clear();
  }
  return res;
}

}  // namespace gxl::app
