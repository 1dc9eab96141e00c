// gesturexl info / gradcheck / top-level help, run through the built binary, and the Progress bar.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>

#include "apps/progress.h"
#include "core/safetensors.h"
#include "test_cli_util.h"

using namespace gxl;
namespace fs = std::filesystem;

TEST_CASE("info: config, parameter count, training state and speakers from the header", "[cli]") {
  TempDir tmp("info");
  const std::string ck = test_checkpoint(tmp.path);
  long long params = 0;
  const SafetensorsFile file = SafetensorsFile::open(ck);
  for (const auto& [n, e] : file.entries()) params += e.numel();
  REQUIRE(params > 10000);
  std::string grouped = std::to_string(params);
  for (int i = int(grouped.size()) - 3; i > 0; i -= 3) grouped.insert(size_t(i), ",");
  const CliResult r = run_cli({"info", ck});
  INFO(r.output);
  REQUIRE(r.status == 0);
  CHECK(r.output.find("parameters:  " + grouped + " in ") != std::string::npos);
  CHECK(r.output.find("d_model 16, 2 heads x 8") != std::string::npos);
  CHECK(r.output.find("training:    epoch 3, step 120 (20 in this epoch), best val 0.75") != std::string::npos);
  CHECK(r.output.find("lanes 2") != std::string::npos);
  CHECK(r.output.find("speakers:    3") != std::string::npos);
  CHECK(r.output.find("0:02* 1:03* 2:05") != std::string::npos);  // 05 has no stored skeleton
  CHECK(r.output.find("83 joints, 498 channels per frame, 30 fps (pose dim 501)") != std::string::npos);
  const CliResult j = run_cli({"info", ck, "--json"});
  CHECK(j.status == 0);
  CHECK(j.output.find("\"parameters\": " + std::to_string(params)) != std::string::npos);
}

TEST_CASE("info: errors name the file or flag", "[cli]") {
  TempDir tmp("infoerr");
  CHECK(run_cli({"info", tmp.path + "/missing.safetensors"}).output.find("not found") != std::string::npos);
  const std::string bad = tmp.path + "/bad.safetensors";
  {
    std::FILE* f = std::fopen(bad.c_str(), "wb");
    std::fputs("not a checkpoint", f);
    std::fclose(f);
  }
  const CliResult r = run_cli({"info", bad});
  CHECK(r.status != 0);
  CHECK(r.output.find("bad.safetensors") != std::string::npos);
  // a safetensors file that is no gesturexl checkpoint
  const float v[2] = {1, 2};
  write_safetensors(tmp.path + "/plain.safetensors", {{"w", {2}, v}});
  const CliResult p = run_cli({"info", tmp.path + "/plain.safetensors"});
  CHECK(p.status != 0);
  CHECK(p.output.find("not a GestureXL checkpoint") != std::string::npos);
  CHECK(run_cli({"info", "--frobnicate", bad}).output.find("unknown flag '--frobnicate'") != std::string::npos);
  CHECK(run_cli({"info"}).status == 2);
  CHECK(run_cli({"info", "--help"}).status == 0);
}

TEST_CASE("gradcheck: the whole model and the FK loss pass; an impossible tolerance fails with exit 1",
          "[cli][gradcheck]") {
  const CliResult r = run_cli({"gradcheck", "--seed", "3"});
  INFO(r.output);
  CHECK(r.status == 0);
  CHECK(r.output.find("central finite differences") != std::string::npos);
  CHECK(r.output.find("r_w_bias") != std::string::npos);
  CHECK(r.output.find("decoder_layers.1.pos_ff") != std::string::npos);
  CHECK(r.output.find("fk_loss.kin") != std::string::npos);
  CHECK(r.output.find("model:") != std::string::npos);
  CHECK(r.output.find("gradcheck: PASS") != std::string::npos);
  // The verdict comes from the numbers: with tol 1e-30 nothing passes.
  const CliResult f = run_cli({"gradcheck", "--tol", "1e-30", "--skip-fk"});
  CHECK(f.status == 1);
  CHECK(f.output.find("gradcheck: FAIL") != std::string::npos);
  // A config file: every tensor sampled (8 elements by default), still a pass.
  TempDir tmp("gradcheck");
  {
    std::FILE* f = std::fopen((tmp.path + "/c.json").c_str(), "w");
    std::fputs(R"({"d_model": 16, "n_head": 2, "d_head": 4, "d_inner": 24, "n_self": 1, "n_cross": 1, "dropout": 0.1,
      "dropatt": 0.1, "mem_len": 8, "seg_len": 4, "speaker_dim": 3, "n_speakers": 4, "audio_dim": 6, "text_dim": 5,
      "pose_dim": 9})",
               f);
    std::fclose(f);
  }
  const CliResult c = run_cli({"gradcheck", "--config", tmp.path + "/c.json", "--skip-fk", "--seed", "4"});
  INFO(c.output);
  CHECK(c.status == 0);
  CHECK(c.output.find("240 elements checked") != std::string::npos);
  CHECK(run_cli({"gradcheck", "--seed", "x"}).output.find("--seed expects an integer") != std::string::npos);
  CHECK(run_cli({"gradcheck", "--config", "/nonexistent.json"}).status != 0);
  CHECK(run_cli({"gradcheck", "--bvh", "/nonexistent.bvh", "--skip-model"}).output.find("--bvh") != std::string::npos);
}

