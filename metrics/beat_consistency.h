// Beat consistency (BC) between speech onsets and motion beats (docs/metrics.md §3), as in the BEAT/EMAGE
// evaluation, with aubio's onset detector instead of librosa's.
// - speech_onsets: aubio "hfc", window 1024, hop 256, at 16 kHz (the audio is resampled), default threshold,
//   minimum inter-onset interval 0.1 s; times in seconds.
// - motion_beats: v[t] = mean over the upper-body joints of |p[t+1] - p[t-1]| * fps / 2 (t = 1..T-2); a beat is a
//   t that is a strict minimum of v over t-7..t+7 (scipy argrelextrema(np.less, order=7): all neighbours that
//   exist within the range; the first and last t never count,
//   as scipy's clipped ends compare them with themselves) with v[t] > 0.1 mean(v); time t / fps.
//   shift_s moves every beat by that many seconds (the 1 s control).
// - beat_consistency: mean over onsets a of exp(-min_b (a - b)^2 / (2 sigma^2)), sigma 0.3 s; NaN with no onset
//   or no beat.
#pragma once
#include <string>
#include <vector>

#include "metrics/kinematics.h"

namespace gxl {

std::vector<double> speech_onsets(const std::string& wav_path);
std::vector<double> motion_beats(const JointPositions& x, double shift_s = 0);
double beat_consistency(const std::vector<double>& onsets, const std::vector<double>& beats, double sigma = 0.3);

}  // namespace gxl
