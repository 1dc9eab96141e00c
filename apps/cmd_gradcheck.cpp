// gesturexl gradcheck: finite-difference check of the whole model's backward (GestureXL<double> over three
// segments with growing memory and dropout on under fixed masks) and of the FK loss on a real skeleton.
// A teaching and debugging tool: prints the worst relative error per parameter tensor and PASS/FAIL.
// --list names every check it can run: single ops and layers (check_op on small random inputs, with an
// independent forward reference where one is short to write) besides the model and the FK loss; --only NAME runs
// one of them and --verbose prints the worst elements of each tensor (analytic, numeric, error).
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "apps/args.h"
#include "apps/commands.h"
#include "core/gradcheck.h"
#include "core/ops.h"
#include "core/rng.h"
#include "data/bvh.h"
#include "data/motion_target.h"
#include "data/norm_stats.h"
#include "data/skeleton.h"
#include "nn/attention.h"
#include "nn/fk_loss.h"
#include "nn/model.h"

namespace gxl::app {

namespace {
namespace fs = std::filesystem;

constexpr const char* kDefaultBvh = "testdata/bvh/genea2023_skeleton/sample1.bvh";

// Small enough that every element of every tensor is checked in seconds, big enough that all code
// paths run: 2 heads, 2 self + 2 cross layers, Q = 3 and mem_len = 6 so three segments see M = 0, 3, 6.
ModelConfig small_config() {
  ModelConfig c;
  c.d_model = 8;
  c.n_head = 2;
  c.d_head = 3;
  c.d_inner = 12;
  c.n_self = 2;
  c.n_cross = 2;
  c.dropout = 0.2;
  c.dropatt = 0.1;
  c.mem_len = 6;
  c.seg_len = 3;
  c.speaker_dim = 2;
  c.n_speakers = 3;
  c.audio_dim = 4;
  c.text_dim = 3;
  c.pose_dim = 5;
  return c;
}

// The default skeleton file: relative to the working directory, else next to the repo the binary was
// built in (build-*/apps/gesturexl -> repo root two levels up).
std::string find_default_bvh() {
  if (fs::exists(kDefaultBvh)) return kDefaultBvh;
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec)
    for (fs::path p = exe.parent_path(); !p.empty() && p != p.root_path(); p = p.parent_path())
      if (fs::exists(p / kDefaultBvh)) return (p / kDefaultBvh).string();
  return "";
}

GradcheckReport check_model(const ModelConfig& cfg, uint64_t seed, const GradcheckOptions& opt) {
  constexpr int64_t B = 2, S = 3;
  const int64_t Q = cfg.seg_len;
  GestureXL<double> model(cfg);
  model.init(seed);
  {
    // Cost up front: a large config in double takes long per evaluation.
    long long evals = 1, total = 0;
    for (int i = 0; i < model.params().size(); ++i) {
      const long long n = model.params().entry(i).shape.numel();
      total += n;
      evals += 2 * (opt.max_per_target > 0 ? std::min<long long>(n, opt.max_per_target) : n);
    }
    std::printf("    %lld parameters, %lld loss evaluations of 3 segment forwards each\n", total, evals);
    std::fflush(stdout);
  }
  // Inputs [S][B, Q, D] and an O(1) random target, so gradients are O(1) (gradcheck.h).
  Rng r(seed + 1);
  auto fill = [&](int64_t dim) {
    std::vector<double> v(size_t(S * B * Q * dim));
    for (auto& x : v) x = r.uniform(-1, 1);
    return v;
  };
  const auto ma = fill(cfg.audio_dim), mt = fill(cfg.text_dim), ia = fill(cfg.audio_dim), it = fill(cfg.text_dim);
  const auto target = fill(cfg.pose_dim);
  const std::vector<int64_t> ms{0, cfg.n_speakers - 1}, is{std::min<int64_t>(1, cfg.n_speakers - 1), 0};
  auto seg = [&](int64_t s) {
    SegmentInput<double> in;
    in.lanes = B;
    in.frames = Q;
    in.main_audio = ma.data() + s * B * Q * cfg.audio_dim;
    in.main_text = mt.data() + s * B * Q * cfg.text_dim;
    in.inter_audio = ia.data() + s * B * Q * cfg.audio_dim;
    in.inter_text = it.data() + s * B * Q * cfg.text_dim;
    in.main_speaker = ms;
    in.inter_speaker = is;
    return in;
  };
  // Memories are detached, so each segment's loss is differentiated with its memory held fixed: record
  // the memory before every segment once, then replay it in every evaluation. Lane 1 restarts a file
  // before segment 3, so it holds no memory while lane 0 holds a full one.
  std::vector<Memory<double>> states;
  {
    Tape<double> t;
    Memory<double> mem = model.make_memory(B);
    for (int64_t s = 0; s < S; ++s) {
      if (s == 2) mem.reset_lane(1);
      states.push_back(mem);
      Rng rng(seed * 1000 + 100 + uint64_t(s));
      Context<double> ctx{t, model.params(), rng, true};
      model.forward(ctx, seg(s), mem);
      t.clear();
    }
  }
  Tape<double> tape;
  auto loss = [&](bool bw) {
    tape.clear();
    model.params().zero_grad();
    Var<double> total;
    for (int64_t s = 0; s < S; ++s) {
      Memory<double> mem = states[size_t(s)];
      Rng rng(seed * 1000 + 100 + uint64_t(s));  // the same dropout masks in every evaluation
      Context<double> ctx{tape, model.params(), rng, true};
      Var<double> y = model.forward(ctx, seg(s), mem);
      Var<double> l1 = mean(abs(sub(y, tape.input(y.shape(), target.data() + s * B * Q * cfg.pose_dim, false))));
      total = s == 0 ? l1 : add(total, l1);
    }
    if (bw) tape.backward(total);
    return total.item();
  };
  return gradcheck(loss, param_targets(model.params()), opt);
}

GradcheckReport check_fk(const std::string& bvh_path, uint64_t seed, const GradcheckOptions& opt) {
  const Bvh bvh = read_bvh(bvh_path);
  const MotionTarget y = extract_target(bvh);
  constexpr int B = 2, Q = 5;
  GXL_CHECK(y.frames >= 37 + Q, "gradcheck: '", bvh_path, "' has ", y.frames, " frames, needs at least ", 37 + Q);
  const int64_t P = y.dim;
  // Lane 1 is another "speaker" with longer bones, so per-lane skeletons are exercised.
  const Skeleton s0 = skeleton_from_bvh(bvh);
  Skeleton s1 = s0;
  for (auto& t : s1.local_translation)
    for (auto& c : t) c *= 1.1;
  NormAccumulator acc(y.dim);
  acc.add(y.data.data(), size_t(y.frames));
  const NormStats stats = acc.finish();
  // Standardised target from real frames; prediction = target + noise, far from the L1 kinks.
  std::vector<float> tf;
  for (int b = 0; b < B; ++b) tf.insert(tf.end(), y.row(37 * b), y.row(37 * b + Q));
  stats.standardise(tf.data(), size_t(B) * Q);
  std::vector<double> tgt(tf.begin(), tf.end()), pred = tgt, grad(pred.size());
  Rng r(seed + 7);
  // |noise| >= 0.05: the L1 terms have a kink where pred == target, and a finite difference across a kink
  // measures the jump, not the gradient.
  for (auto& v : pred) {
    const double n = r.normal(0, 0.3);
    v += n < 0 ? n - 0.05 : n + 0.05;
  }
  const std::vector<const Skeleton*> lanes{&s0, &s1};
  GradcheckReport all;
  const char* names[] = {"rot", "pos", "vel", "acc", "kin", "total"};
  for (int term = 0; term < 6; ++term) {
    Tape<double> tape;
    auto loss = [&](bool bw) {
      tape.clear();
      std::fill(grad.begin(), grad.end(), 0.0);
      const auto yp = tape.param(pred.data(), grad.data(), Shape{B, Q, P});
      const auto yt = tape.input(Shape{B, Q, P}, tgt.data(), false);
      const auto t = fk_loss(yp, yt, stats, lanes);
      const Var<double> v[] = {t.rot, t.pos, t.vel, t.acc, t.kin, t.total};
      if (bw) tape.backward(v[term]);
      return double(v[term].item());
    };
    GradcheckReport rep =
        gradcheck(loss,
                  {{std::string("fk_loss.") + names[term] + " d/d pred [2,5," + std::to_string(P) + "]", pred.data(),
                    grad.data(), int64_t(pred.size())}},
                  opt);
    for (auto& e : rep.entries) all.entries.push_back(e);
    all.max_err = std::max(all.max_err, rep.max_err);
    all.ok = all.ok && rep.ok;
  }
  return all;
}

using Inputs = std::vector<Var<double>>;
using Flat = std::vector<std::vector<double>>;

// U(lo, hi) values pushed at least `gap` away from 0 (kinks of relu and abs, the pole of div), or positive
// (log, sqrt) when positive is set.
std::vector<double> values(int64_t n, uint64_t seed, double lo, double hi, double gap, bool positive = false) {
  Rng r(seed);
  std::vector<double> v(static_cast<size_t>(n));
  for (auto& x : v) {
    x = r.uniform(lo, hi);
    if (positive)
      x = std::abs(x) + gap;
    else
      x = x < 0 ? x - gap : x + gap;
  }
  return v;
}

OpReference elementwise_ref(double (*f)(double)) {
  return [f](const Flat& in) {
    std::vector<double> out;
    for (double v : in[0]) out.push_back(f(v));
    return out;
  };
}

struct OpCheck {
  const char* name;
  const char* what;
  std::function<GradcheckReport(const GradcheckOptions&)> run;
};

// The single ops and layers, each on small random inputs, every element checked.
std::vector<OpCheck> op_checks() {
  auto unary = [](const char* name, Var<double> (*fn)(const Var<double>&), double (*ref)(double), bool positive,
                  double gap) {
    return OpCheck{name, "elementwise, core/elementwise.h: [3, 4] -> [3, 4]", [=](const GradcheckOptions& o) {
                     return check_op([fn](Inputs& x) { return fn(x[0]); }, {{3, 4}}, elementwise_ref(ref),
                                     {values(12, o.seed, -1, 1, gap, positive)}, o);
                   }};
  };
  std::vector<OpCheck> c;
  c.push_back(unary(
      "relu", gxl::relu<double>, [](double v) { return v > 0 ? v : 0.0; }, false, 0.1));
  c.push_back(unary(
      "exp", gxl::exp<double>, [](double v) { return std::exp(v); }, false, 0));
  c.push_back(unary(
      "log", gxl::log<double>, [](double v) { return std::log(v); }, true, 0.3));
  c.push_back(unary(
      "sqrt", gxl::sqrt<double>, [](double v) { return std::sqrt(v); }, true, 0.3));
  c.push_back(unary(
      "abs", gxl::abs<double>, [](double v) { return std::abs(v); }, false, 0.1));
  c.push_back(unary(
      "square", gxl::square<double>, [](double v) { return v * v; }, false, 0));
  c.push_back({"mul", "broadcast product, core/arithmetic.cpp: [3, 4] * [4] -> [3, 4]", [](const GradcheckOptions& o) {
                 return check_op([](Inputs& x) { return mul(x[0], x[1]); }, {{3, 4}, {4}}, {}, o);
               }});
  c.push_back({"div", "broadcast quotient, core/arithmetic.cpp: [3, 4] / [4] -> [3, 4]", [](const GradcheckOptions& o) {
                 return check_op([](Inputs& x) { return div(x[0], x[1]); }, {{3, 4}, {4}},
                                 {{}, values(4, o.seed + 1, -1, 1, 0.5)}, o);
               }});
  c.push_back({"mean", "reduction, core/reduce.cpp: [2, 3, 4] over axis 1 -> [2, 4]", [](const GradcheckOptions& o) {
                 return check_op([](Inputs& x) { return mean(x[0], {1}); }, {{2, 3, 4}}, {}, o);
               }});
  c.push_back({"matmul", "core/matmul.cpp: [3, 4] x [4, 5] -> [3, 5]", [](const GradcheckOptions& o) {
                 return check_op([](Inputs& x) { return matmul(x[0], x[1]); }, {{3, 4}, {4, 5}},
                                 [](const Flat& in) {
                                   std::vector<double> out(15, 0.0);
                                   for (int i = 0; i < 3; ++i)
                                     for (int j = 0; j < 5; ++j)
                                       for (int k = 0; k < 4; ++k)
                                         out[size_t(i * 5 + j)] += in[0][size_t(i * 4 + k)] * in[1][size_t(k * 5 + j)];
                                   return out;
                                 },
                                 {}, o);
               }});
  c.push_back({"softmax", "core/softmax.cpp: over the last axis of [3, 5]", [](const GradcheckOptions& o) {
                 return check_op([](Inputs& x) { return softmax(x[0]); }, {{3, 5}},
                                 [](const Flat& in) {
                                   std::vector<double> out(15);
                                   for (int i = 0; i < 3; ++i) {
                                     double mx = -INFINITY, z = 0;
                                     for (int j = 0; j < 5; ++j) mx = std::max(mx, in[0][size_t(i * 5 + j)]);
                                     for (int j = 0; j < 5; ++j) z += std::exp(in[0][size_t(i * 5 + j)] - mx);
                                     for (int j = 0; j < 5; ++j)
                                       out[size_t(i * 5 + j)] = std::exp(in[0][size_t(i * 5 + j)] - mx) / z;
                                   }
                                   return out;
                                 },
                                 {}, o);
               }});
  c.push_back(
      {"layer_norm", "core/layernorm.cpp: x [3, 6], gamma [6], beta [6] -> [3, 6]", [](const GradcheckOptions& o) {
         return check_op([](Inputs& x) { return layer_norm(x[0], x[1], x[2]); }, {{3, 6}, {6}, {6}}, {}, o);
       }});
  c.push_back({"linear", "core/linear.cpp: x [2, 3, 4], W [5, 4], b [5] -> [2, 3, 5]", [](const GradcheckOptions& o) {
                 return check_op([](Inputs& x) { return linear(x[0], x[1], x[2]); }, {{2, 3, 4}, {5, 4}, {5}}, {}, o);
               }});
  c.push_back({"rel_attention",
               "nn/attention.h, fused: 2 lanes (memory 2 and 1 rows), Q 3, K 5, 2 heads x 2; reference = the composite",
               [](const GradcheckOptions& o) {
                 const std::vector<Shape> shapes{{2, 3, 4}, {2, 5, 8}, {5, 4}, {2, 2}, {2, 2}};
                 const std::vector<int64_t> first{0, 1};
                 // The reference is rel_attention_composite, evaluated on its own tape from the flat inputs.
                 OpReference ref = [shapes, first](const Flat& in) {
                   Tape<double> t;
                   std::vector<Var<double>> v;
                   for (size_t i = 0; i < in.size(); ++i) v.push_back(t.input(shapes[i], in[i].data(), false));
                   Var<double> out = rel_attention_composite(v[0], v[1], v[2], v[3], v[4], first, 2);
                   return std::vector<double>(out.data(), out.data() + out.numel());
                 };
                 return check_op(
                     [first](Inputs& x) {
                       Rng none(0);
                       return rel_attention(x[0], x[1], x[2], x[3], x[4], first, 2, 0.0, none, false);
                     },
                     shapes, ref, {}, o);
               }});
  return c;
}

// --verbose: the worst elements of each gradient entry.
void print_worst(const GradcheckReport& r) {
  for (const auto& e : r.entries) {
    if (e.worst_elements.empty()) continue;
    std::printf("  %s: worst %zu of %lld elements\n", e.name.c_str(), e.worst_elements.size(), (long long)e.checked);
    std::printf("    %8s  %16s  %16s  %10s\n", "element", "analytic", "numeric", "error");
    for (const auto& w : e.worst_elements)
      std::printf("    %8lld  %16.9g  %16.9g  %10.3e\n", (long long)w.index, w.analytic, w.numeric, w.err);
  }
}

}  // namespace

