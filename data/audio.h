// Audio input: any libsndfile-readable file (WAV, FLAC, ...; any rate, bit depth, channel count)
// decoded to float in [-1, 1], optionally resampled with libsoxr HQ (linear phase, ~120 dB stopband).
// Contract: errors (missing file, bad header, unknown sample format, channel out of range, a header claiming
// more than 2^30 samples, a NaN or infinite sample) throw gxl::Error naming the file; data is read in blocks,
// so a header that overstates the length costs only what the file holds; lengths after resampling are exact: round(n *
// out_rate / in_rate) samples.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace gxl {

struct Audio {
  int sample_rate = 0;
  std::vector<float> samples;  // mono
  double seconds() const { return sample_rate ? double(samples.size()) / sample_rate : 0.0; }
};

// Channel selection: kDownmix averages all channels, otherwise the 0-based channel index.
constexpr int kDownmix = -1;

// Decodes the file to mono at its native rate.
Audio read_audio(const std::string& path, int channel = kDownmix);

// Resamples with libsoxr SOXR_HQ; output has exactly llround(n * out_rate / in_rate) samples,
// aligned so that output sample i sits at time i / out_rate (soxr's linear-phase delay is removed).
std::vector<float> resample(const std::vector<float>& x, int in_rate, int out_rate);

// read_audio + resample to `rate` (16 kHz for features); no-op resample when rates match.
Audio read_audio_at(const std::string& path, int rate = 16000, int channel = kDownmix);

}  // namespace gxl
