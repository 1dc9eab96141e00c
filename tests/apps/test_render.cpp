// gesturexl render through the built binary: ffprobe counts the MP4's frames (exactly the BVH's) and measures its
// audio (the WAV's length, within one frame); the contact sheet has the expected grid of poses.
#include <cairo.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "data/audio.h"
#include "data/bvh.h"
#include "test_cli_util.h"

using namespace gxl;
namespace fs = std::filesystem;

namespace {
std::string capture(const std::string& cmd) {
  std::string out;
  std::FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p);
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  pclose(p);
  return out;
}

void write_wav(const std::string& path, const std::vector<float>& x, int rate) {
  std::ofstream f(path, std::ios::binary);
  auto le = [&](uint32_t v, int n) {
    for (int i = 0; i < n; ++i) f.put(char((v >> (8 * i)) & 0xFF));
  };
  f << "RIFF";
  le(uint32_t(36 + 2 * x.size()), 4);
  f << "WAVEfmt ";
  le(16, 4), le(1, 2), le(1, 2), le(uint32_t(rate), 4), le(uint32_t(2 * rate), 4), le(2, 2), le(16, 2);
  f << "data";
  le(uint32_t(2 * x.size()), 4);
  for (float v : x) le(uint32_t(uint16_t(int16_t(std::lround(v * 32000.f)))), 2);
}
}  // namespace

TEST_CASE("render: MP4 frame count, audio length and contact sheet", "[cli][render]") {
  TempDir tmp("render");
  // 3 s of the GENEA sample and 2.5 s of speech: the video keeps every frame, the audio its own length.
  Bvh b = read_bvh(std::string(GXL_TESTDATA) + "/bvh/genea2023_skeleton/sample1.bvh");
  b.num_frames = 90;
  b.motion.resize(size_t(b.num_frames) * b.num_channels);
  const std::string bvh = tmp.path + "/clip.bvh", wav = tmp.path + "/speech.wav";
  write_bvh(bvh, b);
  Audio a = read_audio(std::string(GXL_TESTDATA) + "/speech/diffusestylegesture/tts.wav");
  a.samples.resize(size_t(2.5 * a.sample_rate));
  write_wav(wav, a.samples, a.sample_rate);
  const std::string mp4 = tmp.path + "/clip.mp4", sheet = tmp.path + "/sheet.png";
  const CliResult r =
      run_cli({"render", bvh, "--audio", wav, "--out", mp4, "--width", "640", "--height", "360", "--sheet", sheet});
  INFO(r.output);
  REQUIRE(r.status == 0);
  CHECK(r.output.find("90 frames at 30 fps") != std::string::npos);
  REQUIRE(fs::exists(mp4));
  CHECK_FALSE(fs::exists(mp4 + ".tmp"));
  const std::string probe = "ffprobe -v error -of default=nw=1 ";
  const std::string frames = capture(
      probe + "-count_frames -select_streams v:0 -show_entries stream=nb_read_frames,codec_name,width '" + mp4 + "'");
  INFO(frames);
  CHECK(frames.find("codec_name=h264") != std::string::npos);
  CHECK(frames.find("width=640") != std::string::npos);
  CHECK(frames.find("nb_read_frames=90\n") != std::string::npos);
  const std::string audio =
      capture(probe + "-select_streams a:0 -show_entries stream=codec_name,duration '" + mp4 + "'");
  INFO(audio);
  CHECK(audio.find("codec_name=aac") != std::string::npos);
  const size_t at = audio.find("duration=");
  REQUIRE(at != std::string::npos);
  CHECK(std::fabs(std::stod(audio.substr(at + 9)) - 2.5) <= 1.0 / 30);

  // 90 frames, one pose every 5: 18 cells in 3 rows of 6 (240 x 300 each).
  cairo_surface_t* s = cairo_image_surface_create_from_png(sheet.c_str());
  REQUIRE(cairo_surface_status(s) == CAIRO_STATUS_SUCCESS);
  CHECK(cairo_image_surface_get_width(s) == 1440);
  CHECK(cairo_image_surface_get_height(s) == 900);
  cairo_surface_destroy(s);
  CHECK(r.output.find("18 poses, one every 5 frames") != std::string::npos);

  // Errors name the flag; the input is never the output.
  CHECK(run_cli({"render", bvh, "--out", mp4, "--width", "641"}).output.find("--width/--height must be even") !=
        std::string::npos);
  CHECK(run_cli({"render", bvh, "--out", bvh}).output.find("refusing to overwrite the input") != std::string::npos);
}
