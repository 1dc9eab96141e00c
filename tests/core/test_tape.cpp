// The tape's contract: accumulation, no-grad, detach, clear, and clear errors for misuse.
#include <catch2/catch.hpp>

#include "core/gemm.h"
#include "core/ops.h"
#include "core/param_store.h"

using namespace gxl;

TEST_CASE("backward accumulates into pre-filled gradients") {
  Tape<double> t;
  std::vector<double> xv = {1, 2, 3}, wv = {0.5, -1, 2};
  Var<double> x = t.input({3}, xv.data(), true);
  Var<double> w = t.input({3}, wv.data(), true);
  double* gx = t.grad_of(x);  // pre-fill with a sentinel
  for (int i = 0; i < 3; ++i) gx[i] = 10.0;
  Var<double> l = sum(mul(mul(x, w), x));  // l = sum w x^2: dl/dx = 2 w x, dl/dw = x^2
  t.backward(l);
  for (int i = 0; i < 3; ++i) {
    CHECK(x.grad()[i] == Approx(10.0 + 2 * wv[size_t(i)] * xv[size_t(i)]));
    CHECK(w.grad()[i] == Approx(xv[size_t(i)] * xv[size_t(i)]));
  }
}

TEST_CASE("every op's backward adds, never assigns") {
  // Each op runs once on a leaf whose gradient was pre-filled with 5; the gradient must become 5 + true.
  using Fn = std::function<Var<double>(Var<double>)>;
  std::vector<std::pair<const char*, Fn>> ops = {
      {"add", [](Var<double> x) { return add(x, x); }},
      {"mul_scalar", [](Var<double> x) { return mul_scalar(x, 2.0); }},
      {"exp", [](Var<double> x) { return exp(x); }},
      {"square", [](Var<double> x) { return square(x); }},
      {"sum", [](Var<double> x) { return sum(x, {1}); }},
      {"permute",
       [](Var<double> x) {
         return permute(x, {1, 0});
       }},
      {"narrow", [](Var<double> x) { return narrow(x, 1, 1, 2); }},
      {"reshape", [](Var<double> x) { return reshape(x, Shape{6}); }},
      {"concat",
       [](Var<double> x) {
         return concat(std::vector<Var<double>>{x, x}, 0);
       }},
      {"index_select",
       [](Var<double> x) {
         return index_select(x, {1, 0});
       }},
      {"matmul", [](Var<double> x) { return matmul(x, x, false, true); }},
      {"softmax", [](Var<double> x) { return softmax(x); }},
  };
  for (auto& [name, f] : ops) {
    INFO(name);
    std::vector<double> xv = {0.3, -0.2, 0.9, 1.1, -0.7, 0.4};
    Tape<double> t0, t1;
    Var<double> a = t0.input({2, 3}, xv.data(), true);
    Var<double> ya = f(a);
    std::vector<double> seed(size_t(ya.numel()), 1.0);
    t0.backward(ya, seed.data());
    Var<double> b = t1.input({2, 3}, xv.data(), true);
    double* g = t1.grad_of(b);
    for (int i = 0; i < 6; ++i) g[i] = 5.0;
    Var<double> yb = f(b);
    t1.backward(yb, seed.data());
    for (int i = 0; i < 6; ++i) CHECK(b.grad()[i] == Approx(5.0 + a.grad()[i]));
  }
}

TEST_CASE("no-grad guard and detach stop gradients") {
  Tape<double> t;
  std::vector<double> xv = {1, 2};
  Var<double> x = t.input({2}, xv.data(), true);
  {
    NoGradGuard<double> ng(t);
    Var<double> y = mul_scalar(x, 3.0);
    CHECK_FALSE(y.requires_grad());
  }
  CHECK(t.grad_enabled());
  Var<double> d = detach(mul_scalar(x, 3.0));
  CHECK_FALSE(d.requires_grad());
  CHECK(d.data()[1] == 6.0);
  Var<double> l = sum(add(mul(d, x), x));  // d is a constant: dl/dx = d + 1
  t.backward(l);
  CHECK(x.grad()[0] == Approx(4.0));
  CHECK(x.grad()[1] == Approx(7.0));
}

