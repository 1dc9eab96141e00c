// Core kernels: GEMM at the model's shapes (GFLOP/s counter), softmax and layer_norm forward+backward.
//   build/bench/bench_core --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cstdio>
#include <vector>

#include "core/gemm.h"
#include "core/ops.h"

using namespace gxl;

namespace {
std::vector<float> randv(int64_t n, uint64_t seed) {
  Rng r(seed);
  std::vector<float> v(static_cast<size_t>(n));
  for (auto& x : v) x = float(r.uniform(-1, 1));
  return v;
}

// C[M,N] = A[M,K] B^T (B [N,K]: the Linear layout) and the plain A B product.
void BM_gemm(benchmark::State& st) {
  const int64_t M = st.range(0), N = st.range(1), K = st.range(2);
  const bool tb = st.range(3);
  auto A = randv(M * K, 1), B = randv(K * N, 2);
  std::vector<float> C(static_cast<size_t>(M * N));
  for (auto _ : st) {
    gemm<float>(false, tb, M, N, K, 1.f, A.data(), K, B.data(), tb ? K : N, 0.f, C.data(), N);
    benchmark::DoNotOptimize(C.data());
  }
  st.counters["GFLOP/s"] =
      benchmark::Counter(2.0 * M * N * K, benchmark::Counter::kIsIterationInvariantRate, benchmark::Counter::kIs1000);
}

void BM_softmax_fwd_bwd(benchmark::State& st) {
  const int64_t R = st.range(0), L = st.range(1);
  auto x = randv(R * L, 3), g = randv(R * L, 4);
  Tape<float> t;
  for (auto _ : st) {
    Var<float> in = t.input({R, L}, x.data(), true);
    Var<float> y = softmax(in);
    t.backward(y, g.data());
    benchmark::DoNotOptimize(in.grad());
    t.clear();
  }
  st.SetBytesProcessed(int64_t(st.iterations()) * R * L * 4 * 4);
}

void BM_layer_norm_fwd_bwd(benchmark::State& st) {
  const int64_t R = st.range(0), D = st.range(1);
  auto x = randv(R * D, 5), g = randv(R * D, 6), gamma = randv(D, 7), beta = randv(D, 8);
  Tape<float> t;
  for (auto _ : st) {
    Var<float> in = t.input({R, D}, x.data(), true);
    Var<float> y = layer_norm(in, t.input({D}, gamma.data(), true), t.input({D}, beta.data(), true));
    t.backward(y, g.data());
    benchmark::DoNotOptimize(in.grad());
    t.clear();
  }
  st.SetBytesProcessed(int64_t(st.iterations()) * R * D * 4 * 4);
}
}  // namespace

BENCHMARK(BM_gemm)
    ->ArgNames({"M", "N", "K", "tb"})
    ->Args({1024, 1024, 1024, 0})
    ->Args({1024, 1024, 1024, 1})
    ->Args({90, 1024, 1024, 1})
    ->Args({90, 4096, 1024, 1})
    ->Args({2880, 1024, 1024, 1})
    ->Args({2880, 4096, 1024, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_softmax_fwd_bwd)->Args({32 * 32 * 90, 270})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_layer_norm_fwd_bwd)->Args({2880, 1024})->Unit(benchmark::kMillisecond)->UseRealTime();

int main(int argc, char** argv) {
  std::printf("%s\n", startup_banner().c_str());
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
