// Model-level benchmarks at the paper dimensions: one self-attention layer (B 4, Q 90, M 180),
// the paper-config model forward / forward+backward, one training step (batch 4, seg 90, mem 180, L1 loss,
// AdamW) and streaming generation of 30 s of motion. Few iterations each: the binary runs in a few minutes.
//   build/bench/bench_model --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cstdio>
#include <vector>

#include "core/gemm.h"
#include "core/ops.h"
#include "nn/adamw.h"
#include "nn/inference.h"
#include "nn/model.h"

using namespace gxl;

namespace {

constexpr int64_t kB = 4, kQ = 90, kM = 180;

std::vector<float> randv(int64_t n, uint64_t seed) {
  Rng r(seed);
  std::vector<float> v(static_cast<size_t>(n));
  for (auto& x : v) x = float(r.normal());
  return v;
}

ModelConfig paper() {
  ModelConfig c;  // defaults are the paper's Table 1 (configs/paper.json)
  c.mem_len = kM;
  c.seg_len = kQ;
  return c;
}

// One self-attention sub-layer with its projections and post-LN: z [B, Q, d], memory [B, M, d].
struct AttnFixture {
  ModelConfig c = paper();
  ParamStore<float> ps;
  RelMultiHeadAttn<float> attn;
  int u = -1, v = -1;
  std::vector<float> z, mem, seed;
  std::vector<int64_t> first = std::vector<int64_t>(size_t(kB), 0);
  AttnFixture() {
    u = ps.add("r_w_bias", {c.n_head, c.d_head});
    v = ps.add("r_r_bias", {c.n_head, c.d_head});
    attn = RelMultiHeadAttn<float>(ps, "attn", RelMultiHeadAttn<float>::kSelf, c.d_model, c.n_head, c.d_head, c.dropout,
                                   c.dropatt);
    ps.allocate();
    Rng r(1);
    for (int64_t k = 0; k < ps.numel(); ++k) ps.values()[k] = float(r.uniform(-0.03, 0.03));
    z = randv(kB * kQ * c.d_model, 2);
    mem = randv(kB * kM * c.d_model, 3);
    seed = randv(kB * kQ * c.d_model, 4);
  }
  Var<float> run(Tape<float>& t, Rng& rng) {
    Context<float> ctx{t, ps, rng, true};
    Var<float> zz = t.input({kB, kQ, c.d_model}, z.data(), true);
    Var<float> mm = t.input({kB, kM, c.d_model}, mem.data(), false);
    return attn(ctx, zz, zz, mm, ctx.p(u), ctx.p(v), first);
  }
};

void BM_attention_fwd(benchmark::State& st) {
  AttnFixture f;
  Tape<float> t;
  Rng rng(5);
  for (auto _ : st) {
    Var<float> y = f.run(t, rng);
    benchmark::DoNotOptimize(y.data());
    t.clear();
  }
}

void BM_attention_fwd_bwd(benchmark::State& st) {
  AttnFixture f;
  Tape<float> t;
  Rng rng(5);
  for (auto _ : st) {
    Var<float> y = f.run(t, rng);
    t.backward(y, f.seed.data());
    f.ps.zero_grad();
    t.clear();
  }
}

// The paper-config model with random weights, inputs and a memory pre-filled to kM rows per lane.
struct ModelFixture {
  ModelConfig c = paper();
  GestureXL<float> model{c};
  Memory<float> mem;
  std::vector<float> ma, mt, ia, it, target;
  SegmentInput<float> seg;
  ModelFixture() {
    model.init(1);
    mem = model.make_memory(kB);
    Rng r(2);
    for (auto& s : mem.slots)
      for (auto& x : s) x = float(r.normal());
    for (auto& n : mem.count) n = kM;
    ma = randv(kB * kQ * c.audio_dim, 3);
    mt = randv(kB * kQ * c.text_dim, 4);
    ia = randv(kB * kQ * c.audio_dim, 5);
    it = randv(kB * kQ * c.text_dim, 6);
    target = randv(kB * kQ * c.pose_dim, 7);
    seg = {kB, kQ, ma.data(), mt.data(), ia.data(), it.data(), {0, 1, 2, 3}, {4, 5, 6, 7}};
  }
  // forward + L1 loss against the random target (the bench/compare training loss)
  Var<float> loss(Context<float>& ctx) {
    Var<float> y = model.forward(ctx, seg, mem);
    return mean(abs(sub(y, ctx.tape.input({kB, kQ, c.pose_dim}, target.data(), false))));
  }
};

void BM_model_fwd(benchmark::State& st) {
  ModelFixture f;
  Tape<float> t;
  Rng rng(8);
  Context<float> ctx{t, f.model.params(), rng, true};
  for (auto _ : st) {
    Var<float> l = f.loss(ctx);
    benchmark::DoNotOptimize(l.data());
    t.clear();
  }
}

void BM_model_fwd_bwd(benchmark::State& st) {
  ModelFixture f;
  Tape<float> t;
  Rng rng(8);
  Context<float> ctx{t, f.model.params(), rng, true};
  for (auto _ : st) {
    Var<float> l = f.loss(ctx);
    t.backward(l);
    f.model.params().zero_grad();
    t.clear();
  }
}

void BM_train_step(benchmark::State& st) {
  ModelFixture f;
  AdamWOptions o;
  o.lr = 1e-5;
  o.weight_decay = 0.01;
  AdamW<float> opt(f.model.params(), o);
  Tape<float> t;
  Rng rng(8);
  Context<float> ctx{t, f.model.params(), rng, true};
  for (auto _ : st) {
    Var<float> l = f.loss(ctx);
    t.backward(l);
    opt.step();
    f.model.params().zero_grad();
    t.clear();
  }
  st.counters["frames/s"] = benchmark::Counter(double(kB * kQ), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_generate_30s(benchmark::State& st) {
  const ModelConfig c = paper();
  GestureXL<float> model(c);
  model.init(1);
  const int64_t T = 30 * 30;
  auto a0 = randv(T * c.audio_dim, 2), t0 = randv(T * c.text_dim, 3), a1 = randv(T * c.audio_dim, 4),
       t1 = randv(T * c.text_dim, 5);
  StreamFeatures m{a0.data(), t0.data(), T, 0}, i{a1.data(), t1.data(), T, 1};
  for (auto _ : st) {
    auto y = run_inference(model, m, i);
    benchmark::DoNotOptimize(y.data());
  }
  st.counters["realtime_x"] = benchmark::Counter(30.0, benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace

BENCHMARK(BM_attention_fwd)->Iterations(5)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_attention_fwd_bwd)->Iterations(5)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_model_fwd)->Iterations(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_model_fwd_bwd)->Iterations(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_train_step)->Iterations(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_generate_30s)->Iterations(2)->Unit(benchmark::kMillisecond)->UseRealTime();

int main(int argc, char** argv) {
  std::printf("%s\n", startup_banner().c_str());
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