TEST_CASE("clear frees the graph; parameters and their gradients survive") {
  ParamStore<float> ps;
  int w = ps.add("w", {3});
  ps.allocate();
  for (int i = 0; i < 3; ++i) ps.value(w)[i] = float(i + 1);
  Tape<float> t;
  for (int step = 0; step < 2; ++step) {
    Var<float> l = sum(square(ps.var(t, w)));
    t.backward(l);
    CHECK(t.size() > 0);
    t.clear();
    CHECK(t.size() == 0);
  }
  CHECK(ps.touched(w));
  for (int i = 0; i < 3; ++i) CHECK(ps.grad(w)[i] == Approx(2 * 2.0f * float(i + 1)));  // two steps accumulated
  ps.zero_grad();
  CHECK_FALSE(ps.touched(w));
  CHECK(ps.grad(w)[0] == 0.f);
}

TEST_CASE("the gradient block is allocated on first use, never under no-grad") {
  ParamStore<float> ps;
  int w = ps.add("w", {4});
  ps.allocate();
  for (int i = 0; i < 4; ++i) ps.value(w)[i] = float(i);
  CHECK_FALSE(ps.grads_allocated());
  Tape<float> t;
  {
    NoGradGuard<float> ng(t);
    Var<float> y = sum(square(ps.var(t, w)));
    CHECK(y.item() == Approx(14.f));
  }
  t.clear();
  ps.zero_grad();
  CHECK_FALSE(ps.grads_allocated());  // inference and zero_grad leave it unallocated
  Var<float> l = sum(square(ps.var(t, w)));
  CHECK(ps.grads_allocated());
  t.backward(l);
  CHECK(ps.grad(w)[3] == Approx(6.f));
}

TEST_CASE("misuse gives clear errors") {
  Tape<double> t;
  std::vector<double> a(6, 1.0), b(8, 1.0);
  Var<double> x = t.input({2, 3}, a.data(), true);
  Var<double> y = t.input({2, 4}, b.data(), true);
  CHECK_THROWS_WITH(add(x, y), Catch::Contains("add") && Catch::Contains("[2, 3]") && Catch::Contains("[2, 4]"));
  CHECK_THROWS_WITH(matmul(x, y), Catch::Contains("matmul") && Catch::Contains("inner"));
  CHECK_THROWS_WITH(sum(x, {2}), Catch::Contains("sum") && Catch::Contains("axis 2"));
  CHECK_THROWS_WITH(narrow(x, 1, 2, 2), Catch::Contains("narrow") && Catch::Contains("out of bounds"));
  CHECK_THROWS_WITH(index_select(x, {0, 2}), Catch::Contains("index 2") && Catch::Contains("out of range"));
  CHECK_THROWS_WITH(reshape(x, Shape{4}), Catch::Contains("reshape"));
  CHECK_THROWS_WITH(permute(x, {0, 0}), Catch::Contains("repeated"));
  CHECK_THROWS_WITH(t.backward(x), Catch::Contains("not a single value"));
  Var<double> l = sum(x);
  t.backward(l);
  CHECK_THROWS_WITH(t.backward(l), Catch::Contains("already back-propagated"));
  t.clear();
  CHECK_THROWS_WITH(t.backward(l), Catch::Contains("cleared tape"));
  CHECK_THROWS_WITH(sum(x), Catch::Contains("cleared tape"));
}

TEST_CASE("find_nonfinite names the op that made a NaN") {
  Tape<double> t;
  std::vector<double> a = {1.0, -1.0};
  Var<double> x = t.input({2}, a.data(), true);
  Var<double> y = sqrt(x);
  (void)y;
  CHECK_THAT(t.find_nonfinite(), Catch::Contains("sqrt"));
}

