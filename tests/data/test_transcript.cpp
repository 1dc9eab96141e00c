#include <unistd.h>
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "data/transcript.h"

namespace fs = std::filesystem;

namespace {
const std::string kData = GXL_TESTDATA;
fs::path write_file(const std::string& name, const std::string& text) {
  fs::path d = fs::temp_directory_path() / ("gxl_test_tr_" + std::to_string(::getpid()));
  fs::create_directories(d);
  std::ofstream(d / name) << text;
  return d / name;
}
std::string error_of(const fs::path& p) {
  try {
    gxl::read_transcript(p.string());
  } catch (const gxl::Error& e) {
    return e.what();
  }
  return "no error";
}
}  // namespace

TEST_CASE("transcript: GENEA tsv, several words per line share the interval, punctuation stripped", "[transcript]") {
  auto p = write_file("a.tsv", "0.5\t1.0\tHello,\n1.0\t2.5\tthat's it. ok!\r\n\n3\t3.5\t\"quoted\"\n");
  auto w = gxl::read_tsv(p.string());
  REQUIRE(w.size() == 5);
  CHECK(w[0].text == "Hello");
  CHECK(w[1].text == "that's");
  CHECK(w[1].start == 1.0);
  CHECK(w[1].end == Approx(1.5));
  CHECK(w[2].text == "it");
  CHECK(w[2].start == Approx(1.5));
  CHECK(w[3].text == "ok");
  CHECK(w[3].end == 2.5);
  CHECK(w[4].text == "quoted");
  CHECK(gxl::clean_word("sil").empty());
  CHECK(gxl::clean_word("'twas'").empty() == false);
}

TEST_CASE("transcript: empty file is silence; space-separated tsv with float noise reads", "[transcript]") {
  CHECK(gxl::read_tsv(write_file("e.tsv", "").string()).empty());
  auto w = gxl::read_tsv(kData + "/speech/diffusestylegesture/tts_align_process.tsv");
  REQUIRE(w.size() == 21);
  CHECK(w[0].text == "Nice");
  CHECK(w[0].start == 0.13);
  auto f = gxl::align_words(gxl::read_tsv(write_file("e.tsv", "").string()), 10);
  CHECK(f == std::vector<int>(10, -1));
}

TEST_CASE("transcript: malformed tsv lines are errors naming file and line", "[transcript]") {
  CHECK_THAT(error_of(write_file("b1.tsv", "0\t1\ta\n2.0\t1.5\tb\n")),
             Catch::Contains("b1.tsv:2") && Catch::Contains("before start"));
  CHECK_THAT(error_of(write_file("b2.tsv", "0\t1\ta\n\n0.x\t1.5\tb\n")),
             Catch::Contains("b2.tsv:3") && Catch::Contains("'0.x' is not a number"));
  CHECK_THAT(error_of(write_file("b5.tsv", "0\tnan\tx\n")), Catch::Contains("b5.tsv:1"));
}

TEST_CASE("transcript: TextGrid short and long formats give the words tier", "[transcript]") {
  auto s = gxl::read_textgrid(kData + "/speech/mfa/acoustic_corpus.TextGrid");
  CHECK(s.size() == 58);  // SOURCES.md: 58 words
  CHECK(s[0].text == "this");
  CHECK(s[0].start == 1.05);
  CHECK(s[0].end == 1.2);
  auto l = gxl::read_textgrid(kData + "/speech/mfa/mfa_michael.TextGrid");
  REQUIRE(l.size() == 3);
  CHECK(l[0].text == "montreal");
  CHECK(l[2].text == "aligner");
  CHECK(l[2].end == 1.358685);
  auto b = gxl::read_transcript(kData + "/speech/beat2/2_scott_0_2_2.TextGrid");
  CHECK(b.size() >= 190);
  CHECK(b.back().end <= 62.01);
  // utterance-level tiers named after speakers; several words per interval share it
  auto m = gxl::read_textgrid(kData + "/speech/mfa/michaelandsickmichael.TextGrid", "sickmichael");
  CHECK(m.size() > 20);
  CHECK(m.front().start > 26.0);
  CHECK_THROWS_WITH(gxl::read_textgrid(kData + "/speech/mfa/mfa_michael.TextGrid", "nope"), Catch::Contains("nope"));
  CHECK_THAT(error_of(write_file("x.TextGrid",
                                 "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n0\n1\n<exists>\n1\n"
                                 "\"IntervalTier\"\n\"words\"\n0\n1\n2\n0\n0.5\n\"a\"\n0.7\n0.6\n\"b\"\n")),
             Catch::Contains("x.TextGrid:15") && Catch::Contains("before its start"));
  CHECK_THAT(error_of(write_file("y.TextGrid",
                                 "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n0\n1\n<exists>\n1\n"
                                 "\"IntervalTier\"\n\"words\"\n0\n1\n2\n0\n0.5\n\"a\"\n")),
             Catch::Contains("y.TextGrid") && Catch::Contains("unexpected end"));
}

