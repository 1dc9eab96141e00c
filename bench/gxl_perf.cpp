// gxl_perf: the C++ side of the PyTorch comparison (bench/compare, docs/performance.md).
//
//   gxl_perf dump --config C --seed S --batch B --frames T --out DIR
//       DIR/weights.safetensors (F32, docs/model-spec.md §5 names, __metadata__.config), the six inputs as .npy
//       (float32; speaker ids [B] as integer-valued floats) and DIR/output.npy [B, T, P]: the eval-mode
//       output, segment by segment from empty memory, memory carried across segments.
//   gxl_perf step --config C --batch B --mem M --iters N [--warmup W] [--seed S]
//       times training steps in steady state (mem_len = M, memory pre-filled with M random rows per lane)
//       and prints {"step_seconds_median", "step_seconds_min", "peak_rss_bytes", "step_flops",
//       "gemm_gflops_best", ...} on stdout.
//   gxl_perf generate --config C --seconds S [--seed S] [--schedule layerwise|streaming]
//       batch-1 generation of S s at 30 fps from random features, layer-wise (run_inference, the default) or
//       segment by segment (run_inference_streaming); prints {"seconds", "realtime_factor", "peak_rss_bytes",
//       "schedule"}.
// The banner goes to stderr, the result JSON is the only stdout line. Exit 2 on bad arguments or input.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/arena.h"
#include "core/error.h"
#include "core/gemm.h"
#include "core/ops.h"
#include "core/safetensors.h"
#include "data/npy.h"
#include "nn/adamw.h"
#include "nn/inference.h"
#include "nn/model.h"

using namespace gxl;

namespace {

constexpr double kFps = 30.0;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

int64_t peak_rss_bytes() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return int64_t(ru.ru_maxrss) * 1024;  // Linux: KiB
}

// --flag value pairs after the subcommand; every flag must be declared, every declared-required flag given.
struct Args {
  std::map<std::string, std::string> kv;
  std::string get(const std::string& k) const {
    auto it = kv.find(k);
    GXL_CHECK(it != kv.end(), "gxl_perf: missing --", k);
    return it->second;
  }
  std::string get(const std::string& k, const std::string& dflt) const {
    auto it = kv.find(k);
    return it == kv.end() ? dflt : it->second;
  }
  int64_t integer(const std::string& k, const std::string& dflt = "") const {
    const std::string s = dflt.empty() ? get(k) : get(k, dflt);
    size_t pos = 0;
    long long v = 0;
    try {
      v = std::stoll(s, &pos);
    } catch (const std::exception&) {
      pos = 0;
    }
    GXL_CHECK(pos == s.size() && !s.empty(), "gxl_perf: --", k, " expects an integer, got '", s, "'");
    return v;
  }
  double number(const std::string& k) const {
    const std::string s = get(k);
    size_t pos = 0;
    double v = 0;
    try {
      v = std::stod(s, &pos);
    } catch (const std::exception&) {
      pos = 0;
    }
    GXL_CHECK(pos == s.size() && !s.empty(), "gxl_perf: --", k, " expects a number, got '", s, "'");
    return v;
  }
};

Args parse(int argc, char** argv, const std::vector<std::string>& known) {
  Args a;
  for (int i = 2; i < argc; ++i) {
    std::string f = argv[i];
    GXL_CHECK(f.rfind("--", 0) == 0, "gxl_perf: unexpected argument '", f, "'");
    f = f.substr(2);
    GXL_CHECK(std::find(known.begin(), known.end(), f) != known.end(), "gxl_perf ", argv[1], ": unknown flag --", f);
    GXL_CHECK(i + 1 < argc, "gxl_perf: --", f, " needs a value");
    a.kv[f] = argv[++i];
  }
  return a;
}

std::vector<float> randn(Rng& r, int64_t n) {
  std::vector<float> v(static_cast<size_t>(n));
  for (auto& x : v) x = float(r.normal());
  return v;
}

