#include "data/audio_features.h"

#include <unsupported/Eigen/FFT>

#include <algorithm>
#include <cmath>
#include <complex>

#include "core/error.h"

namespace gxl {
namespace {

constexpr int kWin = 400;  // 25 ms analysis window
constexpr int kFft = 512;
constexpr int kBins = kFft / 2 + 1;
constexpr float kF0Min = 60.f, kF0Max = 400.f;
constexpr float kYinThreshold = 0.2f;    // aperiodicity bound; 0.1-0.15 loses most of reverberant speech
constexpr float kSilenceEnergy = 1e-7f;  // mean square below this is never voiced (about -70 dBFS)

double hz_to_mel(double f) { return 2595.0 * std::log10(1.0 + f / 700.0); }
double mel_to_hz(double m) { return 700.0 * (std::pow(10.0, m / 2595.0) - 1.0); }

// Triangular HTK mel filters over 0..8 kHz, [kMelBands][kBins].
std::vector<float> mel_filters() {
  std::vector<float> w(kMelBands * kBins, 0.f);
  const double top = hz_to_mel(kFeatureRate / 2.0);
  std::vector<double> edge(kMelBands + 2);
  for (int i = 0; i < kMelBands + 2; ++i) edge[i] = mel_to_hz(top * i / (kMelBands + 1));
  for (int b = 0; b < kMelBands; ++b)
    for (int k = 0; k < kBins; ++k) {
      const double f = double(k) * kFeatureRate / kFft;
      double v = 0;
      if (f > edge[b] && f <= edge[b + 1])
        v = (f - edge[b]) / (edge[b + 1] - edge[b]);
      else if (f > edge[b + 1] && f < edge[b + 2])
        v = (edge[b + 2] - f) / (edge[b + 2] - edge[b + 1]);
      w[b * kBins + k] = float(v);
    }
  return w;
}

// Orthonormal DCT-II rows [kMfcc][kMelBands].
std::vector<float> dct_matrix() {
  std::vector<float> d(kMfcc * kMelBands);
  for (int i = 0; i < kMfcc; ++i)
    for (int n = 0; n < kMelBands; ++n)
      d[i * kMelBands + n] =
          float(std::sqrt((i == 0 ? 1.0 : 2.0) / kMelBands) * std::cos(M_PI * i * (n + 0.5) / kMelBands));
  return d;
}

// Sample i of x, zero outside the signal.
inline float at(const std::vector<float>& x, int64_t i) { return i >= 0 && i < int64_t(x.size()) ? x[i] : 0.f; }

}  // namespace

int64_t frames_in(int64_t n_samples, int rate, int fps) {
  GXL_CHECK(rate > 0 && fps > 0 && n_samples >= 0, "frames_in: bad arguments ", n_samples, ", ", rate, ", ", fps);
  return n_samples * fps / rate;
}

float yin_f0(const std::vector<float>& x, int64_t centre, int rate) {
  const int tau_min = int(rate / kF0Max), tau_max = int(rate / kF0Min) + 1;
  // Integration window of kWin samples starting so the lag span is centred on `centre`.
  const int64_t start = centre - (kWin + tau_max) / 2;
  std::vector<float> seg(kWin + tau_max + 1);
  double energy = 0;
  for (size_t i = 0; i < seg.size(); ++i) seg[i] = at(x, start + int64_t(i));
  for (int j = 0; j < kWin; ++j) energy += double(seg[j]) * seg[j];
  if (energy / kWin < kSilenceEnergy) return 0.f;
  // d[tau] = sum_j (x_j - x_{j+tau})^2; d'[tau] = d[tau] * tau / sum_{1..tau} d  (cumulative mean norm)
  std::vector<float> d(tau_max + 1, 0.f), dn(tau_max + 1, 1.f);
  for (int tau = 1; tau <= tau_max; ++tau) {
    float s = 0.f;
    for (int j = 0; j < kWin; ++j) {
      const float e = seg[j] - seg[j + tau];
      s += e * e;
    }
    d[tau] = s;
  }
  double run = 0;
  for (int tau = 1; tau <= tau_max; ++tau) {
    run += d[tau];
    dn[tau] = run > 0 ? float(d[tau] * tau / run) : 1.f;
  }
  int best = -1;
  for (int tau = tau_min; tau < tau_max; ++tau) {
    if (dn[tau] < kYinThreshold) {
      while (tau + 1 < tau_max && dn[tau + 1] < dn[tau]) ++tau;
      best = tau;
      break;
    }
  }
  if (best < 0) return 0.f;
  // Parabolic interpolation of the minimum for sub-sample period.
  double t = best;
  if (best > 1 && best < tau_max) {
    const double a = dn[best - 1], b = dn[best], c = dn[best + 1];
    const double den = a - 2 * b + c;
    if (std::fabs(den) > 1e-12) t = best + 0.5 * (a - c) / den;
  }
  const double f0 = rate / t;
  return f0 >= kF0Min && f0 <= kF0Max ? float(f0) : 0.f;
}

std::vector<float> compute_audio_features(const std::vector<float>& x, int64_t frames, int fps) {
  GXL_CHECK(frames >= 0 && fps > 0, "compute_audio_features: bad frames ", frames, " or fps ", fps);
  static const std::vector<float> mel = mel_filters();
  static const std::vector<float> dct = dct_matrix();
  std::vector<float> hann(kWin);
  for (int i = 0; i < kWin; ++i) hann[i] = float(0.5 - 0.5 * std::cos(2 * M_PI * i / kWin));  // periodic Hann

  const int64_t nsub = frames * kSubframes;
  const int64_t den = 2LL * fps * kSubframes;   // centre of sub-frame s: (2s+1) * rate / den
  std::vector<float> sub(nsub * kSubframeDim);  // [nsub, kSubframeDim]
  std::vector<float> f0(nsub);

  Eigen::FFT<float> fft;
  fft.SetFlag(Eigen::FFT<float>::HalfSpectrum);
  std::vector<float> buf(kFft);
  std::vector<std::complex<float>> spec;
  std::vector<float> power(kBins), logmel(kMelBands);
  for (int64_t s = 0; s < nsub; ++s) {
    const int64_t c = (2 * s + 1) * kFeatureRate / den;
    const int64_t lo = c - kWin / 2;
    std::fill(buf.begin(), buf.end(), 0.f);
    double sq = 0;
    int zc = 0;
    float prev = at(x, lo);
    for (int i = 0; i < kWin; ++i) {
      const float v = at(x, lo + i);
      buf[i] = v * hann[i];
      sq += double(v) * v;
      if (i > 0 && ((v >= 0.f) != (prev >= 0.f))) ++zc;
      prev = v;
    }
    fft.fwd(spec, buf);  // [kBins] complex
    for (int k = 0; k < kBins; ++k) power[k] = std::norm(spec[k]);
    float* out = &sub[s * kSubframeDim];
    for (int b = 0; b < kMelBands; ++b) {
      double e = 0;
      const float* w = &mel[b * kBins];
      for (int k = 0; k < kBins; ++k) e += double(w[k]) * power[k];
      logmel[b] = float(std::log(e + 1e-6));
      out[b] = logmel[b];
    }
    for (int i = 0; i < kMfcc; ++i) {
      double v = 0;
      for (int n = 0; n < kMelBands; ++n) v += double(dct[i * kMelBands + n]) * logmel[n];
      out[kMelBands + i] = float(v);
    }
    out[kMelBands + kMfcc + 0] = float(std::log(sq / kWin + 1e-10));
    out[kMelBands + kMfcc + 1] = float(zc) / (kWin - 1);
    f0[s] = yin_f0(x, c);
    out[kMelBands + kMfcc + 3] = f0[s] > 0 ? 1.f : 0.f;
  }

  // log F0: linear interpolation over unvoiced runs, held flat at the ends (as PASE+'s prosody
  // worker); a file with no voiced sub-frame gets log(100 Hz) everywhere.
  std::vector<float> lf(nsub, std::log(100.f));
  int64_t last = -1;
  for (int64_t s = 0; s < nsub; ++s) {
    if (f0[s] <= 0) continue;
    lf[s] = std::log(f0[s]);
    if (last < 0) {
      for (int64_t u = 0; u < s; ++u) lf[u] = lf[s];
    } else {
      for (int64_t u = last + 1; u < s; ++u) lf[u] = lf[last] + (lf[s] - lf[last]) * float(u - last) / float(s - last);
    }
    last = s;
  }
  if (last >= 0)
    for (int64_t u = last + 1; u < nsub; ++u) lf[u] = lf[last];
  for (int64_t s = 0; s < nsub; ++s) sub[s * kSubframeDim + kMelBands + kMfcc + 2] = lf[s];
  // Row k of the output is its three sub-frames back to back: [3 * kSubframeDim].
  return sub;
}

std::vector<float> fit_external_features(const NpyArray& a, int64_t frames, const std::string& path,
                                         std::string* warning) {
  GXL_CHECK(a.shape.size() == 2, "features: '", path, "': expected a 2-D array [T, D], got ", a.shape.size(), " dims");
  const int64_t t = a.shape[0], d = a.shape[1];
  if (t == frames) return a.data;
  GXL_CHECK(std::llabs(t - frames) == 1, "features: '", path, "': has ", t, " frames, the session has ", frames,
            " (only an off-by-one difference is reconciled)");
  std::vector<float> out(frames * d);
  std::copy(a.data.begin(), a.data.begin() + std::min(t, frames) * d, out.begin());
  if (t < frames && t > 0) std::copy(a.data.end() - d, a.data.end(), out.end() - d);
  if (warning)
    *warning = "'" + path + "': " + std::to_string(t) + " frames for " + std::to_string(frames) +
               (t > frames ? ", last frame cut" : ", last frame repeated");
  return out;
}

}  // namespace gxl
