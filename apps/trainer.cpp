#include "apps/trainer.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "apps/batch.h"
#include "apps/lane_plan.h"
#include "apps/loss_plot.h"
#include "apps/train_checkpoint.h"
#include "apps/train_state.h"
#include "apps/train_step.h"
#include "apps/training_data.h"
#include "apps/validation.h"
#include "core/gemm.h"
#include "nn/checkpoint.h"
#include "nn/model.h"

namespace fs = std::filesystem;

namespace gxl::app {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

void append_line(const std::string& path, const std::string& line) {
  std::ofstream f(path, std::ios::app);
  f << line << "\n";
}

// The config file's model with the sizes of the data (said when they differ).
ModelConfig model_config(const std::string& path, const TrainingData& d,
                         const std::function<void(const std::string&)>& log) {
  ModelConfig cfg = path.empty() ? ModelConfig{} : ModelConfig::load(path);
  auto take = [&](const char* key, int64_t& field, int64_t v) {
    if (field != v)
      log(std::string("config: ") + key + " " + std::to_string(field) + " -> " + std::to_string(v) +
          " (from the data)");
    field = v;
  };
  take("audio_dim", cfg.audio_dim, d.audio_dim);
  take("text_dim", cfg.text_dim, d.text_dim);
  take("pose_dim", cfg.pose_dim, d.pose_dim);
  take("n_speakers", cfg.n_speakers, int64_t(d.speakers.size()));
  cfg.validate();
  return cfg;
}

// One run: what lives from step to step, and what the loop does between steps.
class Run {
 public:
  Run(const TrainOptions& opt, const TrainCallbacks& cb)
      : opt_(opt),
        cb_(cb),
        dir_(opt.out),
        data_(load_training_data(
            opt.data, opt.vectors, opt.out, [this](const std::string& s) { log(s); },
            opt.config.empty() ? std::string("paper") : ModelConfig::load(opt.config).target)),
        cfg_(model_config(opt.config, data_, [this](const std::string& s) { log(s); })),
        model_(cfg_),
        adam_(init_model(), adam_options()),
        step_{model_, adam_, data_.pose_stats, opt.loss, opt.clip} {
    if (data_.bvh_template.empty())
      log("note: no training BVH found next to the cache; checkpoints carry no BVH template");
    const int64_t lanes = std::min<int64_t>(opt.lanes, int64_t(data_.trn.size()));
    if (lanes < opt.lanes)
      log("lanes: " + std::to_string(opt.lanes) + " -> " + std::to_string(lanes) + " (one file per lane at most)");
    mem_ = model_.make_memory(lanes);
    fs::create_directories(dir_);
    metrics_ = (dir_ / "metrics.jsonl").string();
    last_ = checkpoint_path("last");
    best_ = checkpoint_path("best");
    if (opt.resume) {
      st_ = resume_train_checkpoint(last_, dir_.string(), cfg_, model_.params(), {&adam_, &mem_}, opt.seed);
      log("resumed at epoch " + std::to_string(st_.epoch) + ", step " + std::to_string(st_.global_step));
    } else {
      st_.seed = opt.seed;
      st_.lanes = lanes;
      st_.dropout_counter = 0;
      if (!opt.init.empty()) {
        load_checkpoint(opt.init, cfg_, model_.params(), nullptr, nullptr);
        log("initialised from " + opt.init);
      }
      std::ofstream(metrics_, std::ios::trunc);  // a fresh run starts a fresh log
    }
    st_.lr = opt.lr;
    dropout_.counter = st_.dropout_counter;
  }

  const TrainingData& data() const { return data_; }
  int64_t seg_len() const { return cfg_.seg_len; }
  TrainState& state() { return st_; }

  bool done() const {
    return (opt_.steps > 0 && st_.global_step >= opt_.steps) || (opt_.epochs > 0 && st_.epoch >= opt_.epochs);
  }

  // The epoch's lane plan; at its first step every lane's memory is empty and the loss sums start again.
  LanePlan start_epoch() {
    LanePlan plan = plan_epoch(data_.trn, mem_.lanes, cfg_.seg_len, opt_.seed, st_.epoch);
    GXL_CHECK(plan.steps > 0, "train: no file has a full segment of ", cfg_.seg_len, " frames");
    if (st_.step_in_epoch == 0) {
      mem_.reset();
      st_.epoch_loss_sum = 0;
      st_.epoch_loss_n = 0;
    }
    return plan;
  }

  StepResult step(const Batch& b) { return train_step(tape_, step_, b, mem_, dropout_, before_); }

  // Counts a step, logs it, and refreshes last.safetensors every save_steps steps.
  void record(const StepResult& r, const Batch& b, const LanePlan& plan, Clock::time_point t0) {
    if (!r.nonfinite.empty())
      fail("train: non-finite ", std::isfinite(r.loss.total) ? "gradient norm" : "loss", " at step ",
           st_.global_step + 1, " (epoch ", st_.epoch, "); ", r.nonfinite,
           "; last good checkpoint: ", fs::exists(last_) ? last_ : std::string("none"));
    const StepLoss& l = r.loss;
    StepInfo si{st_.epoch,
                st_.global_step + 1,
                st_.step_in_epoch + 1,
                plan.steps,
                opt_.steps,
                l.total,
                l.rot,
                l.pos,
                l.vel,
                l.acc,
                l.kin,
                r.grad_norm,
                0,
                0};
    ++st_.global_step;
    st_.epoch_loss_sum += l.total;
    ++st_.epoch_loss_n;
    si.frames_per_s = double(b.active.size() * size_t(b.frames)) / seconds_since(t0);
    si.elapsed_s = seconds_since(start_);
    const nlohmann::json j = {{"type", "train"},
                              {"epoch", st_.epoch},
                              {"step", st_.global_step},
                              {"loss", l.total},
                              {"rot", l.rot},
                              {"pos", l.pos},
                              {"vel", l.vel},
                              {"acc", l.acc},
                              {"kin", l.kin},
                              {"grad_norm", r.grad_norm},
                              {"frames_per_s", si.frames_per_s}};
    append_line(metrics_, j.dump());
    if (cb_.step) cb_.step(si);
    if (opt_.save_steps > 0 && st_.global_step % opt_.save_steps == 0 && st_.step_in_epoch + 1 < plan.steps) {
      TrainState next = st_;  // the state saved is "about to run the next step"
      ++next.step_in_epoch;
      save(last_, next, true);
    }
  }

