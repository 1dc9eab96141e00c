#include <catch2/catch.hpp>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "data/bvh.h"
#include "data/forward_kinematics.h"
#include "data/skeleton.h"

using namespace gxl;
namespace fs = std::filesystem;

namespace {
const std::string kGenea1 = std::string(GXL_TESTDATA) + "/bvh/genea2023_skeleton/sample1.bvh";
const std::string kGenea2 = std::string(GXL_TESTDATA) + "/bvh/genea2023_skeleton/sample2.bvh";
const std::string kZeggs = std::string(GXL_TESTDATA) + "/bvh/zeggs/067_Speech_2_x_1_0.bvh";
const std::string kPymo = std::string(GXL_TESTDATA) + "/bvh/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh";

fs::path temp_dir() {
  fs::path d = fs::temp_directory_path() / ("gxl_test_bvh_" + std::to_string(getpid()));
  fs::create_directories(d);
  return d;
}

// First motion line of a file, split without the library's parser.
std::vector<double> first_frame_text(const std::string& path) {
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line) && line.rfind("Frame Time", 0) != 0) {
  }
  std::getline(f, line);
  std::istringstream is(line);
  std::vector<double> v;
  double x;
  while (is >> x) v.push_back(x);
  return v;
}

double max_pos_diff(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  REQUIRE(a.size() == b.size());
  double w = 0;
  for (size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < 3; ++k) w = std::max(w, std::fabs(a[i][k] - b[i][k]));
  return w;
}

