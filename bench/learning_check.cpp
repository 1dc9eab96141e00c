// learning_check: does a trained GestureXL follow each dependency of the synthetic dyadic task?
//
// Contract:
// - Input: a dataset written by scripts/make_synthetic.py (--data, with truth/<prefix>.json per session) and
//   either a checkpoint (--checkpoint) or training options; without --checkpoint it trains with
//   gxl::app::train() on the dataset's trn split (prepared into RUN/cache) and checks RUN/last.safetensors.
// - Held-out sessions = the val and tst splits. Every generation starts from the WAV + TSV of both speakers
//   (stream_from_files), as `gesturexl generate` does, and is decoded to BVH Euler channels (raw_to_bvh).
// - Each metric has a threshold fixed below (kThr*), printed next to the value; "truth" columns apply the
//   same metric to the ground-truth main-agent BVH (val only) so the reader sees what a perfect model gets.
// - Controls (a broken pathway must fail): interlocutor stream replaced by silence (the head's slope on
//   the truth head turn must collapse; its correlation, which ignores the size of the effect, is
//   information only since run 6); the main agent's
//   keyword frames given the distractor's word vector (same audio, only the text says "hi"). Zeroing all
//   of the main agent's text is reported for information only (see docs/learning.md, run 6: speech with
//   no words at all is outside the training data, and a model that reads "hi" as a veto raises there).
// - Writes the figures to --json (atomic) and exits 1 when any check fails, 0 when all pass.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "apps/args.h"
#include "apps/generator.h"
#include "apps/trainer.h"
#include "core/error.h"
#include "data/bvh.h"
#include "data/forward_kinematics.h"
#include "data/genea_dataset.h"

namespace fs = std::filesystem;
using namespace gxl;
using namespace gxl::app;

namespace {

// Thresholds, fixed before looking at any result.
constexpr double kThrEnergyCorr = 0.5;      // corr(b_r_forearm.Yrotation, truth energy), mean over sessions
constexpr double kThrKeywordCm = 10.0;      // left wrist raise during keyword holds (truth: about 30 cm)
constexpr double kThrDistractorFrac = 0.3;  // distractor raise must stay below this fraction of the keyword raise
constexpr double kThrHeadCorr = 0.5;        // corr(b_neck0.Yrotation, truth head_turn)
constexpr double kThrLeanSlope = 0.3;       // |slope - 1| of generated lean vs truth lean over the 6 ids
constexpr double kThrLeanPairErr = 0.3;     // relative error of the 05-01 and 06-02 lean differences
constexpr double kThrSwapRatio = 3.0;       // swap: mean |change| head/neck over mean |change| arms/spine
// (until run 6 the silent-interlocutor control was head corr < 0.2, and zeroed text raise < 5 cm)
constexpr double kThrControlHeadSlope = 0.1;  // silent interlocutor: neck0.Y slope on head_turn below this
                                              // fraction of the slope with the real one (added after run 6)
constexpr double kThrControlSwapFrac = 0.3;   // keyword text -> "hi": raise must fall below this fraction
                                              // of the keyword raise (added after run 6, as the distractor)

struct Channel {
  const char* joint;
  const char* channel;
};
const Channel kHead[] = {{"b_neck0", "Yrotation"}, {"b_head", "Xrotation"}};
const Channel kBody[] = {{"b_r_forearm", "Yrotation"},
                         {"b_r_arm", "Zrotation"},
                         {"b_l_arm", "Zrotation"},
                         {"b_l_forearm", "Yrotation"},
                         {"b_spine1", "Zrotation"}};

int node_index(const Bvh& b, const std::string& name) {
  for (size_t i = 0; i < b.nodes.size(); ++i)
    if (b.nodes[i].name == name) return int(i);
  fail("learning_check: BVH has no joint '", name, "'");
}

// Values of joint.channel over all frames.
std::vector<double> channel(const Bvh& b, const std::string& joint, const std::string& ch) {
  const BvhNode& n = b.nodes[size_t(node_index(b, joint))];
  for (size_t c = 0; c < n.channels.size(); ++c)
    if (ch == channel_name(n.channels[c])) {
      std::vector<double> v(size_t(b.num_frames));
      for (int t = 0; t < b.num_frames; ++t) v[size_t(t)] = b.frame(t)[n.first_channel + int(c)];
      return v;
    }
  fail("learning_check: joint '", joint, "' has no channel ", ch);
}

// Height (FK y, cm) of a node over all frames.
std::vector<double> height(const Bvh& b, const std::string& joint) {
  const int n = node_index(b, joint);
  std::vector<double> v(size_t(b.num_frames));
  for (int t = 0; t < b.num_frames; ++t) v[size_t(t)] = fk_bvh_frame(b, t)[size_t(n)][1];
  return v;
}

double mean(const std::vector<double>& x) {
  return x.empty() ? NAN : std::accumulate(x.begin(), x.end(), 0.0) / x.size();
}

double corr(const std::vector<double>& a, const std::vector<double>& b) {
  const size_t n = std::min(a.size(), b.size());
  double ma = 0, mb = 0;
  for (size_t i = 0; i < n; ++i) ma += a[i], mb += b[i];
  ma /= n, mb /= n;
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < n; ++i)
    sab += (a[i] - ma) * (b[i] - mb), saa += (a[i] - ma) * (a[i] - ma), sbb += (b[i] - mb) * (b[i] - mb);
  return (saa < 1e-12 || sbb < 1e-12) ? 0.0 : sab / std::sqrt(saa * sbb);
}