TEST_CASE("checked backward names the op whose backward made a non-finite gradient") {
  // sqrt(0) -> exp -> sum: the forward is finite, and sqrt's backward divides by 2 sqrt(0) = 0.
  for (bool checked : {false, true}) {
    Tape<double> t;
    t.set_check_gradients(checked);
    std::vector<double> a = {0.0, 4.0};
    Var<double> x = t.input({2}, a.data(), true);
    Var<double> l = sum(exp(sqrt(x)));
    if (!checked) {
      t.backward(l);  // unchecked: the Inf lands silently in the leaf
      CHECK(!std::isfinite(x.grad()[0]));
    } else {
      CHECK_THROWS_WITH(t.backward(l), Catch::Contains("op #1 'sqrt'") && Catch::Contains("'input'"));
    }
  }
  // A parameter's gradient is named by the parameter.
  Tape<double> t;
  t.set_check_gradients(true);
  std::vector<double> w = {0.0}, gw = {0.0};
  Var<double> p = t.param(w.data(), gw.data(), {1}, nullptr, "layers.0.scale");
  CHECK_THROWS_WITH(t.backward(sum(log(p))), Catch::Contains("'log'") && Catch::Contains("'layers.0.scale'"));
}

TEST_CASE("backward recycles dead intermediate gradients and keeps leaf gradients") {
  Tape<double> t;
  std::vector<double> xv(256, 0.5);
  Var<double> x = t.input({256}, xv.data(), true);
  Var<double> h = x;
  for (int i = 0; i < 20; ++i) h = mul_scalar(relu(h), 1.5);  // 40 intermediates of the same size
  Var<double> mid = h;
  Var<double> l = sum(h);
  t.backward(l);
  for (int i = 0; i < 256; ++i) CHECK(x.grad()[i] == Approx(std::pow(1.5, 20)));
  CHECK(mid.grad() == nullptr);  // released after its own backward
  CHECK(l.grad() != nullptr);    // the output keeps its seed
  // without recycling the 41 buffers would take 41 x 2 KiB; with it the chain reuses a few
  CHECK(t.grad_arena_bytes() <= 4 * 256 * sizeof(double) + sizeof(double));
}

TEST_CASE("first writers of add and concat gradients assign, a repeated input still adds") {
  // x is fresh when add/concat backward runs, so the first write assigns; x op x must still give both terms.
  std::vector<double> xv = {0.3, -0.2, 0.9, 1.1, -0.7, 0.4};
  std::vector<double> seed(12);
  for (size_t i = 0; i < seed.size(); ++i) seed[i] = 0.5 + double(i);
  {
    Tape<double> t;
    Var<double> x = t.input({2, 3}, xv.data(), true);
    Var<double> y = add(x, x);
    t.backward(y, seed.data());
    for (int i = 0; i < 6; ++i) CHECK(x.grad()[i] == 2 * seed[size_t(i)]);
  }
  {
    Tape<double> t;
    Var<double> x = t.input({2, 3}, xv.data(), true);
    Var<double> y = concat(std::vector<Var<double>>{x, x}, 0);
    t.backward(y, seed.data());
    for (int i = 0; i < 6; ++i) CHECK(x.grad()[i] == seed[size_t(i)] + seed[size_t(i + 6)]);
  }
  {
    Tape<double> t;
    Var<double> x = t.input({2, 3}, xv.data(), true);
    Var<double> y = concat(std::vector<Var<double>>{x, mul_scalar(x, 3.0)}, 1);
    t.backward(y, seed.data());
    for (int i = 0; i < 6; ++i) {
      const size_t r = size_t(i / 3), cidx = size_t(i % 3);
      CHECK(x.grad()[i] == Approx(seed[r * 6 + cidx] + 3 * seed[r * 6 + 3 + cidx]));
    }
  }
}
