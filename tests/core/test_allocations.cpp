// After the first step, steps of the same shapes allocate nothing for activations and gradients: the
// tape's node vector and arena are reused. Counted two ways: operator new calls, and arena chunk growth.
#include <atomic>
#include <catch2/catch.hpp>
#include <cstdlib>
#include <new>

#include "core/ops.h"
#include "core/param_store.h"

namespace {
std::atomic<long> g_news{0};
}
void* operator new(size_t n) {
  g_news.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }

using namespace gxl;

TEST_CASE("steady-state training steps make no heap allocations") {
  ParamStore<float> ps;
  int w1 = ps.add("w1", {64, 32}), b1 = ps.add("b1", {64}), g = ps.add("g", {64}), be = ps.add("be", {64});
  int w2 = ps.add("w2", {8, 64});
  ps.allocate();
  Rng rng(1);
  for (int64_t i = 0; i < ps.numel(); ++i) ps.values()[i] = float(rng.uniform(-0.1, 0.1));
  std::vector<float> xin(16 * 32, 0.5f);
  Tape<float> tape;
  Rng drop(9);
  long news[4] = {};
  size_t sys[4] = {};
  for (int step = 0; step < 4; ++step) {
    long before = g_news.load();
    Var<float> x = tape.input({16, 32}, xin.data(), false);
    Var<float> h = relu(linear(x, ps.var(tape, w1), ps.var(tape, b1)));
    h = layer_norm(dropout(h, 0.1, drop, true), ps.var(tape, g), ps.var(tape, be));
    Var<float> y = linear(h, ps.var(tape, w2), Var<float>{});
    Var<float> l = mean(abs(softmax(y)));
    tape.backward(l);
    tape.clear();
    news[step] = g_news.load() - before;
    sys[step] = tape.arena().system_allocations();
  }
  INFO("operator new per step: " << news[0] << " " << news[1] << " " << news[2] << " " << news[3]);
  CHECK(news[2] == 0);
  CHECK(news[3] == 0);
  CHECK(sys[3] == sys[1]);  // the arena stopped growing after the first step
}