// Least-squares slope of y on x: how many degrees of y per unit of x (corr alone ignores the size of an effect).
double slope_of(const std::vector<double>& y, const std::vector<double>& x) {
  const size_t n = std::min(x.size(), y.size());
  double mx = 0, my = 0;
  for (size_t i = 0; i < n; ++i) mx += x[i], my += y[i];
  mx /= n, my /= n;
  double sxy = 0, sxx = 0;
  for (size_t i = 0; i < n; ++i) sxy += (x[i] - mx) * (y[i] - my), sxx += (x[i] - mx) * (x[i] - mx);
  return sxx < 1e-12 ? 0.0 : sxy / sxx;
}

std::vector<double> jvec(const nlohmann::json& j) { return j.get<std::vector<double>>(); }

// Frames of each interval's hold (start .. end + hold_s), as the generator holds the keyword raise.
std::vector<char> hold_mask(const nlohmann::json& intervals, int64_t T, double hold_s) {
  std::vector<char> m(size_t(T), 0);
  for (const auto& iv : intervals) {
    const double a = iv[0].get<double>(), e = iv[1].get<double>() + hold_s;
    for (int64_t k = 0; k < T; ++k)
      if (k / 30.0 >= a && k / 30.0 < e) m[size_t(k)] = 1;
  }
  return m;
}

struct Raise {
  double kw = NAN, dis = NAN;  // cm above baseline
  int64_t n_kw = 0, n_dis = 0;
};

// Sums for the pooled keyword metric: wrist height during keyword holds, distractor holds, and elsewhere
// (baseline: no hold of either and the keyword raise decayed).
struct RaiseAcc {
  double s_kw = 0, s_dis = 0, s_base = 0;
  int64_t n_kw = 0, n_dis = 0, n_base = 0;
  void add(const std::vector<double>& h, const nlohmann::json& truth) {
    const int64_t T = int64_t(h.size());
    const std::vector<double> hold = jvec(truth["channels"]["keyword_hold"]);
    const std::vector<double> raise = jvec(truth["channels"]["keyword_raise"]);
    const std::vector<char> dis = hold_mask(truth["distractor_intervals"], T, 0.6);
    for (int64_t k = 0; k < T; ++k) {
      const size_t i = size_t(k);
      if (hold[i] > 0.5)
        s_kw += h[i], ++n_kw;
      else if (dis[i] && raise[i] < 0.05)
        s_dis += h[i], ++n_dis;
      else if (!dis[i] && raise[i] < 0.02)
        s_base += h[i], ++n_base;
    }
  }
  Raise get() const {
    Raise r;
    const double base = s_base / double(std::max<int64_t>(1, n_base));
    if (n_kw) r.kw = s_kw / n_kw - base;
    if (n_dis) r.dis = s_dis / n_dis - base;
    r.n_kw = n_kw, r.n_dis = n_dis;
    return r;
  }
};

