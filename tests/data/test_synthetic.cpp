// scripts/make_synthetic.py end to end: the project's own readers accept what it writes, lengths agree,
// the dependency rules of docs/synthetic.md hold in the BVH, and the output is deterministic.
// Needs /usr/bin/python3 with python3-numpy and espeak-ng (scripts/install-deps.sh installs them).
#include <unistd.h>
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "data/audio.h"
#include "data/bvh.h"
#include "data/genea_dataset.h"
#include "data/transcript.h"

namespace fs = std::filesystem;

namespace {

const std::string kScript = std::string(GXL_SOURCE_DIR) + "/scripts/make_synthetic.py";

fs::path fresh_dir(const std::string& tag) {
  fs::path d = fs::temp_directory_path() / ("gxl_test_synth_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

int run(const std::string& args, bool quiet = false) {
  std::string cmd = "/usr/bin/python3 " + kScript + " " + args + " > /dev/null" + (quiet ? " 2>&1" : "");
  int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

int column(const gxl::Bvh& b, const std::string& joint, gxl::BvhChannel ch) {
  for (const auto& n : b.nodes)
    if (n.name == joint)
      for (size_t i = 0; i < n.channels.size(); ++i)
        if (n.channels[i] == ch) return n.first_channel + int(i);
  FAIL("joint " << joint << " channel not found");
  return -1;
}

double corr(const std::vector<double>& a, const std::vector<double>& b) {
  double ma = 0, mb = 0;
  for (size_t i = 0; i < a.size(); ++i) ma += a[i], mb += b[i];
  ma /= a.size(), mb /= b.size();
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

// One small dataset shared by the test cases below (generation takes several seconds); removed at exit.
struct SharedDataset {
  fs::path dir = fresh_dir("a");
  int rc = run("--out " + dir.string() + " --seed 3 --trn 2 --val 1 --tst 1 --min-seconds 8 --max-seconds 10");
  ~SharedDataset() { fs::remove_all(dir); }
};

const fs::path& dataset() {
  static SharedDataset d;
  INFO("make_synthetic failed; run scripts/install-deps.sh (espeak-ng, python3-numpy)");
  REQUIRE(d.rc == 0);
  return d.dir;
}

}  // namespace

TEST_CASE("synthetic dataset: GENEA layout readable by the project's readers, lengths agree", "[synthetic]") {
  const fs::path& root = dataset();
  gxl::GeneaDataset ds = gxl::scan_genea(root.string());
  CHECK(ds.skipped.empty());
  REQUIRE(ds.sessions.size() == 4);
  CHECK(ds.sessions[0].split == "trn");
  CHECK(ds.sessions[2].split == "val");
  CHECK(ds.sessions[3].split == "tst");
  CHECK(ds.sessions[3].main.bvh.empty());  // tst has no main-agent motion
  CHECK(!fs::exists(root / "tst" / "main-agent" / "bvh"));
  for (const auto& e : fs::recursive_directory_iterator(root)) CHECK(e.path().extension() != ".tmp");

  for (const auto& s : ds.sessions) {
    INFO(s.split << "/" << s.name);
    auto truth = nlohmann::json::parse(slurp(root / s.split / "truth" / (s.name + ".json")));
    const int nf = truth["n_frames"].get<int>();
    CHECK(nf % 3 == 0);
    CHECK(truth["main_agent_id"].get<int>() == s.main.speaker_id);
    CHECK(truth["interloctr_id"].get<int>() == s.inter.speaker_id);
    CHECK(s.main.speaker_id != s.inter.speaker_id);
    for (const auto* st : {&s.main, &s.inter}) {
      gxl::Audio a = gxl::read_audio(st->wav);
      CHECK(a.sample_rate == 16000);
      CHECK(int64_t(a.samples.size()) * 30 == int64_t(nf) * 16000);  // bvh frames = wav duration * 30
      auto words = gxl::read_tsv(st->tsv);
      CHECK(!words.empty());
      for (size_t i = 0; i < words.size(); ++i) {
        CHECK(words[i].end >= words[i].start);
        CHECK(words[i].end <= a.seconds() + 1e-9);
        if (i) CHECK(words[i].start >= words[i - 1].end);
      }
      std::string bvh_path = st->bvh;
      if (st == &s.inter && bvh_path.empty())
        bvh_path = (root / s.split / "interloctr" / "bvh" / (s.name + "_interloctr.bvh")).string();
      if (bvh_path.empty()) continue;  // tst main agent
      gxl::Bvh b = gxl::read_bvh(bvh_path);
      CHECK(b.warnings.empty());
      CHECK(b.num_joints() == 83);
      CHECK(b.num_channels == 498);
      CHECK(b.fps() == 30);
      CHECK(b.num_frames == nf);
    }
    // keyword intervals in truth are exactly the main agent's "high" words of the tsv
    std::vector<std::pair<double, double>> kw;
    for (const auto& w : gxl::read_tsv(s.main.tsv))
      if (w.text == "high") kw.emplace_back(w.start, w.end);
    const auto& tk = truth["keyword_intervals"];
    REQUIRE(tk.size() == kw.size());
    for (size_t i = 0; i < kw.size(); ++i) {
      CHECK(tk[i][0].get<double>() == Approx(kw[i].first).margin(1e-9));
      CHECK(tk[i][1].get<double>() == Approx(kw[i].second).margin(1e-9));
    }
  }
}

TEST_CASE("synthetic dataset: BVH channels follow the documented dependency rules", "[synthetic]") {
  const fs::path& root = dataset();
  gxl::Bvh base = gxl::read_bvh(std::string(GXL_TESTDATA) + "/bvh/genea2023_skeleton/sample1.bvh");
  gxl::GeneaDataset ds = gxl::scan_genea(root.string());
  using C = gxl::BvhChannel;
  struct Rule {
    const char* joint;
    C ch;
    const char* key;
    const char* source;
  };
  const Rule rules[] = {{"b_r_forearm", C::Yrotation, "b_r_forearm.Yrotation", "energy"},
                        {"b_l_arm", C::Zrotation, "b_l_arm.Zrotation", "keyword_raise"},
                        {"b_neck0", C::Yrotation, "b_neck0.Yrotation", "head_turn"}};
  int checked = 0;
  for (const auto& s : ds.sessions) {
    if (s.main.bvh.empty()) continue;
    INFO(s.split << "/" << s.name);
    auto truth = nlohmann::json::parse(slurp(root / s.split / "truth" / (s.name + ".json")));
    gxl::Bvh b = gxl::read_bvh(s.main.bvh);
    for (const auto& r : rules) {
      INFO(r.key);
      int c = column(b, r.joint, r.ch);
      REQUIRE(c == column(base, r.joint, r.ch));
      auto delta = truth["deltas_deg"][r.key].get<std::vector<double>>();
      auto src = truth["channels"][r.source].get<std::vector<double>>();
      std::vector<double> v(b.num_frames);
      double max_resid = 0;
      for (int t = 0; t < b.num_frames; ++t) {
        v[t] = b.frame(t)[c];
        max_resid = std::max(max_resid, std::abs(v[t] - base.frame(0)[c] - delta[t]));
      }
      CHECK(max_resid < 2.0);  // only the 0.3 deg noise and 2-decimal rounding remain
      double sd = 0;
      for (double x : src) sd = std::max(sd, x);
      if (sd > 0.05) CHECK(std::abs(corr(v, src)) > 0.9);
    }
    // speaker lean: constant offset of b_spine1.Zrotation
    int c = column(b, "b_spine1", C::Zrotation);
    double mean = 0;
    for (int t = 0; t < b.num_frames; ++t) mean += b.frame(t)[c] - base.frame(0)[c];
    mean /= b.num_frames;
    CHECK(mean == Approx(truth["speaker_lean_deg"].get<double>()).margin(0.3));
    ++checked;
  }
  CHECK(checked == 3);
  CHECK(run("--out " + root.string() + " --verify") == 0);
}

TEST_CASE("synthetic dataset: deterministic, prefix-stable, refuses a non-empty output", "[synthetic]") {
  const fs::path& a = dataset();
  fs::path b = fresh_dir("b"), c = fresh_dir("c");
  REQUIRE(run("--out " + b.string() + " --seed 3 --trn 1 --val 0 --tst 0 --min-seconds 8 --max-seconds 10") == 0);
  for (const char* rel :
       {"trn/main-agent/bvh/trn_2023_v0_001_main-agent.bvh", "trn/main-agent/wav/trn_2023_v0_001_main-agent.wav",
        "trn/interloctr/tsv/trn_2023_v0_001_interloctr.tsv", "trn/truth/trn_2023_v0_001.json"}) {
    INFO(rel);
    CHECK(slurp(a / rel) == slurp(b / rel));
  }
  REQUIRE(run("--out " + c.string() + " --seed 4 --trn 1 --val 0 --tst 0 --min-seconds 8 --max-seconds 10") == 0);
  CHECK(slurp(a / "trn/main-agent/wav/trn_2023_v0_001_main-agent.wav") !=
        slurp(c / "trn/main-agent/wav/trn_2023_v0_001_main-agent.wav"));

  const std::string before = slurp(b / "trn/metadata.csv");
  CHECK(run("--out " + b.string() + " --seed 9 --trn 1 --val 0 --tst 0", /*quiet=*/true) != 0);
  CHECK(slurp(b / "trn/metadata.csv") == before);
  fs::remove_all(b);
  fs::remove_all(c);
}
