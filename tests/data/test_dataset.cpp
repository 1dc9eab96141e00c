#include <unistd.h>
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "data/genea_dataset.h"

namespace fs = std::filesystem;

namespace {
const std::string kTiny = std::string(GXL_TESTDATA) + "/genea_tiny";
fs::path copy_tiny(const std::string& tag) {
  fs::path d = fs::temp_directory_path() / ("gxl_test_ds_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::copy(kTiny, d, fs::copy_options::recursive);
  return d;
}
}  // namespace

TEST_CASE("dataset: the tiny GENEA layout scans into 5 sessions with per-stream speaker ids", "[dataset]") {
  auto ds = gxl::scan_genea(kTiny);
  CHECK(ds.skipped.empty());
  REQUIRE(ds.sessions.size() == 5);
  CHECK(ds.sessions[0].split == "trn");
  CHECK(ds.sessions[0].name == "trn_2023_v0_001");
  CHECK(ds.sessions[3].split == "val");
  CHECK(ds.sessions[4].split == "tst");
  CHECK(ds.sessions[4].main.bvh.empty());  // tst has no main-agent motion
  CHECK(ds.sessions[0].main.speaker_id == 1);
  CHECK(ds.sessions[0].inter.speaker_id == 2);  // the interlocutor keeps its own id
  CHECK(ds.sessions[0].main.fingers);
  CHECK_FALSE(ds.sessions[0].inter.fingers);
  CHECK(ds.sessions[1].main.fingers);  // "finger_incl" spelling
  CHECK(ds.speaker_ids == std::vector<int>{1, 2, 3});
  CHECK(ds.speaker_index(3) == 2);
  CHECK_THROWS_WITH(ds.speaker_index(17), Catch::Contains("unknown speaker id 17"));
}

TEST_CASE("dataset: missing or empty files skip their session by name, the rest survives", "[dataset]") {
  auto d = copy_tiny("skip");
  fs::remove(d / "trn/interloctr/wav/trn_2023_v0_002_interloctr.wav");
  std::ofstream(d / "trn/main-agent/bvh/trn_2023_v0_003_main-agent.bvh", std::ios::trunc).flush();
  std::ofstream(d / "val/main-agent/tsv/val_2023_v0_001_main-agent.tsv", std::ios::trunc).flush();  // empty = silence
  fs::copy_file(d / "trn/main-agent/wav/trn_2023_v0_001_main-agent.wav",
                d / "trn/main-agent/wav/trn_2023_v0_009_main-agent.wav");
  auto ds = gxl::scan_genea(d.string());
  REQUIRE(ds.sessions.size() == 3);
  REQUIRE(ds.skipped.size() == 3);
  CHECK_THAT(ds.skipped[0],
             Catch::Contains("trn_2023_v0_002") && Catch::Contains("missing") && Catch::Contains("interloctr.wav"));
  CHECK_THAT(ds.skipped[1], Catch::Contains("trn_2023_v0_003") && Catch::Contains("empty"));
  CHECK_THAT(ds.skipped[2], Catch::Contains("trn_2023_v0_009") && Catch::Contains("no row in metadata"));
  fs::remove_all(d);
}

TEST_CASE("dataset: malformed metadata rows are errors naming file and line", "[dataset]") {
  auto d = copy_tiny("meta");
  auto meta = d / "trn/metadata.csv";
  auto with = [&](const std::string& rows) {
    std::ofstream(meta) << "prefix,main-agent_id,main-agent_has_fingers,interloctr_id,interloctr_has_fingers\n" << rows;
    try {
      gxl::scan_genea(d.string());
    } catch (const gxl::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK_THAT(with("trn_2023_v0_001,01,fingers_incl,02,fingers_excl\ntrn_2023_v0_002,02,finger_incl,01\n"),
             Catch::Contains("metadata.csv:3") && Catch::Contains("missing field 'interloctr_has_fingers'"));
  CHECK_THAT(with("trn_2023_v0_001,01,fingers_incl,,fingers_excl\n"),
             Catch::Contains("metadata.csv:2") && Catch::Contains("'interloctr_id' is empty"));
  CHECK_THAT(with("trn_2023_v0_001,x1,fingers_incl,02,fingers_excl\n"),
             Catch::Contains("metadata.csv:2") && Catch::Contains("unknown speaker id 'x1'"));
  CHECK_THAT(with("trn_2023_v0_001,01,fingers_maybe,02,fingers_excl\n"),
             Catch::Contains("metadata.csv:2") && Catch::Contains("fingers_maybe"));
  fs::remove_all(d);
}

TEST_CASE("dataset: metadata.csv with a UTF-8 BOM reads; a wrong header is an error naming the file", "[dataset]") {
  auto d = copy_tiny("bom");
  auto meta = d / "trn/metadata.csv";
  const std::string header = "prefix,main-agent_id,main-agent_has_fingers,interloctr_id,interloctr_has_fingers\n";
  const std::string rows =
      "trn_2023_v0_001,01,fingers_incl,02,fingers_excl\ntrn_2023_v0_002,02,finger_excl,01,finger_incl\n";
  std::ofstream(meta) << "\xEF\xBB\xBF" << header << rows;
  const auto r = gxl::read_metadata(meta.string());
  REQUIRE(r.size() == 2);
  CHECK(r[0].prefix == "trn_2023_v0_001");
  CHECK(r[0].main_fingers);
  CHECK(!r[1].main_fingers);  // both spellings of the flag
  CHECK(r[1].inter_fingers);
  auto error_with = [&](const std::string& text) {
    std::ofstream(meta) << text;
    try {
      gxl::read_metadata(meta.string());
    } catch (const gxl::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK_THAT(error_with("prefix,main_id,main_fingers,inter_id,inter_fingers\n" + rows),
             Catch::Contains("trn/metadata.csv:1") && Catch::Contains("header is 'prefix,main_id"));
  CHECK_THAT(error_with(rows), Catch::Contains("metadata.csv:1") && Catch::Contains("expected 'prefix,main-agent_id"));
  CHECK_THAT(error_with("\xEF\xBB\xBF" + header.substr(0, header.size() - 1) + ",extra\n" + rows),
             Catch::Contains("metadata.csv:1") && Catch::Contains("header is"));
  fs::remove_all(d);
}

TEST_CASE("dataset: a doubled split folder (tst/tst/) is read and noted", "[dataset]") {
  auto d = copy_tiny("doubled");
  fs::rename(d / "tst", d / "tst_inner");
  fs::create_directories(d / "tst");
  fs::rename(d / "tst_inner", d / "tst" / "tst");
  const auto ds = gxl::scan_genea(d.string());
  CHECK(ds.skipped.empty());
  REQUIRE(ds.sessions.size() == 5);
  CHECK(ds.sessions[4].split == "tst");
  CHECK(ds.sessions[4].main.wav.find("tst/tst/main-agent/wav/") != std::string::npos);
  REQUIRE(ds.notes.size() == 1);
  CHECK_THAT(ds.notes[0], Catch::Contains("tst/tst/") && Catch::Contains("doubled"));
  // Only one level: tst/tst/tst/ is not searched.
  fs::rename(d / "tst" / "tst", d / "deep");
  fs::create_directories(d / "tst" / "tst");
  fs::rename(d / "deep", d / "tst" / "tst" / "tst");
  const auto ds2 = gxl::scan_genea(d.string());
  CHECK(ds2.sessions.size() == 4);
  REQUIRE(!ds2.skipped.empty());
  CHECK_THAT(ds2.skipped.back(), Catch::Contains("tst: no metadata.csv"));
  fs::remove_all(d);
}