struct HeldOut {
  std::string split, prefix, main_id, inter_id;
  std::string mw, mt, iw, it, main_bvh;
  nlohmann::json truth;
  int64_t T = 0;
};

std::string two_digit(int id) { return (id < 10 ? "0" : "") + std::to_string(id); }

void write_text_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    GXL_CHECK(f.good(), "learning_check: cannot write ", tmp);
    f << text;
  }
  fs::rename(tmp, path);
}

struct Row {
  std::string name, value, truth, threshold;
  bool pass;
};

}  // namespace

int main(int argc, char** argv) try {
  Args a("learning_check",
         {{"--data", true, "synthetic dataset from scripts/make_synthetic.py"},
          {"--vectors", true, "word vectors (fastText .bin) for prepare and generation"},
          {"--checkpoint", true, "check this checkpoint instead of training"},
          {"--run", true, "training run folder (default /tmp/gxl_learning_run)"},
          {"--steps", true, "optimizer steps (default 300)"},
          {"--lr", true, "learning rate (default 5e-4)"},
          {"--d-model", true, "model width (default 128)"},
          {"--seed", true, "training seed (default 1)"},
          {"--w-vel", true, "loss weight lambda_v (default 0.5)"},
          {"--w-acc", true, "loss weight lambda_a (default 0.5)"},
          {"--w-kin", true, "loss weight lambda_v2 (default 0.2)"},
          {"--dropout", true, "dropout (default 0.1)"},
          {"--threads", true, "compute threads (0 = OpenMP default)"},
          {"--json", true, "write the figures here (atomic)"}},
         argc, argv, 1);
  if (a.help()) {
    std::printf("%s", a.usage("--data SYNTH --vectors V.bin [--checkpoint CK | --run DIR --steps N]", "").c_str());
    return 0;
  }
  const fs::path data = a.str("--data");
  const std::string vectors = a.str("--vectors");
  GXL_CHECK(fs::exists(data / "rules.json"), "learning_check: --data '", data.string(),
            "' has no rules.json (not a make_synthetic.py dataset)");
  const auto t0 = std::chrono::steady_clock::now();
  auto secs = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };

  // ---- train (unless a checkpoint is given) ----
  std::string ckpt = a.str("--checkpoint", "");
  nlohmann::json report;
  if (ckpt.empty()) {
    const fs::path run = a.str("--run", "/tmp/gxl_learning_run");
    fs::create_directories(run);
    int64_t n_trn = int64_t(read_metadata((data / "trn" / "metadata.csv").string()).size());
    const int64_t d = a.integer("--d-model", 128);
    nlohmann::json cfg = {{"d_model", d},
                          {"n_head", 4},
                          {"d_head", d / 4},
                          {"d_inner", 4 * d},
                          {"n_self", 2},
                          {"n_cross", 1},
                          {"dropout", a.real("--dropout", 0.1)},
                          {"dropatt", 0.0},
                          {"mem_len", 90},
                          {"seg_len", 90},
                          {"speaker_dim", 8},
                          {"n_speakers", 6},
                          {"audio_dim", 171},
                          {"text_dim", 10},
                          {"pose_dim", 501}};
    write_text_atomic((run / "config.json").string(), cfg.dump(1));
    TrainOptions o;
    o.data = data.string();
    o.vectors = vectors;
    o.config = (run / "config.json").string();
    o.out = run.string();
    o.steps = a.integer("--steps", 300);
    o.lanes = n_trn;
    o.lr = a.real("--lr", 5e-4);
    o.seed = uint64_t(a.integer("--seed", 1));
    o.loss.vel = a.real("--w-vel", o.loss.vel);
    o.loss.acc = a.real("--w-acc", o.loss.acc);
    o.loss.kin = a.real("--w-kin", o.loss.kin);
    o.threads = int(a.integer("--threads", 0));
    TrainCallbacks cb;
    cb.log = [](const std::string& s) {
      std::printf("%s\n", s.c_str());
      std::fflush(stdout);
    };
    cb.step = [&](const StepInfo& s) {
      if (s.step % 20 == 0 || s.step == 1)
        std::printf("step %lld loss %.4f (rot %.4f) %.0f frames/s, %.0f s\n", (long long)s.step, s.total, s.rot,
                    s.frames_per_s, s.elapsed_s),
            std::fflush(stdout);
    };
    cb.validation = [](const ValInfo& v) {
      std::printf("epoch %lld: train %.4f val %.4f\n", (long long)v.epoch, v.train_loss, v.val_loss),
          std::fflush(stdout);
    };
    const TrainResult r = train(o, cb);
    ckpt = r.last_ckpt;
    report["train"] = {{"steps", r.steps},
                       {"epochs", r.epochs},
                       {"first_epoch_loss", r.first_loss},
                       {"last_epoch_loss", r.last_loss},
                       {"best_val", r.best_val},
                       {"seconds", secs()},
                       {"lr", o.lr},
                       {"lanes", o.lanes},
                       {"config", cfg}};
    std::printf("trained %lld steps in %.0f s\n", (long long)r.steps, secs());
  }
  const double t_train = secs();

  // ---- held-out sessions ----
  GeneratorModel g = load_generator(ckpt);
  std::vector<HeldOut> held;
  for (const char* split : {"val", "tst"}) {
    const fs::path sp = data / split;
    if (!fs::exists(sp / "metadata.csv")) continue;
    for (const auto& r : read_metadata((sp / "metadata.csv").string())) {
      HeldOut h;
      h.split = split, h.prefix = r.prefix, h.main_id = two_digit(r.main_id), h.inter_id = two_digit(r.inter_id);
      auto file = [&](const char* who, const char* kind) {
        return (sp / who / kind / (r.prefix + "_" + who + "." + kind)).string();
      };
      h.mw = file("main-agent", "wav"), h.mt = file("main-agent", "tsv"), h.iw = file("interloctr", "wav"),
      h.it = file("interloctr", "tsv");
      if (fs::exists(file("main-agent", "bvh"))) h.main_bvh = file("main-agent", "bvh");
      h.truth = nlohmann::json::parse(std::ifstream(sp / "truth" / (r.prefix + ".json")));
      h.T = h.truth["n_frames"].get<int64_t>();
      held.push_back(std::move(h));
    }
  }
  GXL_CHECK(held.size() >= 2, "learning_check: need at least 2 val/tst sessions in ", data.string());
  std::vector<std::string> transcripts;
  for (const auto& h : held) transcripts.push_back(h.mt), transcripts.push_back(h.it);
  auto wv = load_vectors_for(vectors, transcripts, g.config.text_dim, "--vectors");
  const std::vector<float> v_high = wv->vector("high"), v_hi = wv->vector("hi");
  {  // the text pathway can only separate keyword and distractor if their vectors differ
    const std::vector<float>& kw = v_high;
    const std::vector<float>& di = v_hi;
    double dd = 0, nk = 0;
    for (size_t i = 0; i < kw.size(); ++i) dd += (kw[i] - di[i]) * (kw[i] - di[i]), nk += kw[i] * kw[i];
    std::printf("word vectors: |v(high)| %.3f, |v(high) - v(hi)| %.3f\n", std::sqrt(nk), std::sqrt(dd));
    report["word_vectors"] = {{"norm_high", std::sqrt(nk)}, {"dist_high_hi", std::sqrt(dd)}};
    GXL_CHECK(dd > 1e-6, "learning_check: 'high' and 'hi' have the same word vector");
  }
  auto speaker = [&](const std::string& id) { return resolve_speaker(g.speakers, id, false, "speaker").index; };
  const int64_t Da = g.config.audio_dim, Dt = g.config.text_dim;

  // Streams of every held-out session.
  std::vector<Stream> mains, inters;
  for (const auto& h : held) {
    mains.push_back(stream_from_files(h.mw, h.mt, h.T, *wv, g.fps));
    mains.back().speaker = speaker(h.main_id);
    inters.push_back(stream_from_files(h.iw, h.it, h.T, *wv, g.fps));
    inters.back().speaker = speaker(h.inter_id);
  }
  auto gen = [&](const Stream& m, const Stream& i, const std::string& id) {
    return raw_to_bvh(g, generate_raw(g, m, i), id);
  };

  double s_energy = 0, s_energy_truth = 0, s_head = 0, s_head_x = 0, s_head_truth = 0, s_head_ctrl = 0;
  double s_head_slope = 0, s_head_slope_ctrl = 0;  // deg of neck0.Y per unit head_turn (truth: 20)
  int n_truth = 0;
  RaiseAcc kw_gen, kw_truth, kw_ctrl, kw_swap;
  std::map<std::string, double> lean_sum;  // speaker id -> sum over sessions of mean spine1.Zrotation
  double swap_head = 0, swap_body = 0, swap_corr = 0;
  nlohmann::json per_session = nlohmann::json::array();
  const std::vector<std::string> ids = {"01", "02", "03", "04", "05", "06"};
  for (size_t s = 0; s < held.size(); ++s) {
    const HeldOut& h = held[s];
    const auto& ch = h.truth["channels"];
    const std::vector<double> energy = jvec(ch["energy"]), head_turn = jvec(ch["head_turn"]);
    const Bvh out = gen(mains[s], inters[s], h.main_id);
    const double re = corr(channel(out, "b_r_forearm", "Yrotation"), energy);
    const double rh = corr(channel(out, "b_neck0", "Yrotation"), head_turn);
    s_head_slope += slope_of(channel(out, "b_neck0", "Yrotation"), head_turn);
    const double rhx = corr(channel(out, "b_head", "Xrotation"), head_turn);
    kw_gen.add(height(out, "b_l_wrist"), h.truth);
    s_energy += re, s_head += rh, s_head_x += rhx;
    nlohmann::json js = {
        {"session", h.prefix}, {"main", h.main_id}, {"inter", h.inter_id}, {"energy_corr", re}, {"head_corr", rh}};
    if (!h.main_bvh.empty()) {  // the same metrics on the ground truth
      const Bvh tb = read_bvh(h.main_bvh);
      s_energy_truth += corr(channel(tb, "b_r_forearm", "Yrotation"), energy);
      s_head_truth += corr(channel(tb, "b_neck0", "Yrotation"), head_turn);
      kw_truth.add(height(tb, "b_l_wrist"), h.truth);
      ++n_truth;
    }
    // Controls: silent interlocutor; main-agent text zeroed.
    const Stream silent = silent_stream(h.T, Da, Dt, inters[s].speaker, g.fps);
    const std::vector<double> neck_silent = channel(gen(mains[s], silent, h.main_id), "b_neck0", "Yrotation");
    const double rc = corr(neck_silent, head_turn);
    s_head_slope_ctrl += slope_of(neck_silent, head_turn);
    s_head_ctrl += rc;
    Stream notext = mains[s];
    std::fill(notext.text.begin(), notext.text.end(), 0.f);
    kw_ctrl.add(height(gen(notext, inters[s], h.main_id), "b_l_wrist"), h.truth);
    Stream said_hi = mains[s];  // every frame carrying v(high) now carries v(hi); the audio is untouched
    for (int64_t k = 0; k < h.T; ++k) {
      float* r = said_hi.text.data() + k * Dt;
      if (std::equal(r, r + Dt, v_high.begin())) std::copy(v_hi.begin(), v_hi.end(), r);
    }
    kw_swap.add(height(gen(said_hi, inters[s], h.main_id), "b_l_wrist"), h.truth);
    // Speaker id: the same speech with each id.
    for (const auto& id : ids) {
      Stream m = mains[s];
      m.speaker = speaker(id);
      lean_sum[id] += mean(channel(gen(m, inters[s], id), "b_spine1", "Zrotation"));
    }
    // Interlocutor swap: session s with the next session's interlocutor (cut or padded to this length).
    const size_t o = (s + 1) % held.size();
    Stream other = inters[o];
    fit_stream(other, h.T, Da, Dt, g.fps);
    const Bvh sw = gen(mains[s], other, h.main_id);
    double dh = 0, db = 0;
    for (const auto& c : kHead) {
      const auto x = channel(out, c.joint, c.channel), y = channel(sw, c.joint, c.channel);
      for (size_t k = 0; k < x.size(); ++k) dh += std::fabs(x[k] - y[k]) / (x.size() * std::size(kHead));
    }
    for (const auto& c : kBody) {
      const auto x = channel(out, c.joint, c.channel), y = channel(sw, c.joint, c.channel);
      for (size_t k = 0; k < x.size(); ++k) db += std::fabs(x[k] - y[k]) / (x.size() * std::size(kBody));
    }
    {  // the change should follow 20 * (head_turn of the new interlocutor - own), new one zero-padded
      std::vector<double> ho = jvec(held[o].truth["channels"]["head_turn"]);
      ho.resize(size_t(h.T), 0.0);
      std::vector<double> want(size_t(h.T)), got(size_t(h.T));
      const auto x = channel(out, "b_neck0", "Yrotation"), y = channel(sw, "b_neck0", "Yrotation");
      for (int64_t k = 0; k < h.T; ++k)
        want[size_t(k)] = ho[size_t(k)] - head_turn[size_t(k)], got[size_t(k)] = y[size_t(k)] - x[size_t(k)];
      swap_corr += corr(got, want);
    }
    swap_head += dh, swap_body += db;
    js["head_corr_silent_inter"] = rc;
    js["swap"] = {{"with", held[o].prefix}, {"head_change_deg", dh}, {"body_change_deg", db}};
    per_session.push_back(js);
    std::printf("%s: energy corr %.3f, head corr %.3f (silent interlocutor %.3f), swap |dhead| %.2f |dbody| %.2f deg\n",
                h.prefix.c_str(), re, rh, rc, dh, db);
    std::fflush(stdout);
  }
  const double n = double(held.size());
  const Raise rk = kw_gen.get(), rt = kw_truth.get(), rcn = kw_ctrl.get(), rsw = kw_swap.get();

  // Speaker lean: generated mean per id (centred) against the truth lean (centred).
  const nlohmann::json rules = nlohmann::json::parse(std::ifstream(data / "rules.json"));
  std::vector<double> lg, lt;
  for (const auto& id : ids) {
    lg.push_back(lean_sum[id] / n);
    lt.push_back(rules["speakers"][std::to_string(std::stoi(id))]["lean_deg"].get<double>());
  }
  const double mg = mean(lg), mt = mean(lt);
  double sxy = 0, sxx = 0;
  for (size_t i = 0; i < lg.size(); ++i) sxy += (lt[i] - mt) * (lg[i] - mg), sxx += (lt[i] - mt) * (lt[i] - mt);
  const double slope = sxy / sxx;
  const double d51 = lg[4] - lg[0], d62 = lg[5] - lg[1], t51 = lt[4] - lt[0], t62 = lt[5] - lt[1];
  const double e51 = std::fabs(d51 - t51) / std::fabs(t51), e62 = std::fabs(d62 - t62) / std::fabs(t62);

  // ---- table ----
  char buf[256];
  auto f = [&](const char* fmt, double v) {
    std::snprintf(buf, sizeof buf, fmt, v);
    return std::string(buf);
  };
  const std::string na = "-";
  std::vector<Row> rows;
  const double energy = s_energy / n, head = s_head / n, head_ctrl = s_head_ctrl / n;
  rows.push_back({"speech energy -> r forearm: corr", f("%.3f", energy),
                  n_truth ? f("%.3f", s_energy_truth / n_truth) : na, f("> %.2f", kThrEnergyCorr),
                  energy > kThrEnergyCorr});
  rows.push_back({"keyword -> l wrist raise (cm)", f("%.1f", rk.kw), n_truth ? f("%.1f", rt.kw) : na,
                  f("> %.0f", kThrKeywordCm), rk.kw > kThrKeywordCm});
  rows.push_back({"distractor 'hi' -> l wrist raise (cm)", f("%.1f", rk.dis), n_truth ? f("%.1f", rt.dis) : na,
                  f("< %.1f x keyword", kThrDistractorFrac),
                  rk.kw > kThrKeywordCm && std::isfinite(rk.dis) &&
                      rk.dis < kThrDistractorFrac * rk.kw});  // vacuous without a keyword raise
  rows.push_back({"interlocutor -> neck0.Y: corr", f("%.3f", head), n_truth ? f("%.3f", s_head_truth / n_truth) : na,
                  f("> %.2f", kThrHeadCorr), head > kThrHeadCorr});
  rows.push_back({"interlocutor -> head.X: corr (info)", f("%.3f", s_head_x / n), na, na, true});
  rows.push_back({"speaker id -> lean slope (gen/truth)", f("%.2f", slope), "1.00", f("1 +- %.1f", kThrLeanSlope),
                  std::fabs(slope - 1) < kThrLeanSlope});
  rows.push_back({"lean 05-01 (deg)", f("%+.2f", d51), f("%+.2f", t51), f("rel err < %.1f", kThrLeanPairErr),
                  e51 < kThrLeanPairErr});
  rows.push_back({"lean 06-02 (deg)", f("%+.2f", d62), f("%+.2f", t62), f("rel err < %.1f", kThrLeanPairErr),
                  e62 < kThrLeanPairErr});
  rows.push_back({"swap: |d head|/|d arms+spine|", f("%.2f", swap_head / std::max(1e-9, swap_body)), na,
                  f("> %.1f", kThrSwapRatio), swap_head > kThrSwapRatio * swap_body});
  rows.push_back({"swap: |d head| (deg) (info)", f("%.3f", swap_head / n), na, na, true});
  rows.push_back({"swap: |d arms+spine| (deg) (info)", f("%.3f", swap_body / n), na, na, true});
  rows.push_back({"swap: corr(d neck0, d head_turn) (info)", f("%.3f", swap_corr / n), na, na, true});
  const double hs = s_head_slope / n, hs_ctrl = s_head_slope_ctrl / n;
  rows.push_back({"neck0.Y deg per unit head_turn (info)", f("%.2f", hs), "20", na, true});
  rows.push_back({"control silent inter: neck0 slope (deg/unit)", f("%.2f", hs_ctrl), "0",
                  f("< %.1f x real", kThrControlHeadSlope),
                  head > kThrHeadCorr &&
                      std::fabs(hs_ctrl) <
                          kThrControlHeadSlope * std::fabs(hs)});  // a control proves nothing unless the pathway works
  rows.push_back({"silent inter: neck0 corr (info)", f("%.3f", head_ctrl), na, na, true});
  rows.push_back({"control keyword text -> 'hi': raise (cm)", f("%.1f", rsw.kw), na,
                  f("< %.1f x keyword", kThrControlSwapFrac),
                  rk.kw > kThrKeywordCm && rsw.kw < kThrControlSwapFrac * rk.kw});
  rows.push_back({"all text zeroed: keyword raise (cm) (info)", f("%.1f", rcn.kw), na, na, true});
  bool all = true;
  std::printf("\n%-42s %10s %10s %18s  %s\n", "dependency / metric", "model", "truth", "threshold", "result");
  nlohmann::json table = nlohmann::json::array();
  for (const auto& r : rows) {
    const bool info = r.threshold == na;
    if (!info) all = all && r.pass;
    std::printf("%-42s %10s %10s %18s  %s\n", r.name.c_str(), r.value.c_str(), r.truth.c_str(), r.threshold.c_str(),
                info ? "" : (r.pass ? "PASS" : "FAIL"));
    table.push_back({{"metric", r.name},
                     {"model", r.value},
                     {"truth", r.truth},
                     {"threshold", r.threshold},
                     {"pass", info ? nlohmann::json() : nlohmann::json(r.pass)}});
  }
  std::printf("lean per id 01..06 (deg, mean spine1.Z): ");
  for (double v : lg) std::printf("%.2f ", v);
  std::printf(
      "\nkeyword frames %lld, distractor frames %lld, held-out sessions %zu; check took %.0f s (train %.0f s)\n",
      (long long)rk.n_kw, (long long)rk.n_dis, held.size(), secs() - t_train, t_train);
  report["checkpoint"] = ckpt;
  report["table"] = table;
  report["lean_per_id"] = lg;
  report["sessions"] = per_session;
  report["all_pass"] = all;
  if (a.has("--json")) write_text_atomic(a.str("--json"), report.dump(1));
  std::printf("%s\n", all ? "ALL PASS" : "SOME CHECKS FAILED");
  return all ? 0 : 1;
} catch (const std::exception& e) {
  std::fprintf(stderr, "learning_check: error: %s\n", e.what());
  return 2;
}
