// Classical stand-in for PASE+ (whose weights cannot be obtained): per 30 fps motion frame, three
// sub-frames (hop 1/90 s, like PASE+'s 3 x 10 ms) of spectral envelope (40 log-mel, 13 MFCC) and
// prosody (log energy, zero-crossing rate, log F0 interpolated over unvoiced parts, voicing flag).
// docs/features.md lists every dimension and its scale.
// Contract: input is mono 16 kHz float audio; output is row-major [frames, audio_feature_dim()].
// Motion frame k covers samples [k*16000/30, (k+1)*16000/30); sub-frame s = 3k+j is centred at
// floor((2s+1)*16000/180), always computed in integers. Samples outside the signal count as zeros,
// so any `frames` is valid (audio shorter than the motion reads as silence). Values are not
// standardised: the cache stores per-dimension training-set mean/std for the trainer.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "data/npy.h"

namespace gxl {

constexpr int kFeatureRate = 16000;  // Hz, audio rate the features expect
constexpr int kSubframes = 3;        // per motion frame
constexpr int kMelBands = 40;
constexpr int kMfcc = 13;
constexpr int kProsody = 4;                                              // log energy, ZCR, log F0, voiced
constexpr int kSubframeDim = kMelBands + kMfcc + kProsody;               // 57
constexpr int audio_feature_dim() { return kSubframes * kSubframeDim; }  // Da = 171
// Version string recorded in the cache manifest; bump when any feature definition changes.
constexpr const char* kAudioFeatureVersion = "logmel40-mfcc13-prosody4-x3-v1";

// Number of whole motion frames in n samples at `rate`: floor(n * fps / rate).
int64_t frames_in(int64_t n_samples, int rate, int fps = 30);

// [frames, audio_feature_dim()] row-major; fps must divide evenly into sub-frame arithmetic (any int > 0).
std::vector<float> compute_audio_features(const std::vector<float>& x16k, int64_t frames, int fps = 30);

// YIN F0 of one analysis point (exposed for tests): returns F0 in Hz or 0 when unvoiced.
float yin_f0(const std::vector<float>& x, int64_t centre, int rate = kFeatureRate);

// User-supplied features (.npy [T, D]) fitted to `frames`: equal is taken as is; off by one frame is
// cut (or the last row repeated) with a warning in *warning; any other mismatch or a non-2-D array
// throws gxl::Error naming the file.
std::vector<float> fit_external_features(const NpyArray& a, int64_t frames, const std::string& path,
                                         std::string* warning);

}  // namespace gxl
