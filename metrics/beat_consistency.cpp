#include "metrics/beat_consistency.h"

#include <aubio/aubio.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "data/audio.h"
#include "metrics/genea_joints.h"

namespace gxl {

std::vector<double> speech_onsets(const std::string& wav_path) {
  const Audio a = read_audio_at(wav_path, 16000);
  const uint_t win = 1024, hop = 256;
  aubio_onset_t* o = new_aubio_onset(const_cast<char*>("hfc"), win, hop, 16000);
  GXL_CHECK(o, wav_path, ": aubio could not create the hfc onset detector");
  aubio_onset_set_minioi_s(o, 0.1);
  fvec_t* in = new_fvec(hop);
  fvec_t* out = new_fvec(1);
  std::vector<double> t;
  for (size_t s = 0; s < a.samples.size(); s += hop) {
    for (uint_t k = 0; k < hop; ++k) in->data[k] = s + k < a.samples.size() ? a.samples[s + k] : 0.0f;
    aubio_onset_do(o, in, out);
    if (out->data[0] != 0) t.push_back(double(aubio_onset_get_last_s(o)));
  }
  del_fvec(in);
  del_fvec(out);
  del_aubio_onset(o);
  return t;
}

std::vector<double> motion_beats(const JointPositions& x, double shift_s) {
  const std::vector<int>& ub = genea_upper_body();
  const int T = x.frames;
  if (T < 3) return {};
  // v over t = 1..T-2 (central differences), indexed from 0
  std::vector<double> v(size_t(T - 2), 0.0);
  for (int t = 1; t + 1 < T; ++t) {
    double s = 0;
    for (int j : ub) {
      const double *a = x.at(t - 1, j), *b = x.at(t + 1, j);
      s += std::sqrt((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) + (b[2] - a[2]) * (b[2] - a[2]));
    }
    v[size_t(t - 1)] = s / double(ub.size()) * x.fps / 2;
  }
  double mean = 0;
  for (double e : v) mean += e;
  mean /= double(v.size());
  std::vector<double> beats;
  const int n = int(v.size());
  for (int i = 0; i < n; ++i) {
    bool is_min = i > 0 && i < n - 1;  // argrelextrema's clipped ends compare with themselves
    for (int k = std::max(0, i - 7); k <= std::min(n - 1, i + 7) && is_min; ++k)
      if (k != i && !(v[size_t(i)] < v[size_t(k)])) is_min = false;
    if (is_min && v[size_t(i)] > 0.1 * mean) beats.push_back(double(i + 1) / x.fps + shift_s);
  }
  return beats;
}

double beat_consistency(const std::vector<double>& onsets, const std::vector<double>& beats, double sigma) {
  if (onsets.empty() || beats.empty()) return std::numeric_limits<double>::quiet_NaN();
  double s = 0;
  for (double a : onsets) {
    double best = std::numeric_limits<double>::infinity();
    for (double b : beats) best = std::min(best, (a - b) * (a - b));
    s += std::exp(-best / (2 * sigma * sigma));
  }
  return s / double(onsets.size());
}

}  // namespace gxl
