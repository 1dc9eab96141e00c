#include "data/audio.h"

#include <sndfile.h>
#include <soxr.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/error.h"

namespace gxl {

Audio read_audio(const std::string& path, int channel) {
  GXL_CHECK(std::filesystem::exists(path), "read_audio: file not found: '", path, "'");
  SF_INFO info{};
  SNDFILE* f = sf_open(path.c_str(), SFM_READ, &info);
  GXL_CHECK(f, "read_audio: '", path, "': cannot decode (", sf_strerror(nullptr),
            "); expected a WAV/FLAC/OGG file readable by libsndfile");
  struct Closer {
    SNDFILE* f;
    ~Closer() { sf_close(f); }
  } closer{f};
  GXL_CHECK(info.channels > 0 && info.samplerate > 0, "read_audio: '", path, "': header gives ", info.channels,
            " channels at ", info.samplerate, " Hz");
  GXL_CHECK(channel == kDownmix || (channel >= 0 && channel < info.channels), "read_audio: '", path, "': channel ",
            channel, " requested, file has ", info.channels);
  // 2^30 samples (4 GB of float) is hours of audio; a header claiming more is not a speech recording.
  constexpr sf_count_t kMaxSamples = sf_count_t(1) << 30;
  GXL_CHECK(info.frames >= 0 && info.channels <= 256 && info.frames <= kMaxSamples / info.channels, "read_audio: '",
            path, "': header claims ", info.frames, " frames x ", info.channels, " channels, more than ", kMaxSamples,
            " samples");
  // Read in blocks so a header that overstates the length costs only the data actually present.
  std::vector<float> inter;
  const sf_count_t block = sf_count_t(1) << 16;
  sf_count_t got = 0;
  while (got < info.frames) {
    const sf_count_t want = std::min(block, info.frames - got);
    inter.resize(size_t(got + want) * info.channels);
    const sf_count_t r = sf_readf_float(f, inter.data() + size_t(got) * info.channels, want);
    got += std::max<sf_count_t>(r, 0);
    if (r < want) break;
  }
  GXL_CHECK(got == info.frames, "read_audio: '", path, "': truncated data, header says ", info.frames, " frames, read ",
            got);
  for (size_t i = 0; i < inter.size(); ++i)
    GXL_CHECK(std::isfinite(inter[i]), "read_audio: '", path, "': sample ", i / info.channels, " (channel ",
              i % info.channels, ") is not a finite number");
  Audio a;
  a.sample_rate = info.samplerate;
  a.samples.resize(info.frames);
  const int c = info.channels;
  for (sf_count_t i = 0; i < info.frames; ++i) {
    if (channel != kDownmix) {
      a.samples[i] = inter[i * c + channel];
    } else {
      float s = 0.f;
      for (int k = 0; k < c; ++k) s += inter[i * c + k];
      a.samples[i] = s / c;
    }
  }
  return a;
}

std::vector<float> resample(const std::vector<float>& x, int in_rate, int out_rate) {
  GXL_CHECK(in_rate > 0 && out_rate > 0, "resample: rates must be positive, got ", in_rate, " -> ", out_rate);
  if (in_rate == out_rate || x.empty()) return x;
  const size_t want = static_cast<size_t>(std::llround(double(x.size()) * out_rate / in_rate));
  // soxr_oneshot flushes its filter tail itself and returns output aligned to input time 0.
  std::vector<float> y(want + 64);
  size_t idone = 0, odone = 0;
  const soxr_io_spec_t io = soxr_io_spec(SOXR_FLOAT32_I, SOXR_FLOAT32_I);
  const soxr_quality_spec_t q = soxr_quality_spec(SOXR_HQ, 0);
  soxr_error_t err =
      soxr_oneshot(in_rate, out_rate, 1, x.data(), x.size(), &idone, y.data(), y.size(), &odone, &io, &q, nullptr);
  GXL_CHECK(!err, "resample: libsoxr failed: ", err ? err : "");
  y.resize(odone);
  y.resize(want, 0.f);  // pad or cut the last (rounding) sample so lengths are exact
  return y;
}

Audio read_audio_at(const std::string& path, int rate, int channel) {
  Audio a = read_audio(path, channel);
  if (a.sample_rate != rate) {
    a.samples = resample(a.samples, a.sample_rate, rate);
    a.sample_rate = rate;
  }
  return a;
}

}  // namespace gxl
