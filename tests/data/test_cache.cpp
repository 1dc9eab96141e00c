#include <unistd.h>
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "data/audio_features.h"
#include "data/bvh.h"
#include "data/feature_cache.h"
#include "data/npy.h"

namespace fs = std::filesystem;

namespace {
const std::string kTiny = std::string(GXL_TESTDATA) + "/genea_tiny";
const std::string kVec = std::string(GXL_TESTDATA) + "/wordvec/gensim/lee_fasttext_new.bin";
}  // namespace

TEST_CASE("cache: prepare on the tiny dataset, frame counts follow the motion, rerun does nothing", "[cache]") {
  const fs::path tmp = fs::temp_directory_path() / ("gxl_test_cache_" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  fs::copy(kTiny, tmp / "data", fs::copy_options::recursive);
  gxl::PrepareOptions o;
  o.data = (tmp / "data").string();
  o.out = (tmp / "cache").string();
  o.vectors = kVec;
  std::vector<std::string> log;
  auto sink = [&](const std::string& m) { log.push_back(m); };

  auto r1 = gxl::prepare_cache(o, sink);
  CHECK(r1.computed == 24);  // 5 sessions x 4 feature files + 4 targets (no tst target)
  CHECK(r1.kept == 0);
  CHECK(r1.skipped.empty());

  auto c = gxl::load_cache(o.out);
  CHECK(c.audio_dim == gxl::audio_feature_dim());
  CHECK(c.text_dim == 10);
  CHECK(c.pose_dim == 501);
  CHECK(c.speakers == std::vector<std::string>{"01", "02", "03"});
  CHECK(c.skeletons.contains("01"));
  CHECK(c.skeletons.contains("02"));
  REQUIRE(c.sessions.size() == 5);
  for (const auto& s : c.sessions) {
    CHECK(s.frames == 240);  // the BVH clips are 240 frames; tst: 8 s of audio
    for (const auto& [p, d] : {std::pair{s.main_audio, c.audio_dim},
                               {s.inter_audio, c.audio_dim},
                               {s.main_text, c.text_dim},
                               {s.inter_text, c.text_dim}}) {
      auto a = gxl::read_npy(p);
      CHECK(a.shape == std::vector<int64_t>{240, d});
    }
    if (s.split == "tst") {
      CHECK(s.main_target.empty());
    } else {
      CHECK(gxl::read_npy(s.main_target).shape == std::vector<int64_t>{240, 501});
    }
  }
  CHECK(c.sessions[0].main_speaker == 0);
  CHECK(c.sessions[0].inter_speaker == 1);
  CHECK(c.sessions[4].inter_speaker == 2);
  // speech is present: some text frames are non-zero and some are silence
  auto t = gxl::read_npy(c.sessions[0].main_text);
  int spoken = 0;
  for (int64_t k = 0; k < 240; ++k) spoken += t.data[k * 10] != 0.f;
  CHECK(spoken > 60);
  CHECK(spoken < 240);

  log.clear();
  auto r2 = gxl::prepare_cache(o, sink);
  CHECK(r2.computed == 0);
  CHECK(r2.kept == 24);
  REQUIRE_FALSE(log.empty());
  CHECK_THAT(log.back(), Catch::Contains("nothing to do"));

  // A changed transcript re-extracts that one text file only.
  {
    std::ofstream f(tmp / "data/trn/interloctr/tsv/trn_2023_v0_003_interloctr.tsv", std::ios::app);
    f << "7.0\t7.5\tfire\n";
  }
  auto r3 = gxl::prepare_cache(o, sink);
  CHECK(r3.computed == 1);
  CHECK(r3.kept == 23);

  // An interrupted run leaves a .tmp and no final file: the rerun redoes just that file.
  fs::remove(c.sessions[1].main_audio);
  std::ofstream(c.sessions[1].main_audio + ".tmp") << "partial";
  auto r4 = gxl::prepare_cache(o, sink);
  CHECK(r4.computed == 1);
  CHECK(gxl::read_npy(c.sessions[1].main_audio).shape == std::vector<int64_t>{240, 171});

  // A broken session is skipped by name and the rest is still prepared.
  fs::remove(tmp / "data/val/main-agent/wav/val_2023_v0_001_main-agent.wav");
  auto r5 = gxl::prepare_cache(o, sink);
  REQUIRE(r5.skipped.size() == 1);
  CHECK_THAT(r5.skipped[0], Catch::Contains("val_2023_v0_001"));
  CHECK(gxl::load_cache(o.out).sessions.size() == 4);
  fs::remove_all(tmp);
}

TEST_CASE("cache: load_cache errors name the manifest field", "[cache]") {
  const fs::path tmp = fs::temp_directory_path() / ("gxl_test_cache2_" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  CHECK_THROWS_WITH(gxl::load_cache(tmp.string()), Catch::Contains("no manifest"));
  std::ofstream(tmp / "manifest.json") << R"({"format": 1, "config": {"audio_dim": 171, "text_dim": 10}})";
  CHECK_THROWS_WITH(gxl::load_cache(tmp.string()), Catch::Contains("config.pose_dim"));
  fs::remove_all(tmp);
}

TEST_CASE("cache: prepare --target moving adds the hip height to every target; switching back redoes only targets",
          "[cache][target]") {
  const fs::path tmp = fs::temp_directory_path() / ("gxl_test_cache_moving_" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  gxl::PrepareOptions o;
  o.data = kTiny;
  o.out = (tmp / "cache").string();
  o.vectors = kVec;
  o.target = "moving";
  auto sink = [](const std::string&) {};
  CHECK(gxl::prepare_cache(o, sink).computed == 24);
  const auto c = gxl::load_cache(o.out);
  CHECK(c.pose_dim == 502);
  CHECK(c.target == "moving");
  CHECK(c.moving_channels.dump() == R"([["b_root","Y"]])");
  const auto t = gxl::read_npy(c.sessions[0].main_target);
  REQUIRE(t.shape == std::vector<int64_t>{240, 502});
  const gxl::Bvh b = gxl::read_bvh(kTiny + "/trn/main-agent/bvh/trn_2023_v0_001_main-agent.bvh");
  for (int f = 0; f < 240; f += 60)
    CHECK(t.data[size_t(f) * 502 + 501] == float(b.local_translation(b.joint_nodes()[1], f)[1]));
  CHECK(gxl::prepare_cache(o, sink).computed == 0);  // rerun: nothing to do
  o.target = "paper";
  const auto r = gxl::prepare_cache(o, sink);
  CHECK(r.computed == 4);  // the four targets only
  CHECK(gxl::load_cache(o.out).pose_dim == 501);
  o.target = "both";
  CHECK_THROWS_WITH(gxl::prepare_cache(o, sink), Catch::Contains("prepare --target") && Catch::Contains("both"));
  fs::remove_all(tmp);
}