int cmd_gradcheck(int argc, char** argv) {
  Args a("gradcheck",
         {{"--config", true, "'small' (default: a tiny network, every element checked) or a ModelConfig JSON file"},
          {"--seed", true, "seed of weights, inputs, targets and dropout masks (default 1)"},
          {"--samples", true, "elements checked per tensor, 0 = all (default: 0 for small, 8 for a file)"},
          {"--eps", true, "finite-difference step for the model (default 1e-6)"},
          {"--tol", true, "pass threshold on the relative error for the model (default 1e-6)"},
          {"--fk-eps", true, "finite-difference step for the FK loss (default 1e-5)"},
          {"--fk-tol", true, "pass threshold for the FK loss (default 1e-5, see the header)"},
          {"--bvh", true, std::string("skeleton for the FK-loss check (default ") + kDefaultBvh + ")"},
          {"--skip-model", false, "only check the FK loss"},
          {"--skip-fk", false, "only check the model"},
          {"--list", false, "list the checks --only can run (single ops and layers, model, fk_loss) and exit"},
          {"--only", true, "run one check from --list (e.g. softmax, layer_norm, rel_attention, model, fk_loss)"},
          {"--verbose", false, "also print the 5 worst elements of each tensor: analytic, numeric, error"}},
         argc, argv, 2);
  if (a.help()) {
    std::printf("%s", a.usage("[--config small|FILE] [--seed S] [--list | --only NAME] [--verbose]",
                              "  gesturexl gradcheck\n"
                              "  gesturexl gradcheck --seed 7\n"
                              "  gesturexl gradcheck --list\n"
                              "  gesturexl gradcheck --only softmax --verbose\n"
                              "  gesturexl gradcheck --config configs/paper.json --samples 4 --skip-fk   # slow\n")
                          .c_str());
    return 0;
  }
  GXL_CHECK(a.positional().empty(), "gradcheck: unexpected argument '", a.positional().empty() ? "" : a.positional()[0],
            "' (see gesturexl gradcheck --help)");
  const std::vector<OpCheck> ops = op_checks();
  if (a.has("--list")) {
    std::printf("checks (gesturexl gradcheck --only NAME):\n");
    for (const auto& c : ops) std::printf("  %-14s %s\n", c.name, c.what);
    std::printf("  %-14s %s\n", "model", "the whole GestureXL<double> over 3 segments with memory and dropout");
    std::printf("  %-14s %s\n", "fk_loss", "every term of the FK loss on a real skeleton (--bvh)");
    std::printf("Without --only: model and fk_loss.\n");
    return 0;
  }
  const std::string only = a.str("--only", "");
  const OpCheck* op_only = nullptr;
  for (const auto& c : ops)
    if (only == c.name) op_only = &c;
  if (!only.empty())
    GXL_CHECK(op_only || only == "model" || only == "fk_loss", "gradcheck: --only '", only,
              "' is not a check (see gesturexl gradcheck --list)");
  const long long seed = a.integer("--seed", 1);
  GXL_CHECK(seed >= 0, "gradcheck: --seed must be >= 0, got ", seed);
  const std::string cfg_arg = a.str("--config", "small");
  const bool small = cfg_arg == "small";
  if (!small) GXL_CHECK(fs::exists(cfg_arg), "gradcheck: --config file '", cfg_arg, "' not found (or use 'small')");
  const ModelConfig cfg = small ? small_config() : ModelConfig::load(cfg_arg);
  const long long samples = a.integer("--samples", small ? 0 : 8);
  GXL_CHECK(samples >= 0, "gradcheck: --samples must be >= 0, got ", samples);
  GradcheckOptions opt;
  opt.eps = a.real("--eps", 1e-6);
  opt.tol = a.real("--tol", 1e-6);
  GXL_CHECK(opt.eps > 0 && opt.eps < 1, "gradcheck: --eps must be in (0, 1), got ", opt.eps);
  GXL_CHECK(opt.tol > 0, "gradcheck: --tol must be > 0, got ", opt.tol);
  opt.max_per_target = samples;
  opt.seed = uint64_t(seed) + 1;
  opt.keep_worst = a.has("--verbose") ? 5 : 0;
  // The FK loss is in cm (positions) and cm^2 (kinetic term) over 110 nodes: at eps 1e-6 round-off
  // (~1e-16 |L| / eps) and at eps 1e-4 truncation and position-L1 kinks both pass 1e-6. At 1e-5 both stay
  // near 1e-7; the root's rotation, which swings every node, can reach ~1e-6 on the GENEA skeleton
  // (measured: 3e-7 .. 1.3e-6 over seeds 1-3), so the FK tolerance is 1e-5. A wrong backward is off by >= 1e-3.
  GradcheckOptions fo = opt;
  fo.eps = a.real("--fk-eps", 1e-5);
  fo.tol = a.real("--fk-tol", 1e-5);
  GXL_CHECK(fo.eps > 0 && fo.eps < 1, "gradcheck: --fk-eps must be in (0, 1), got ", fo.eps);
  GXL_CHECK(fo.tol > 0, "gradcheck: --fk-tol must be > 0, got ", fo.tol);
  if (op_only) {
    std::printf(
        "gradcheck %s (%s): analytic gradients against central finite differences in double,\n"
        "  error = |analytic - numeric| / max(1, |analytic|, |numeric|), eps %.1e, tol %.1e, seed %lld\n",
        op_only->name, op_only->what, opt.eps, opt.tol, seed);
    const GradcheckReport r = op_only->run(opt);
    std::printf("%s", r.summary().c_str());
    print_worst(r);
    return r.ok ? 0 : 1;
  }
  const bool do_model = !a.has("--skip-model") && only != "fk_loss", do_fk = !a.has("--skip-fk") && only != "model";
  GXL_CHECK(do_model || do_fk, "gradcheck: --skip-model and --skip-fk together leave nothing to check");
  std::string bvh;
  if (do_fk) {
    bvh = a.has("--bvh") ? a.str("--bvh") : find_default_bvh();
    GXL_CHECK(!bvh.empty() && fs::exists(bvh), "gradcheck: --bvh skeleton file '", bvh.empty() ? kDefaultBvh : bvh,
              "' not found (run from the repository root or pass --bvh FILE)");
  }

  std::printf(
      "gradcheck: analytic gradients (the tape's backward) against central finite differences, in double.\n"
      "  numeric = (L(x + eps) - L(x - eps)) / (2 eps) for each checked element x of each tensor\n"
      "  error   = |analytic - numeric| / max(1, |analytic|, |numeric|)   (relative, floored at 1)\n"
      "  a correct backward lands near 1e-9 (truncation ~eps^2, round-off ~1e-16 |L| / eps);\n"
      "  PASS when the worst error is below tol = %.1e. Losses use random O(1) targets so gradients are O(1).\n\n",
      opt.tol);
  bool ok = true;
  if (do_model) {
    std::printf(
        "[1] whole model: GestureXL<double> %s (d_model %lld, %lld heads x %lld, %lld self + %lld cross layers,\n"
        "    seg_len %lld, mem_len %lld), 2 lanes x 3 segments from empty memory (M = 0, then growing; lane 1\n"
        "    restarts before segment 3), dropout %.2g / dropatt %.2g ON with fixed masks, loss = sum of L1 per "
        "segment,\n"
        "    eps %.1e, %s per tensor, seed %lld\n",
        small ? "'small'" : cfg_arg.c_str(), (long long)cfg.d_model, (long long)cfg.n_head, (long long)cfg.d_head,
        (long long)cfg.n_self, (long long)cfg.n_cross, (long long)cfg.seg_len, (long long)cfg.mem_len, cfg.dropout,
        cfg.dropatt, opt.eps, samples ? (std::to_string(samples) + " sampled elements").c_str() : "every element",
        seed);
    std::fflush(stdout);
    const GradcheckReport r = check_model(cfg, uint64_t(seed), opt);
    std::printf("%s", r.summary().c_str());
    print_worst(r);
    int64_t checked = 0;
    for (const auto& e : r.entries) checked += e.checked;
    std::printf("model: %zu tensors, %lld elements checked, worst %.3e -> %s\n\n", r.entries.size(), (long long)checked,
                r.max_err, r.ok ? "PASS" : "FAIL");
    ok = ok && r.ok;
  }
  if (do_fk) {
    std::printf(
        "[2] FK loss (nn/fk_loss.h) on the skeleton of %s: 2 lanes (the second with bones x1.1) x 5\n"
        "    real frames, prediction = target + N(0, 0.3) pushed >= 0.05 off the L1 kinks; each term and the\n"
        "    weighted total, eps %.1e, tol %.1e (cm-scale positions: truncation error is larger), %s\n",
        bvh.c_str(), fo.eps, fo.tol,
        samples ? (std::to_string(samples) + " sampled elements").c_str() : "every element");
    std::fflush(stdout);
    const GradcheckReport r = check_fk(bvh, uint64_t(seed), fo);
    std::printf("%s", r.summary().c_str());
    print_worst(r);
    std::printf("fk loss: worst %.3e -> %s\n\n", r.max_err, r.ok ? "PASS" : "FAIL");
    ok = ok && r.ok;
  }
  std::printf("gradcheck: %s\n", ok ? "PASS" : "FAIL");
  return ok ? 0 : 1;
}

}  // namespace gxl::app