// Random features and speaker ids of B lanes x T frames, in the dump's [B, T, D] layout.
struct Inputs {
  int64_t B = 0, T = 0;
  std::vector<float> main_audio, main_text, inter_audio, inter_text;
  std::vector<int64_t> main_speaker, inter_speaker;
};

Inputs random_inputs(const ModelConfig& c, int64_t B, int64_t T, uint64_t seed) {
  Rng r(seed);
  Inputs in;
  in.B = B;
  in.T = T;
  in.main_audio = randn(r, B * T * c.audio_dim);
  in.main_text = randn(r, B * T * c.text_dim);
  in.inter_audio = randn(r, B * T * c.audio_dim);
  in.inter_text = randn(r, B * T * c.text_dim);
  for (int64_t b = 0; b < B; ++b) {
    in.main_speaker.push_back(int64_t(r.next_u64() % uint64_t(c.n_speakers)));
    in.inter_speaker.push_back(int64_t(r.next_u64() % uint64_t(c.n_speakers)));
  }
  return in;
}

// Frames [t0, t0+Q) of every lane of a [B, T, D] array, as a contiguous [B, Q, D] block.
std::vector<float> slice(const std::vector<float>& x, int64_t B, int64_t T, int64_t D, int64_t t0, int64_t Q) {
  std::vector<float> out(size_t(B * Q * D));
  for (int64_t b = 0; b < B; ++b) std::copy_n(x.begin() + (b * T + t0) * D, Q * D, out.begin() + b * Q * D);
  return out;
}

// Matmul FLOPs of one training step (2 per multiply-add; backward = 2x forward, so x3). Same formula as
// bench/peer/peer_perf.py step_flops and docs/performance.md: attention over all K = M + Q keys (the causal
// mask is not subtracted), q for the Q segment rows only, r_net without a batch axis.
double step_flops(const ModelConfig& c, int64_t B, int64_t M) {
  const double Q = double(c.seg_len), d = double(c.d_model), HD = double(c.hd()), di = double(c.d_inner);
  const double K = double(M) + Q, b = double(B);
  const double layer = 2 * b * Q * d * HD + 2 * b * K * d * 2 * HD + 2 * K * d * HD + 3 * 2 * b * Q * K * HD +
                       2 * b * Q * HD * d + 2 * 2 * b * Q * d * di;
  const double fwd = 2 * 2 * b * Q * double(c.input_dim()) * d + double(c.n_self + c.n_cross) * layer +
                     2 * b * Q * d * double(c.pose_dim);
  return 3 * fwd;
}

// Best sgemm rate (GFLOP/s) of core/gemm.h, in the Linear layout x W^T [M, K] x [N, K]^T: 1024^3 and the step's
// own large shapes, the same as the peer's probe (B*Q x d -> d_inner, B*Q x d_inner -> d, B*Q x d -> 3HD). The
// buffers come from an Arena, as the step's do (huge pages), and each shape is timed for at least 0.5 s: a few
// short runs on this VM fall several percent below what the step's own GEMMs reach.
nlohmann::json gemm_probe(const ModelConfig& c, int64_t B, double& best) {
  nlohmann::json per = nlohmann::json::object();
  best = 0;
  const int64_t rows = B * c.seg_len, d = c.d_model, di = c.d_inner, HD = c.hd();
  const int64_t shapes[4][3] = {{1024, 1024, 1024}, {rows, di, d}, {rows, d, di}, {rows, 3 * HD, d}};  // M, N, K
  Rng r(7);
  for (const auto& s : shapes) {
    const int64_t M = s[0], N = s[1], K = s[2];
    Arena arena;
    auto buffer = [&](int64_t n) { return static_cast<float*>(arena.alloc(sizeof(float) * size_t(n))); };
    float *A = buffer(M * K), *W = buffer(N * K), *C = buffer(M * N);
    for (int64_t i = 0; i < M * K; ++i) A[i] = float(r.normal(0, 1));
    for (int64_t i = 0; i < N * K; ++i) W[i] = float(r.normal(0, 1));
    double b = 0, spent = 0;
    for (int rep = 0; rep < 6 || spent < 0.5; ++rep) {  // rep 0 warms caches and threads
      const auto t0 = Clock::now();
      gemm<float>(false, true, M, N, K, 1.f, A, K, W, K, 0.f, C, N);
      const double dt = seconds_since(t0);
      if (rep > 0) {
        b = std::max(b, 2.0 * double(M * N * K) / dt / 1e9);
        spent += dt;
      }
    }
    per[std::to_string(M) + "x" + std::to_string(N) + "x" + std::to_string(K)] = b;
    best = std::max(best, b);
  }
  return per;
}