TEST_CASE("gradcheck --list names the checks; --only runs one; --verbose prints the worst elements",
          "[cli][gradcheck]") {
  const CliResult l = run_cli({"gradcheck", "--list"});
  INFO(l.output);
  CHECK(l.status == 0);
  for (const char* c : {"softmax", "layer_norm", "rel_attention", "model", "fk_loss"})
    CHECK(l.output.find(std::string("  ") + c + " ") != std::string::npos);
  const CliResult v = run_cli({"gradcheck", "--only", "softmax", "--verbose"});
  INFO(v.output);
  CHECK(v.status == 0);
  CHECK(v.output.find("input 0 [3, 5]: worst 5 of 15 elements") != std::string::npos);
  CHECK(v.output.find("analytic") != std::string::npos);
  CHECK(v.output.find("-> PASS") != std::string::npos);
  CHECK(v.output.find("whole model") == std::string::npos);  // only the one check ran
  const CliResult f = run_cli({"gradcheck", "--only", "matmul", "--tol", "1e-30"});
  CHECK(f.status == 1);
  CHECK(f.output.find("-> FAIL") != std::string::npos);
  const CliResult u = run_cli({"gradcheck", "--only", "nosuchop"});
  CHECK(u.status != 0);
  CHECK(u.output.find("is not a check") != std::string::npos);
}

TEST_CASE("top-level help lists the new commands", "[cli]") {
  const CliResult r = run_cli({"--help"});
  CHECK(r.status == 0);
  for (const char* c : {"generate", "info", "gradcheck"}) CHECK(r.output.find(c) != std::string::npos);
  CHECK(run_cli({"nonsense"}).status == 2);
}

TEST_CASE("progress: plain lines with ETA off a terminal, one redrawn line on a terminal", "[cli]") {
  using gxl::app::Progress;
  CHECK(Progress::format_seconds(7.25) == "7.2s");
  CHECK(Progress::format_seconds(65) == "1:05");
  CHECK(Progress::format_seconds(3725) == "1:02:05");
  {
    Progress p(10, "gen", nullptr);
    // 4 of 10 done after 8 s: 2 s per item -> 12 s left
    const std::string l = p.line(4, "loss 0.5", 8.0);
    CHECK(l.find("gen [#########...............] 4/10  40.0% 8.0s elapsed, eta 12.0s  loss 0.5") == 0);
    CHECK(p.line(0, "", 1.0).find("eta ?") != std::string::npos);
    Progress u(0, "steps", nullptr);
    CHECK(u.line(5, "", 2.0) == "steps 5 done, 2.0s elapsed");
  }
  auto capture = [](bool tty) {
    std::FILE* f = std::tmpfile();
    {
      Progress p(3, "job", f, /*plain_interval=*/0.0);
      p.set_tty(tty);
      p.update(1);
      p.note("a note");
      p.update(2);
      p.update(3, "last");
      p.finish();
    }
    std::rewind(f);
    std::string s;
    char buf[512];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
    std::fclose(f);
    return s;
  };
  const std::string plain = capture(false);
  CHECK(plain.find('\r') == std::string::npos);
  CHECK(plain.find("job [") == 0);
  CHECK(plain.find("a note\n") != std::string::npos);
  CHECK(plain.find("3/3 100.0%") != std::string::npos);
  // 3 updates + the note; finish does not repeat the last line
  CHECK(std::count(plain.begin(), plain.end(), '\n') == 4);
  const std::string tty = capture(true);
  CHECK(tty.find("\rjob [") != std::string::npos);
  CHECK(tty.find("\033[K") != std::string::npos);
  CHECK(tty.find("last\033[K\n") != std::string::npos);
  CHECK(std::count(tty.begin(), tty.end(), '\n') == 2);  // the note and the final line
}
