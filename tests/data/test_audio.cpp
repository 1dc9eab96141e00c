#include <sndfile.h>
#include <unistd.h>
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "data/audio.h"

namespace fs = std::filesystem;

namespace {
fs::path tmpdir() {
  fs::path d = fs::temp_directory_path() / ("gxl_test_audio_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

std::vector<float> tone(int rate, double hz, double amp, size_t n, double phase = 0) {
  std::vector<float> x(n);
  for (size_t i = 0; i < n; ++i) x[i] = float(amp * std::sin(2 * M_PI * hz * double(i) / rate + phase));
  return x;
}

void write_wav(const fs::path& p, int rate, int channels, int format, const std::vector<float>& inter) {
  SF_INFO info{};
  info.samplerate = rate;
  info.channels = channels;
  info.format = format;
  SNDFILE* f = sf_open(p.c_str(), SFM_WRITE, &info);
  REQUIRE(f);
  sf_writef_float(f, inter.data(), inter.size() / channels);
  sf_close(f);
}

// Amplitude of the component at `hz` by projection on sin and cos, over the middle of the signal.
double amplitude_at(const std::vector<float>& y, int rate, double hz) {
  size_t a = y.size() / 10, b = y.size() - y.size() / 10;
  double s = 0, c = 0;
  for (size_t i = a; i < b; ++i) {
    s += y[i] * std::sin(2 * M_PI * hz * double(i) / rate);
    c += y[i] * std::cos(2 * M_PI * hz * double(i) / rate);
  }
  return 2 * std::sqrt(s * s + c * c) / double(b - a);
}

double rms_middle(const std::vector<float>& y) {
  size_t a = y.size() / 10, b = y.size() - y.size() / 10;
  double s = 0;
  for (size_t i = a; i < b; ++i) s += double(y[i]) * y[i];
  return std::sqrt(s / double(b - a));
}

std::string error_of(const std::string& path) {
  try {
    gxl::read_audio(path);
  } catch (const gxl::Error& e) {
    return e.what();
  }
  return "no error";
}
}  // namespace

TEST_CASE("audio: 48 kHz tone resampled to 16 kHz keeps frequency, amplitude, phase and exact length", "[audio]") {
  auto x = tone(48000, 1000.0, 0.5, 48000);
  auto y = gxl::resample(x, 48000, 16000);
  CHECK(y.size() == 16000);
  CHECK(amplitude_at(y, 16000, 1000.0) == Approx(0.5).epsilon(1e-3));
  // no delay: the output matches the analytic 16 kHz tone sample by sample in the middle
  auto ref = tone(16000, 1000.0, 0.5, 16000);
  double err = 0;
  for (size_t i = 2000; i < 14000; ++i) err = std::max(err, double(std::fabs(y[i] - ref[i])));
  CHECK(err < 1e-3);
}

TEST_CASE("audio: 12 kHz tone at 48 kHz vanishes at 16 kHz (no aliasing to 4 kHz)", "[audio]") {
  auto x = tone(48000, 12000.0, 0.5, 48000);
  auto y = gxl::resample(x, 48000, 16000);
  CHECK(y.size() == 16000);
  CHECK(rms_middle(y) < 1e-4);
  CHECK(amplitude_at(y, 16000, 4000.0) < 1e-4);
}

TEST_CASE("audio: 44.1 kHz and 24 kHz lengths are exact to the sample", "[audio]") {
  for (size_t n : {44100u, 44101u, 12345u, 1u}) {
    auto y = gxl::resample(std::vector<float>(n, 0.1f), 44100, 16000);
    CHECK(y.size() == size_t(std::llround(n * 16000.0 / 44100)));
  }
  auto x = tone(24000, 440.0, 0.25, 24000 * 3 + 7);
  auto y = gxl::resample(x, 24000, 16000);
  CHECK(y.size() == size_t(std::llround((24000 * 3 + 7) * 16000.0 / 24000)));
  CHECK(amplitude_at(y, 16000, 440.0) == Approx(0.25).epsilon(1e-3));
}

TEST_CASE("audio: 24-bit stereo WAV at 48 kHz: channel choice and downmix", "[audio]") {
  auto d = tmpdir();
  auto l = tone(48000, 500.0, 0.4, 9600), r = tone(48000, 2000.0, 0.2, 9600);
  std::vector<float> inter(2 * l.size());
  for (size_t i = 0; i < l.size(); ++i) {
    inter[2 * i] = l[i];
    inter[2 * i + 1] = r[i];
  }
  write_wav(d / "st.wav", 48000, 2, SF_FORMAT_WAV | SF_FORMAT_PCM_24, inter);
  auto a0 = gxl::read_audio((d / "st.wav").string(), 0);
  auto a1 = gxl::read_audio((d / "st.wav").string(), 1);
  auto am = gxl::read_audio((d / "st.wav").string());
  REQUIRE(a0.samples.size() == 9600);
  CHECK(a0.sample_rate == 48000);
  CHECK(a0.samples[100] == Approx(l[100]).margin(1e-6));
  CHECK(a1.samples[100] == Approx(r[100]).margin(1e-6));
  CHECK(am.samples[100] == Approx(0.5 * (l[100] + r[100])).margin(1e-6));
  auto a16 = gxl::read_audio_at((d / "st.wav").string(), 16000, 1);
  CHECK(a16.samples.size() == 3200);
  CHECK(amplitude_at(a16.samples, 16000, 2000.0) == Approx(0.2).epsilon(2e-3));
  CHECK(amplitude_at(a16.samples, 16000, 500.0) < 1e-3);
  CHECK_THAT(
      [&] {
        try {
          gxl::read_audio((d / "st.wav").string(), 2);
        } catch (const gxl::Error& e) {
          return std::string(e.what());
        }
        return std::string();
      }(),
      Catch::Contains("channel 2") && Catch::Contains("st.wav"));
  fs::remove_all(d);
}

TEST_CASE("audio: bundled FLAC and stereo WAV decode with their native rates", "[audio]") {
  auto f = gxl::read_audio(std::string(GXL_TESTDATA) + "/speech/mfa/mfa_michael.flac");
  CHECK(f.sample_rate == 16000);
  CHECK(f.seconds() == Approx(1.36).margin(0.02));
  auto s = gxl::read_audio(std::string(GXL_TESTDATA) + "/speech/mfa/michaelandsickmichael.wav", 1);
  CHECK(s.sample_rate == 16000);
  CHECK(s.seconds() == Approx(52.44).margin(0.05));
  // channel 2 speaks only in the second half (cold_corpus follows acoustic_corpus)
  std::vector<float> first(s.samples.begin(), s.samples.begin() + 16000 * 20);
  std::vector<float> second(s.samples.begin() + 16000 * 30, s.samples.begin() + 16000 * 50);
  CHECK(rms_middle(second) > 10 * rms_middle(first));
}

TEST_CASE("audio: bad header, unknown sample format and missing file are clear errors", "[audio]") {
  auto d = tmpdir();
  {
    std::ofstream o(d / "bad.wav", std::ios::binary);
    o << "RIFF\x10\0\0\0WAVEjunkjunkjunk";
  }
  CHECK_THAT(error_of((d / "bad.wav").string()), Catch::Contains("bad.wav") && Catch::Contains("cannot decode"));
  {
    // A well-formed RIFF/WAVE with an unregistered format tag 0x7777.
    std::ofstream o(d / "fmt.wav", std::ios::binary);
    auto u32 = [&](uint32_t v) {
      for (int i = 0; i < 4; ++i) o.put(char((v >> (8 * i)) & 0xff));
    };
    auto u16 = [&](uint16_t v) {
      o.put(char(v & 0xff));
      o.put(char(v >> 8));
    };
    o << "RIFF";
    u32(36 + 8);
    o << "WAVE"
      << "fmt ";
    u32(16);
    u16(0x7777);
    u16(1);
    u32(16000);
    u32(32000);
    u16(2);
    u16(16);
    o << "data";
    u32(8);
    u32(0);
    u32(0);
  }
  CHECK_THAT(error_of((d / "fmt.wav").string()), Catch::Contains("fmt.wav"));
  CHECK_THAT(error_of((d / "none.wav").string()), Catch::Contains("not found"));
  fs::remove_all(d);
}