ModelConfig load_config(const Args& a) { return ModelConfig::load(a.get("config")); }

int cmd_dump(int argc, char** argv) {
  const Args a = parse(argc, argv, {"config", "seed", "batch", "frames", "out"});
  const ModelConfig cfg = load_config(a);
  const uint64_t seed = uint64_t(a.integer("seed"));
  const int64_t B = a.integer("batch"), T = a.integer("frames");
  GXL_CHECK(B >= 1 && T >= 1, "gxl_perf dump: --batch and --frames must be >= 1");
  const std::string dir = a.get("out");
  std::filesystem::create_directories(dir);

  GestureXL<float> model(cfg);
  model.init(seed);
  const Inputs in = random_inputs(cfg, B, T, seed + 1);

  const int64_t P = cfg.pose_dim;
  std::vector<float> out(size_t(B * T * P));
  {
    Memory<float> mem = model.make_memory(B);
    Tape<float> tape;
    NoGradGuard<float> ng(tape);
    Rng rng(seed + 2);
    Context<float> ctx{tape, model.params(), rng, false};
    for (int64_t t0 = 0; t0 < T; t0 += cfg.seg_len) {
      const int64_t Q = std::min(cfg.seg_len, T - t0);
      const auto ma = slice(in.main_audio, B, T, cfg.audio_dim, t0, Q),
                 mt = slice(in.main_text, B, T, cfg.text_dim, t0, Q);
      const auto ia = slice(in.inter_audio, B, T, cfg.audio_dim, t0, Q),
                 it = slice(in.inter_text, B, T, cfg.text_dim, t0, Q);
      SegmentInput<float> s{B, Q, ma.data(), mt.data(), ia.data(), it.data(), in.main_speaker, in.inter_speaker};
      Var<float> y = model.forward(ctx, s, mem);
      for (int64_t b = 0; b < B; ++b) std::copy_n(y.data() + b * Q * P, Q * P, out.begin() + (b * T + t0) * P);
      tape.clear();
    }
  }

  std::vector<SafetensorsTensorRef> refs;
  const auto& ps = model.params();
  for (int i = 0; i < ps.size(); ++i) {
    const auto& e = ps.entry(i);
    refs.push_back({e.name, std::vector<int64_t>(e.shape.d, e.shape.d + e.shape.nd), ps.value(i)});
  }
  write_safetensors(dir + "/weights.safetensors", refs, {{"config", cfg.to_json().dump()}});
  auto spk = [](const std::vector<int64_t>& s) { return std::vector<float>(s.begin(), s.end()); };
  write_npy(dir + "/main_audio.npy", {B, T, cfg.audio_dim}, in.main_audio.data());
  write_npy(dir + "/main_text.npy", {B, T, cfg.text_dim}, in.main_text.data());
  write_npy(dir + "/inter_audio.npy", {B, T, cfg.audio_dim}, in.inter_audio.data());
  write_npy(dir + "/inter_text.npy", {B, T, cfg.text_dim}, in.inter_text.data());
  write_npy(dir + "/main_speaker.npy", {B}, spk(in.main_speaker).data());
  write_npy(dir + "/inter_speaker.npy", {B}, spk(in.inter_speaker).data());
  write_npy(dir + "/output.npy", {B, T, P}, out.data());
  std::printf("%s\n", nlohmann::json{{"out", dir}, {"batch", B}, {"frames", T}, {"params", ps.numel()}}.dump().c_str());
  return 0;
}

