#include <catch2/catch.hpp>

#include <cmath>

#include "core/error.h"
#include "data/audio.h"
#include "data/audio_features.h"

namespace {
constexpr int D = gxl::kSubframeDim;
constexpr int kLogE = gxl::kMelBands + gxl::kMfcc, kZcr = kLogE + 1, kLogF0 = kLogE + 2, kVoiced = kLogE + 3;

std::vector<float> tone(double hz, double amp, size_t n) {
  std::vector<float> x(n);
  for (size_t i = 0; i < n; ++i) x[i] = float(amp * std::sin(2 * M_PI * hz * double(i) / 16000));
  return x;
}
float sub(const std::vector<float>& f, int64_t frame, int j, int dim) {
  return f[(frame * gxl::kSubframes + j) * D + dim];
}
}  // namespace

TEST_CASE("audio features: Da is 3 sub-frames of 40 log-mel + 13 MFCC + 4 prosody", "[features]") {
  STATIC_REQUIRE(gxl::audio_feature_dim() == 171);
  CHECK(gxl::frames_in(16000, 16000) == 30);
  CHECK(gxl::frames_in(16533, 16000) == 30);
  CHECK(gxl::frames_in(16534, 16000) == 31);
  auto f = gxl::compute_audio_features(std::vector<float>(8000, 0.f), 20);
  CHECK(f.size() == 20u * 171u);  // frames beyond the audio are silence, not an error
}

TEST_CASE("audio features: a 200 Hz tone is voiced with F0 200 Hz and its energy in the right mel band", "[features]") {
  auto x = tone(200.0, 0.5, 16000);
  auto f = gxl::compute_audio_features(x, 30);
  for (int64_t k = 2; k < 28; ++k)
    for (int j = 0; j < 3; ++j) {
      CHECK(sub(f, k, j, kVoiced) == 1.f);
      CHECK(std::exp(sub(f, k, j, kLogF0)) == Approx(200.0).epsilon(0.01));
      CHECK(sub(f, k, j, kLogE) == Approx(std::log(0.125)).margin(0.02));  // mean square of 0.5 sin
      CHECK(sub(f, k, j, kZcr) == Approx(2 * 200.0 * 400 / 16000 / 399).margin(0.01));
    }
  int peak = 0;
  for (int b = 1; b < gxl::kMelBands; ++b)
    if (sub(f, 10, 1, b) > sub(f, 10, 1, peak)) peak = b;
  // HTK mel, 40 bands to 8 kHz: band b peaks at mel 2840*(b+1)/41, band 3 at ~193 Hz is nearest 200 Hz
  CHECK(peak == 3);
  CHECK(gxl::yin_f0(tone(123.0, 0.3, 4000), 2000) == Approx(123.0).epsilon(0.01));
  CHECK(gxl::yin_f0(std::vector<float>(4000, 0.f), 2000) == 0.f);
}

TEST_CASE("audio features: silence is unvoiced at the energy floor; F0 is interpolated across it", "[features]") {
  auto x = tone(150.0, 0.5, 16000 * 2);
  std::fill(x.begin() + 8000, x.begin() + 24000, 0.f);  // 0.5 s tone, 1 s silence, 0.5 s tone at another pitch
  for (size_t i = 24000; i < x.size(); ++i) x[i] = float(0.5 * std::sin(2 * M_PI * 250.0 * double(i) / 16000));
  auto f = gxl::compute_audio_features(x, 60);
  CHECK(sub(f, 30, 1, kVoiced) == 0.f);
  CHECK(sub(f, 30, 1, kLogE) == Approx(std::log(1e-10)).margin(1e-3));
  const float mid = sub(f, 30, 1, kLogF0);
  CHECK(mid > std::log(150.f) + 0.05f);
  CHECK(mid < std::log(250.f) - 0.05f);
}

TEST_CASE("audio features: sub-frame windows sit at exact rational positions after minutes", "[features]") {
  // Tone only inside motion frame k0 = 5400 (3 min): samples [k0*16000/30, (k0+1)*16000/30).
  const int64_t k0 = 5400, a = k0 * 16000 / 30, b = (k0 + 1) * 16000 / 30;
  std::vector<float> x(b + 4000, 0.f);
  for (int64_t i = a; i < b; ++i) x[i] = float(0.5 * std::sin(2 * M_PI * 1000.0 * double(i) / 16000));
  auto f = gxl::compute_audio_features(x, k0 + 3);
  // sub-frame 0 of k0 is centred at floor((2*3*k0+1)*16000/180); its 400-sample window covers
  // [c-200, c+200), so the tone fills (c+200-a)/400 of it.
  const int64_t c = (2 * 3 * k0 + 1) * 16000 / 180;
  const double frac = double(c + 200 - a) / 400.0;
  CHECK(std::exp(sub(f, k0, 0, kLogE)) == Approx(0.125 * frac).epsilon(0.02));
  CHECK(std::exp(sub(f, k0, 1, kLogE)) == Approx(0.125).epsilon(0.02));
  CHECK(sub(f, k0 - 2, 2, kLogE) == Approx(std::log(1e-10)).margin(1e-3));
  CHECK(sub(f, k0 + 2, 0, kLogE) == Approx(std::log(1e-10)).margin(1e-3));
}

TEST_CASE("audio features: external [T, D] features are fitted, off by one with a warning", "[features]") {
  gxl::NpyArray a{{5, 2}, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9}};
  std::string w;
  CHECK(gxl::fit_external_features(a, 5, "x.npy", &w) == a.data);
  CHECK(w.empty());
  CHECK(gxl::fit_external_features(a, 4, "x.npy", &w) == std::vector<float>{0, 1, 2, 3, 4, 5, 6, 7});
  CHECK_THAT(w, Catch::Contains("cut"));
  CHECK(gxl::fit_external_features(a, 6, "x.npy", &w) == std::vector<float>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 8, 9});
  CHECK_THAT(w, Catch::Contains("repeated"));
  CHECK_THROWS_WITH(gxl::fit_external_features(a, 7, "x.npy", &w),
                    Catch::Contains("x.npy") && Catch::Contains("5 frames"));
  CHECK_THROWS_WITH(gxl::fit_external_features(gxl::NpyArray{{10}, std::vector<float>(10)}, 10, "y.npy", &w),
                    Catch::Contains("2-D"));
}

TEST_CASE("audio features: real speech (24 kHz TTS, female) is mostly voiced with plausible F0", "[features]") {
  auto a = gxl::read_audio_at(std::string(GXL_TESTDATA) + "/speech/diffusestylegesture/tts.wav");
  const int64_t T = gxl::frames_in(a.samples.size(), 16000);
  CHECK(T ==
        int64_t(gxl::read_audio(std::string(GXL_TESTDATA) + "/speech/diffusestylegesture/tts.wav").samples.size()) *
            30 / 24000);
  auto f = gxl::compute_audio_features(a.samples, T);
  int loud = 0, voiced = 0;
  double f0sum = 0;
  for (int64_t s = 0; s < T * 3; ++s) {
    if (f[s * D + kLogE] < -7.f) continue;  // speech-level frames only
    ++loud;
    if (f[s * D + kVoiced] == 1.f) {
      ++voiced;
      f0sum += std::exp(f[s * D + kLogF0]);
    }
  }
  REQUIRE(loud > 300);
  CHECK(voiced > loud / 2);
  CHECK(f0sum / voiced > 150.0);
  CHECK(f0sum / voiced < 260.0);
}
