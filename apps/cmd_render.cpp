// gesturexl render: BVH motion to an H.264/AAC MP4 (frames drawn with Cairo by apps/motion_render.h, piped to
// ffmpeg as raw video at the BVH's frame rate, the audio muxed in as it is) and a contact sheet PNG.
// Outputs are written to a temp file in the same folder and renamed; inputs are never overwritten.
#include <cairo.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "apps/args.h"
#include "apps/commands.h"
#include "apps/motion_render.h"
#include "apps/plot.h"
#include "apps/progress.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "data/bvh.h"

namespace gxl::app {

namespace {
namespace fs = std::filesystem;

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

void check_output(const std::string& out, const char* flag, const std::vector<std::string>& inputs) {
  GXL_CHECK(!fs::is_directory(out), "render: ", flag, " '", out, "' is a folder, expected a file name");
  GXL_CHECK(fs::is_directory(fs::absolute(out).parent_path()), "render: ", flag, " '", out, "': folder does not exist");
  for (const auto& in : inputs)
    if (!in.empty()) check_not_same_file(out, in);
}

void write_sheet(const MotionPainter& mp, int every, const std::string& out) {
  constexpr int kCols = 6, kW = 240, kH = 300;
  const int n = (mp.frames() + every - 1) / every, rows = (n + kCols - 1) / kCols;
  cairo_surface_t* s = cairo_image_surface_create(CAIRO_FORMAT_RGB24, kCols * kW, rows * kH);
  cairo_t* cr = cairo_create(s);
  cairo_set_source_rgb(cr, 0.06, 0.07, 0.09);
  cairo_paint(cr);
  for (int i = 0; i < n; ++i) mp.cell(cr, i * every, (i % kCols) * kW + 1, (i / kCols) * kH + 1, kW - 2, kH - 2);
  cairo_destroy(cr);
  const std::string png = png_bytes(s, "render");
  cairo_surface_destroy(s);
  write_file_atomic(out, png, "render");
  std::printf("wrote %s: %d poses, one every %d frames (%.2f s)\n", out.c_str(), n, every, every / double(mp.fps()));
}

void write_video(const MotionPainter& mp, int w, int h, const std::string& audio, const std::string& out) {
  GXL_CHECK(std::system("command -v ffmpeg >/dev/null 2>&1") == 0,
            "render: ffmpeg not found on PATH (Debian: apt-get install ffmpeg, or run scripts/install-deps.sh)");
  // ffmpeg writes into a unique temporary beside the output (its name cannot be an input's), which commit() renames.
  AtomicFile file(out, "render");
  const std::string tmp = file.temp_path();
  std::string cmd = "ffmpeg -hide_banner -loglevel error -nostdin -y -f rawvideo -pix_fmt bgr0 -s " +
                    std::to_string(w) + "x" + std::to_string(h) + " -framerate " + std::to_string(mp.fps()) + " -i -";
  if (!audio.empty()) cmd += " -i " + quote(audio);
  cmd += " -map 0:v:0";
  if (!audio.empty()) cmd += " -map 1:a:0 -c:a aac -b:a 128k";
  cmd += " -c:v libx264 -preset veryfast -crf 21 -pix_fmt yuv420p -movflags +faststart -f mp4 " + quote(tmp);
  // Cairo RGB24 is one native 32-bit word per pixel (0x00RRGGBB): bytes B, G, R, x on little-endian machines.
  cairo_surface_t* s = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
  GXL_CHECK(cairo_image_surface_get_stride(s) == 4 * w, "render: unexpected Cairo stride");
  cairo_t* cr = cairo_create(s);
  std::FILE* pipe = popen(cmd.c_str(), "w");
  GXL_CHECK(pipe, "render: cannot start ffmpeg");
  Progress bar(mp.frames(), "render", stdout);
  bool ok = true;
  for (int t = 0; t < mp.frames() && ok; ++t) {
    mp.frame(cr, t);
    cairo_surface_flush(s);
    ok = std::fwrite(cairo_image_surface_get_data(s), size_t(4 * w), size_t(h), pipe) == size_t(h);
    bar.update(t + 1);
  }
  bar.finish();
  const int rc = pclose(pipe);
  cairo_destroy(cr);
  cairo_surface_destroy(s);
  if (!ok || rc != 0) {
    fail("render: ffmpeg failed (exit status ", rc, ") writing ", out, ok ? "" : " (pipe closed early)");
  }
  file.commit();
}
}  // namespace

int cmd_render(int argc, char** argv) {
  Args a("render",
         {{"--interlocutor", true, "the interlocutor's BVH, drawn facing the main agent"},
          {"--audio", true, "speech to mux in (any format ffmpeg reads), kept at its full length"},
          {"--out", true, "output .mp4 (H.264 + AAC, at the BVH's frame rate)"},
          {"--width", true, "video width in pixels, even (default 1280)"},
          {"--height", true, "video height in pixels, even (default 720)"},
          {"--sheet", true, "also write a contact sheet PNG"},
          {"--sheet-every", true, "contact sheet: one pose every N frames (default: about 18 poses)"}},
         argc, argv, 2);
  if (a.help() || argc <= 2) {
    std::printf("%s", a.usage("IN.bvh [--interlocutor B.bvh] [--audio a.wav] --out video.mp4 [--width W --height H] "
                              "[--sheet sheet.png]",
                              "  gesturexl render motion.bvh --audio speech.wav --out motion.mp4\n"
                              "  gesturexl render main.bvh --interlocutor inter.bvh --audio main.wav --out dyad.mp4 "
                              "--sheet dyad.png\n"
                              "  gesturexl render motion.bvh --sheet poses.png --sheet-every 15   # sheet only")
                          .c_str());
    return a.help() ? 0 : 2;
  }
  GXL_CHECK(a.positional().size() == 1, "render: expected exactly one IN.bvh, got ", a.positional().size(),
            " positional arguments");
  GXL_CHECK(a.has("--out") || a.has("--sheet"), "render: give --out video.mp4 and/or --sheet sheet.png");
  const std::string in = a.positional()[0], inter = a.str("--interlocutor", ""), audio = a.str("--audio", "");
  for (const auto& [p, flag] : {std::pair{in, "IN.bvh"}, {inter, "--interlocutor"}, {audio, "--audio"}})
    GXL_CHECK(p.empty() || fs::is_regular_file(p), "render: ", flag, " file '", p, "' not found");
  const int w = int(a.integer("--width", 1280)), h = int(a.integer("--height", 720));
  GXL_CHECK(w >= 64 && h >= 64 && w % 2 == 0 && h % 2 == 0 && w <= 7680 && h <= 4320,
            "render: --width/--height must be even and within 64..7680 x 64..4320, got ", w, "x", h);
  const std::vector<std::string> inputs{in, inter, audio};
  if (a.has("--out")) check_output(a.str("--out"), "--out", inputs);
  if (a.has("--sheet")) check_output(a.str("--sheet"), "--sheet", inputs);

  const Bvh main = read_bvh(in);
  Bvh other;
  if (!inter.empty()) other = read_bvh(inter);
  const MotionPainter mp(main, inter.empty() ? nullptr : &other, w, h);
  if (a.has("--sheet")) {
    const int every = int(a.integer("--sheet-every", std::max(1, (mp.frames() + 17) / 18)));
    GXL_CHECK(every > 0, "render: --sheet-every must be positive, got ", every);
    write_sheet(mp, every, a.str("--sheet"));
  }
  if (a.has("--out")) {
    const auto t0 = std::chrono::steady_clock::now();
    write_video(mp, w, h, audio, a.str("--out"));
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("wrote %s: %d frames at %d fps (%.2f s of motion) in %.1f s%s\n", a.str("--out").c_str(), mp.frames(),
                mp.fps(), mp.frames() / double(mp.fps()), s, audio.empty() ? "" : ", with audio");
  }
  return 0;
}

}  // namespace gxl::app