constexpr double kMiB = 1024.0 * 1024.0;

// Where a forward's activations go: value bytes per op kind (parameters excluded), largest first, on stderr.
void print_value_breakdown(const Tape<float>& tape) {
  std::map<std::string, std::pair<double, int>> by_op;
  for (size_t i = 0; i < tape.size(); ++i) {
    const Node<float>& n = const_cast<Tape<float>&>(tape).node(int32_t(i));
    if (std::string(n.op) == "param") continue;
    auto& e = by_op[n.op];
    e.first += double(n.shape.numel()) * sizeof(float);
    ++e.second;
  }
  std::vector<std::pair<double, std::string>> rows;
  double total = 0;
  for (auto& [op, e] : by_op) {
    rows.push_back({e.first, op + " x" + std::to_string(e.second)});
    total += e.first;
  }
  std::sort(rows.rbegin(), rows.rend());
  std::fprintf(stderr, "memory: forward values %.0f MiB:", total / kMiB);
  for (auto& [b, name] : rows)
    if (b >= kMiB) std::fprintf(stderr, " %s %.0f;", name.c_str(), b / kMiB);
  std::fprintf(stderr, "\n");
}

int cmd_step(int argc, char** argv) {
  const Args a = parse(argc, argv, {"config", "batch", "mem", "iters", "warmup", "seed"});
  ModelConfig cfg = load_config(a);
  const int64_t B = a.integer("batch"), M = a.integer("mem"), iters = a.integer("iters");
  const int64_t warmup = a.integer("warmup", "1");
  const uint64_t seed = uint64_t(a.integer("seed", "1"));
  GXL_CHECK(B >= 1 && M >= 0 && iters >= 1 && warmup >= 0,
            "gxl_perf step: --batch >= 1, --mem >= 0, --iters >= 1, "
            "--warmup >= 0 expected");
  cfg.mem_len = M;  // steady state: the memory stays at M rows step after step
  const int64_t Q = cfg.seg_len, P = cfg.pose_dim;

  GestureXL<float> model(cfg);
  model.init(seed);
  AdamWOptions opt;
  opt.lr = 1e-5;
  opt.weight_decay = 0.01;
  AdamW<float> adamw(model.params(), opt);

  const Inputs in = random_inputs(cfg, B, Q, seed + 1);
  Rng r(seed + 3);
  const std::vector<float> target = randn(r, B * Q * P);
  Memory<float> mem = model.make_memory(B);
  for (auto& s : mem.slots) s = randn(r, int64_t(s.size()));  // as if M frames had been seen
  for (auto& c : mem.count) c = M;

  SegmentInput<float> seg{B,
                          Q,
                          in.main_audio.data(),
                          in.main_text.data(),
                          in.inter_audio.data(),
                          in.inter_text.data(),
                          in.main_speaker,
                          in.inter_speaker};
  Tape<float> tape;
  Rng drop(seed + 4);
  Context<float> ctx{tape, model.params(), drop, true};
  std::vector<double> times;
  for (int64_t it = 0; it < warmup + iters; ++it) {
    const auto t0 = Clock::now();
    Var<float> y = model.forward(ctx, seg, mem);
    // The timed loss, same as the peer: L1 (mean) of the standardised output against a random target.
    Var<float> loss = mean(abs(sub(y, tape.input({B, Q, P}, target.data(), false))));
    const size_t fwd_bytes = tape.arena().used();
    if (it == 0) print_value_breakdown(tape);
    tape.backward(loss);
    if (it == 0)
      std::fprintf(stderr,
                   "memory: arena after forward %.0f MiB, after backward %.0f MiB (gradients from the arena "
                   "%.0f MiB), capacity %.0f MiB; parameters %.0f MiB x 4 (value, grad, AdamW m, v)\n",
                   double(fwd_bytes) / kMiB, double(tape.arena().used()) / kMiB, double(tape.grad_arena_bytes()) / kMiB,
                   double(tape.arena().capacity()) / kMiB, double(model.params().numel()) * 4 / kMiB);
    adamw.step();
    model.params().zero_grad();
    const float lv = loss.item();
    tape.clear();
    const double dt = seconds_since(t0);
    if (it >= warmup) times.push_back(dt);
    std::fprintf(stderr, "step %lld: %.3f s loss %.5f\n", (long long)it, dt, double(lv));
  }
  const int64_t rss = peak_rss_bytes();  // before the GEMM probe: the training step's own peak
  double best = 0;
  nlohmann::json per = gemm_probe(cfg, B, best);
  std::vector<double> sorted = times;
  std::sort(sorted.begin(), sorted.end());
  const size_t n = sorted.size();
  const double median = n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
  nlohmann::json j{{"step_seconds_median", median},
                   {"step_seconds_min", sorted.front()},
                   {"step_seconds_all", times},
                   {"peak_rss_bytes", rss},
                   {"step_flops", step_flops(cfg, B, M)},
                   {"gemm_gflops_best", best},
                   {"gemm_gflops", per},
                   {"threads", compute_threads()}};
  std::printf("%s\n", j.dump().c_str());
  return 0;
}