// Message of the error parse_bvh throws on `text`, or "" if it does not throw.
std::string parse_error(const std::string& text) {
  try {
    parse_bvh(text, "bad.bvh");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

const char* kSmall =
    "HIERARCHY\n"
    "ROOT Hips\n"
    "{\n"
    "  OFFSET 0 0 0\n"
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "  JOINT Spine\n"
    "  {\n"
    "    OFFSET 0 10 0\n"
    "    CHANNELS 3 Zrotation Xrotation Yrotation\n"
    "    End Site\n"
    "    {\n"
    "      OFFSET 0 5 0\n"
    "    }\n"
    "  }\n"
    "}\n"
    "MOTION\n"
    "Frames: 2\n"
    "Frame Time: 0.0333333\n"
    "1 2 3 0 0 0 10 20 30\n"
    "4 5 6 0 0 0 -10 -20 -30\n";
}  // namespace

TEST_CASE("bvh: the three real files load with the expected structure", "[bvh]") {
  for (const auto& path : {kGenea1, kGenea2}) {
    const Bvh b = read_bvh(path);
    CHECK(b.num_joints() == 83);
    CHECK(b.nodes.size() == 110);
    CHECK(b.num_channels == 498);
    CHECK(b.fps() == 30);
    CHECK(b.warnings.empty());
    for (int n : b.joint_nodes()) CHECK(b.nodes[n].rotation_order().str() == "ZXY");
    const auto text = first_frame_text(path);
    REQUIRE(text.size() == 498);
    for (size_t c = 0; c < text.size(); ++c) CHECK(b.frame(0)[c] == text[c]);
    const Skeleton s = skeleton_from_bvh(b);
    // Spot checks against the joint list of docs/specs.md §3.3.
    CHECK(s.names[0] == "body_world");
    CHECK(s.names[7] == "b_head");
    CHECK(s.parent[7] == 6);
    CHECK(s.names[33] == "b_r_wrist");
    CHECK(s.parent[33] == 32);
    CHECK(s.names[57] == "b_l_wrist");
    CHECK(s.names[74] == "p_navel");
    CHECK(s.parent[74] == 4);
    CHECK(s.names[82] == "b_l_foot");
    CHECK(s.parent[82] == 81);
    CHECK(s.num_end_sites() == 27);
  }
  CHECK(read_bvh(kGenea1).num_frames == 759);
  CHECK(read_bvh(kGenea2).num_frames == 941);

  const Bvh z = read_bvh(kZeggs);
  CHECK(z.num_joints() == 75);
  CHECK(z.nodes.size() == 96);
  CHECK(z.num_channels == 228);
  CHECK(z.num_frames == 2065);
  CHECK(z.fps() == 30);
  CHECK(z.nodes[0].rotation_order().str() == "ZYX");
  CHECK(first_frame_text(kZeggs)[5] == z.frame(0)[5]);

  const Bvh p = read_bvh(kPymo);
  CHECK(p.num_joints() == 23);
  CHECK(p.num_channels == 72);
  CHECK(p.num_frames == 1064);
  CHECK(p.fps() == 120);
  CHECK(p.nodes[0].offset[0] == 11.2666);
  CHECK(p.nodes[0].rotation_order().str() == "XYZ");
}

TEST_CASE("bvh: grammar corners (CRLF, tabs, number forms, names, channel subsets)", "[bvh]") {
  const std::string text =
      "HIERARCHY\r\n"
      "ROOT my root:1\r\n"
      "{\r\n"
      "\tOFFSET .5 -0 +1\r\n"
      "\tCHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation\r\n"
      "\tJOINT arm {\r\n"
      "\t\tOFFSET 1e-05 2E1 3\r\n"
      "\t\tCHANNELS 4 Zrotation Xposition Yposition Zposition\r\n"
      "\t\tJOINT still\r\n"
      "\t\t{\r\n"
      "\t\t\tOFFSET 0 1 0\r\n"
      "\t\t\tCHANNELS 0\r\n"
      "\t\t\tEnd Site\r\n"
      "\t\t\t{ OFFSET 0 1 0 }\r\n"
      "\t\t}\r\n"
      "\t}\r\n"
      "}\r\n"
      "MOTION\r\n"
      "Frames:\t2\r\n"
      "Frame Time: 0.008333\r\n"
      "1 2 3 4 5 6 7 8 9 10 \r\n"
      "\t-1 -2 -3 -4 -5 -6 -7 -8 -9 -1e1\r\n"
      "\r\n";
  const Bvh b = parse_bvh(text, "corners.bvh");
  REQUIRE(b.nodes.size() == 4);
  CHECK(b.nodes[0].name == "my root:1");
  CHECK(b.nodes[1].name == "arm");
  CHECK(b.nodes[2].name == "still");
  CHECK(b.nodes[3].end_site);
  CHECK(b.nodes[3].parent == 2);
  CHECK(b.nodes[0].offset == Vec3{0.5, 0.0, 1.0});
  CHECK(b.nodes[1].offset == Vec3{1e-5, 20.0, 3.0});
  CHECK(b.num_channels == 10);
  CHECK(b.num_frames == 2);
  CHECK(b.fps() == 120);
  CHECK(b.frame(1)[9] == -10.0);
  CHECK(b.nodes[0].rotation_order().str() == "YXZ");
  // Only Z present: order Z then the absent axes; the angle triple is (z, 0, 0).
  CHECK(b.nodes[1].rotation_order().str() == "ZXY");
  CHECK(b.euler(1, 0) == Vec3{7, 0, 0});
  // Non-root position channels are the full local translation.
  CHECK(b.local_translation(1, 0) == Vec3{8, 9, 10});
  CHECK(b.local_translation(2, 0) == Vec3{0, 1, 0});
  CHECK(b.local_rotation(2, 0).isIdentity());
}

TEST_CASE("bvh: a Frames: count that disagrees with the data is a warning", "[bvh]") {
  std::string t = kSmall;
  t.replace(t.find("Frames: 2"), 9, "Frames: 5");
  const Bvh b = parse_bvh(t, "short.bvh");
  CHECK(b.num_frames == 2);
  REQUIRE(b.warnings.size() == 1);
  CHECK_THAT(b.warnings[0], Catch::Contains("Frames: says 5") && Catch::Contains("short.bvh:17"));
  CHECK(parse_bvh(kSmall).warnings.empty());
}

TEST_CASE("bvh: malformed files give one clear error with the line number", "[bvh]") {
  const std::string good = kSmall;
  auto cut = [&](const std::string& marker) { return good.substr(0, good.find(marker)); };
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    REQUIRE(t.find(from) != std::string::npos);
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  struct Case {
    const char* what;
    std::string text;
    const char* expect;
  };
  const Case cases[] = {
      {"truncated hierarchy", cut("    End Site"), "bad.bvh:10: unexpected end of file inside 'Spine'"},
      {"missing brace", replace("  }\n}\nMOTION", "  }\nMOTION"),
       "bad.bvh:15: found MOTION inside 'Hips' (missing '}')"},
      {"wrong channel count", replace("CHANNELS 3 Zrotation", "CHANNELS 4 Zrotation"),
       "bad.bvh:10: joint 'Spine' declares CHANNELS 4 but token 4 is 'End'"},
      {"channel count too big", replace("CHANNELS 3 Zrotation", "CHANNELS 9 Zrotation"), "bad.bvh:9: CHANNELS count"},
      {"frame with too few values", replace("4 5 6 0 0 0 -10 -20 -30", "4 5 6 0 0 0 -10 -20"),
       "bad.bvh:20: frame 2 has 8 values, the hierarchy declares 9"},
      {"frame with too many values", replace("1 2 3 0 0 0 10 20 30", "1 2 3 0 0 0 10 20 30 40"),
       "bad.bvh:19: frame 1 has more than the 9 values"},
      {"non-numeric value", replace("4 5 6 0 0 0", "4 5 abc 0 0 0"), "bad.bvh:20: frame 2: value 3 is 'abc'"},
      {"nan value", replace("4 5 6 0 0 0", "4 5 nan 0 0 0"), "bad.bvh:20: frame 2: value 3 is 'nan'"},
      {"empty motion", cut("1 2 3 0 0 0"), "bad.bvh:17: no motion frames"},
      {"missing frame time", replace("Frame Time: 0.0333333\n", ""), "bad.bvh:18: expected 'Frame Time:'"},
      {"zero frame time", replace("Frame Time: 0.0333333", "Frame Time: 0"), "bad.bvh:18: Frame Time must be positive"},
      {"garbled offset", replace("OFFSET 0 10 0", "OFFSET 0 1x0 0"),
       "bad.bvh:8: expected a number for OFFSET, got '1x0'"},
      {"unknown keyword", replace("JOINT Spine", "JIONT Spine"),
       "bad.bvh:6: expected JOINT, End Site or '}' in 'Hips', got 'JIONT'"},
      {"no HIERARCHY", replace("HIERARCHY", "HIERARCHIE"), "bad.bvh:1: expected HIERARCHY"},
      {"empty file", "", "bad.bvh:1: expected HIERARCHY at the start, got end of file"},
      {"repeated channel", replace("Zrotation Xrotation Yrotation\n    End", "Zrotation Zrotation Yrotation\n    End"),
       "bad.bvh:9: channel Zrotation repeated"},
      {"bad frame count", replace("Frames: 2", "Frames: two"),
       "bad.bvh:17: expected a non-negative integer frame count"},
  };
  for (const auto& c : cases) {
    INFO(c.what);
    const std::string msg = parse_error(c.text);
    CHECK_THAT(msg, Catch::StartsWith(c.expect));
  }
  CHECK_THROWS_WITH(read_bvh("/nonexistent/x.bvh"), Catch::Contains("/nonexistent/x.bvh: cannot open"));
}

TEST_CASE("bvh: writer round trip keeps joint positions within 1e-3 cm", "[bvh]") {
  const fs::path dir = temp_dir();
  for (const auto& path : {kGenea1, kZeggs, kPymo}) {
    INFO(path);
    const Bvh in = read_bvh(path);
    const Skeleton skel = skeleton_from_bvh(in);
    const std::string out = (dir / "rt.bvh").string(), out3 = (dir / "rt3.bvh").string();
    write_bvh(out, in, BvhLayout::Original, {path});
    write_bvh(out3, in, BvhLayout::RootPosRot3, {path});
    CHECK_FALSE(fs::exists(out + ".tmp"));
    const Bvh back = read_bvh(out), back3 = read_bvh(out3);
    REQUIRE(back.num_frames == in.num_frames);
    REQUIRE(back.nodes.size() == in.nodes.size());
    CHECK(back.num_channels == in.num_channels);
    CHECK(back.fps() == in.fps());
    CHECK(back3.num_channels == 6 + 3 * (in.num_joints() - 1));
    double worst = 0, worst3 = 0;
    for (int t = 0; t < in.num_frames; ++t) {
      worst = std::max(worst, max_pos_diff(fk_bvh_frame(in, t), fk_bvh_frame(back, t)));
      // The 3-rotation layout freezes non-root bones at frame 0, like the skeleton path.
      worst3 = std::max(worst3, max_pos_diff(fk_euler_frame(skel, in, t), fk_bvh_frame(back3, t)));
    }
    CHECK(worst < 1e-3);
    CHECK(worst3 < 1e-3);
  }
  fs::remove_all(dir);
}

TEST_CASE("bvh: writer output has the standard layout", "[bvh]") {
  const Bvh b = parse_bvh(kSmall);
  const std::string s = format_bvh(b);
  CHECK(s.rfind("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0.000000 0.000000 0.000000\n\tCHANNELS 6 Xposition", 0) == 0);
  CHECK_THAT(
      s,
      Catch::Contains(
          "\tJOINT Spine\n\t{\n\t\tOFFSET 0.000000 10.000000 0.000000\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
          "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0.000000 5.000000 0.000000\n\t\t}\n\t}\n}\n"
          "MOTION\nFrames: 2\nFrame Time: 0.0333333\n"));
  CHECK_THAT(
      s, Catch::EndsWith("4.000000 5.000000 6.000000 0.000000 0.000000 0.000000 -10.000000 -20.000000 -30.000000\n"));

  const Bvh g = read_bvh(kGenea1);
  const std::string s3 = format_bvh(convert_layout(g, BvhLayout::RootPosRot3));
  auto count = [](const std::string& hay, const std::string& needle) {
    size_t n = 0;
    for (size_t p = hay.find(needle); p != std::string::npos; p = hay.find(needle, p + 1)) ++n;
    return n;
  };
  CHECK(count(s3, "JOINT ") == 82);
  CHECK(count(s3, "End Site") == 27);
  CHECK(count(s3, "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n") == 1);
  CHECK(count(s3, "CHANNELS 3 Zrotation Xrotation Yrotation\n") == 82);
  CHECK(count(s3, "{") == count(s3, "}"));
}

TEST_CASE("bvh: outputs never overwrite the input", "[bvh]") {
  const fs::path dir = temp_dir();
  const std::string in = (dir / "in.bvh").string();
  write_bvh(in, parse_bvh(kSmall));
  const auto size = fs::file_size(in);
  const std::string alias = (dir / "." / "in.bvh").string();
  CHECK_THROWS_WITH(write_bvh(alias, parse_bvh(kSmall), BvhLayout::RootPosRot3, {in}),
                    Catch::Contains("refusing to overwrite"));
  CHECK_THROWS_AS(check_not_same_file(in, alias), Error);
  CHECK_NOTHROW(check_not_same_file((dir / "out.bvh").string(), in));
  CHECK(fs::file_size(in) == size);
  fs::remove_all(dir);
}