TEST_CASE("transcript: frame alignment uses frame centres; bursts of short words do not delay later ones",
          "[transcript]") {
  std::vector<gxl::Word> w = {{0.0, 0.01, "a"},   {0.01, 0.02, "b"},   {0.02, 0.03, "c"},           {0.03, 0.04, "d"},
                              {1.0, 1.5, "late"}, {1.5, 1.51, "tiny"}, {2.0, 2.0 + 1.0 / 30, "one"}};
  auto f = gxl::align_words(w, 90);
  CHECK(f[0] == 1);   // centre 1/60 s lies in "b" [0.01, 0.02)
  CHECK(f[1] == -1);  // centre 0.05 s: after the burst
  // frames 30..44 have centres (k+0.5)/30 in [1.0, 1.5): all "late", no lag from the burst
  for (int k = 30; k < 45; ++k) CHECK(f[k] == 4);
  CHECK(f[29] == -1);
  CHECK(f[45] == -1);  // "tiny" covers no frame centre
  CHECK(f[60] == 6);
  CHECK(f[61] == -1);
}

TEST_CASE("transcript: tsv lines with fewer than three fields are skipped with a warning naming file and line",
          "[transcript]") {
  const auto p = write_file("short.tsv", "0\t1\thello\n1\t2\n2 3\n4\n3\t4\tworld\n");
  std::vector<std::string> w;
  const auto words = gxl::read_tsv(p.string(), &w);
  REQUIRE(words.size() == 2);
  CHECK(words[0].text == "hello");
  CHECK(words[1].text == "world");
  REQUIRE(w.size() == 3);
  CHECK_THAT(w[0], Catch::Contains("short.tsv:2") && Catch::Contains("2 field(s)") && Catch::Contains("skipped"));
  CHECK_THAT(w[1], Catch::Contains("short.tsv:3") && Catch::Contains("2 field(s)"));
  CHECK_THAT(w[2], Catch::Contains("short.tsv:4") && Catch::Contains("1 field(s)"));
  CHECK(error_of(p) == "no error");  // not fatal (stderr gets the warnings)
}

TEST_CASE("transcript: laughter '#'/'###' becomes the word laughter, '(?)' is no word, fillers stay words",
          "[transcript]") {
  CHECK(gxl::clean_word("#") == "laughter");
  CHECK(gxl::clean_word("###") == "laughter");
  CHECK(gxl::clean_word("#.") == "laughter");
  CHECK(gxl::clean_word("(?)") == "");
  CHECK(gxl::clean_word("um.") == "um");
  CHECK(gxl::clean_word("uh") == "uh");
  CHECK(gxl::clean_word("#hashtag") == "#hashtag");  // only a token of nothing but '#' is the marker
  const auto p = write_file("markers.tsv", "0\t1\t#\n1\t2\t(?)\n2\t3\tum.\n3\t4\t###\n4\t5\tuh\n");
  const auto words = gxl::read_tsv(p.string());
  REQUIRE(words.size() == 4);
  CHECK(words[0].text == "laughter");
  CHECK(words[1].text == "um");
  CHECK(words[1].start == 2.0);
  CHECK(words[2].text == "laughter");
  CHECK(words[3].text == "uh");
  // The frames of "(?)" (1-2 s) get no word: silence in the text stream.
  const auto a = gxl::align_words(words, 150, 30);
  CHECK(a[45] == -1);
  CHECK(a[15] == 0);
}