int cmd_generate(int argc, char** argv) {
  const Args a = parse(argc, argv, {"config", "seconds", "seed", "schedule"});
  const ModelConfig cfg = load_config(a);
  const double S = a.number("seconds");
  const uint64_t seed = uint64_t(a.integer("seed", "1"));
  const std::string schedule = a.get("schedule", "layerwise");
  GXL_CHECK(S > 0, "gxl_perf generate: --seconds must be > 0");
  GXL_CHECK(schedule == "layerwise" || schedule == "streaming",
            "gxl_perf generate: --schedule must be layerwise "
            "or streaming, got '",
            schedule, "'");
  const int64_t T = std::max<int64_t>(1, int64_t(S * kFps + 0.5));
  GestureXL<float> model(cfg);
  model.init(seed);
  const Inputs in = random_inputs(cfg, 1, T, seed + 1);
  StreamFeatures m{in.main_audio.data(), in.main_text.data(), T, in.main_speaker[0]};
  StreamFeatures i{in.inter_audio.data(), in.inter_text.data(), T, in.inter_speaker[0]};
  const auto t0 = Clock::now();
  std::vector<float> y = schedule == "layerwise" ? run_inference(model, m, i) : run_inference_streaming(model, m, i);
  const double dt = seconds_since(t0);
  GXL_CHECK(int64_t(y.size()) == T * cfg.pose_dim, "gxl_perf generate: output has ", y.size(), " values");
  std::printf("%s\n", nlohmann::json{{"seconds", dt},
                                     {"realtime_factor", S / dt},
                                     {"frames", T},
                                     {"peak_rss_bytes", peak_rss_bytes()},
                                     {"schedule", schedule}}
                          .dump()
                          .c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::fprintf(stderr, "%s\n", startup_banner().c_str());
  const std::string usage = "usage: gxl_perf dump|step|generate --config CFG.json ... (see bench/gxl_perf.cpp)";
  if (argc < 2) {
    std::fprintf(stderr, "%s\n", usage.c_str());
    return 2;
  }
  const std::string cmd = argv[1];
  try {
    if (cmd == "dump") return cmd_dump(argc, argv);
    if (cmd == "step") return cmd_step(argc, argv);
    if (cmd == "generate") return cmd_generate(argc, argv);
    std::fprintf(stderr, "gxl_perf: unknown command '%s'\n%s\n", cmd.c_str(), usage.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gxl_perf %s: error: %s\n", cmd.c_str(), e.what());
    return 2;
  }
}