  // Epoch complete: validate, keep last/best/epoch_NNNN checkpoints.
  void end_epoch() {
    const double train_loss = st_.epoch_loss_n ? st_.epoch_loss_sum / double(st_.epoch_loss_n) : std::nan("");
    st_.epoch_train_loss.push_back(train_loss);
    const double vl = data_.val.empty() ? std::nan("") : validation_loss(model_, data_, opt_.loss);
    const bool is_best = std::isfinite(vl) && vl < st_.best_val;
    if (is_best) st_.best_val = vl;
    ++st_.epoch;
    st_.step_in_epoch = 0;
    const nlohmann::json j = {{"type", "val"},
                              {"epoch", st_.epoch - 1},
                              {"step", st_.global_step},
                              {"train_loss", train_loss},
                              {"val_loss", std::isfinite(vl) ? nlohmann::json(vl) : nlohmann::json()}};
    append_line(metrics_, j.dump());
    if (cb_.validation) cb_.validation({st_.epoch - 1, st_.global_step, train_loss, vl, is_best});
    save(last_, st_, true);
    if (is_best) save(best_, st_, false);
    if (opt_.save_every > 0 && st_.epoch % opt_.save_every == 0) {
      char name[32];
      std::snprintf(name, sizeof name, "epoch_%04lld", (long long)st_.epoch);
      save(checkpoint_path(name), st_, false);
    }
  }

  // Stopped mid-epoch (by --steps): keep the exact state.
  void save_last() { save(last_, st_, true); }

  TrainResult finish() {
    TrainResult res;
    res.run_dir = dir_.string();
    res.metrics = metrics_;
    res.last_ckpt = last_;
    res.best_ckpt = best_;
    res.steps = st_.global_step;
    res.epochs = st_.epoch;
    res.first_loss = st_.epoch_train_loss.empty() ? std::nan("") : st_.epoch_train_loss.front();
    res.last_loss = st_.epoch_train_loss.empty() ? std::nan("") : st_.epoch_train_loss.back();
    res.best_val = st_.best_val;
    res.plot = (dir_ / "loss.png").string();
    try {
      write_loss_plot(metrics_, res.plot);
    } catch (const std::exception& e) {
      log(std::string("note: no loss plot: ") + e.what());
      res.plot.clear();
    }
    return res;
  }

 private:
  const TrainOptions& opt_;
  const TrainCallbacks& cb_;
  fs::path dir_;
  std::string metrics_, last_, best_;
  TrainingData data_;
  ModelConfig cfg_;
  GestureXL<float> model_;
  AdamW<float> adam_;
  StepModel step_;
  Memory<float> mem_;
  Rng dropout_{splitmix64(opt_.seed + 0xD0)};
  TrainState st_;
  Tape<float> tape_;
  StepRewind before_;
  Clock::time_point start_ = Clock::now();

  void log(const std::string& s) const {
    if (cb_.log && !opt_.quiet) cb_.log(s);
  }
  ParamStore<float>& init_model() {
    model_.init(opt_.seed);
    return model_.params();
  }
  AdamWOptions adam_options() const {
    AdamWOptions ao;
    ao.lr = opt_.lr;
    return ao;
  }
  std::string checkpoint_path(const std::string& base) const { return (dir_ / (base + ".safetensors")).string(); }
  void save(const std::string& path, const TrainState& st, bool resumable) {
    TrainState s = st;
    s.dropout_counter = dropout_.counter;
    const ResumeParts parts{&adam_, &mem_};
    save_train_checkpoint(path, dir_.string(), cfg_, model_.params(), data_, s, resumable ? &parts : nullptr);
  }
};

}  // namespace

TrainResult train(const TrainOptions& opt, const TrainCallbacks& cb) {
  if (opt.threads > 0) set_compute_threads(opt.threads);
  if (cb.log && !opt.quiet) cb.log(startup_banner());
  GXL_CHECK(opt.epochs > 0 || opt.steps > 0, "train: give --epochs N or --steps N");
  GXL_CHECK(opt.lanes > 0, "train: --lanes must be positive");
  validate(opt.loss);
  Run run(opt, cb);  // data, model, optimizer; fresh, or resumed from RUN/last.safetensors
  TrainState& st = run.state();
  Batch batch;
  while (!run.done()) {
    const LanePlan plan = run.start_epoch();
    for (; st.step_in_epoch < plan.steps && !run.done(); ++st.step_in_epoch) {
      const auto t0 = Clock::now();
      assemble_batch(plan, run.data(), st.step_in_epoch, run.seg_len(), batch);
      run.record(run.step(batch), batch, plan, t0);  // stops with the culprit named if anything is non-finite
    }
    if (st.step_in_epoch >= plan.steps)
      run.end_epoch();  // validate, checkpoint
    else
      run.save_last();  // stopped mid-epoch by --steps
  }
  return run.finish();
}

}  // namespace gxl::app
