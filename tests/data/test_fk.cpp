#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <random>

#include "core/error.h"
#include "data/bvh.h"
#include "data/forward_kinematics.h"
#include "data/motion_target.h"
#include "data/skeleton.h"

using namespace gxl;
namespace fs = std::filesystem;

namespace {
const std::string kGenea1 = std::string(GXL_TESTDATA) + "/bvh/genea2023_skeleton/sample1.bvh";
const std::string kZeggs = std::string(GXL_TESTDATA) + "/bvh/zeggs/067_Speech_2_x_1_0.bvh";
const std::string kPymo = std::string(GXL_TESTDATA) + "/bvh/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh";

double max_pos_diff(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  REQUIRE(a.size() == b.size());
  double w = 0;
  for (size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < 3; ++k) w = std::max(w, std::fabs(a[i][k] - b[i][k]));
  return w;
}
}  // namespace

TEST_CASE("fk: a hand-computed chain", "[fk]") {
  // Root at (1,2,3) turned 90 degrees about Z; child bone (0,10,0); End Site (0,5,0) under a child
  // turned 90 degrees about X. Rz(90) maps y to -x; Rz Rx maps y to Rz z = z.
  const Bvh b = parse_bvh(
      "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      "JOINT c\n{\nOFFSET 0 10 0\nCHANNELS 3 Zrotation Xrotation Yrotation\nEnd Site\n{\nOFFSET 0 5 0\n}\n}\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.0333333\n1 2 3 90 0 0 0 90 0\n");
  const auto p = fk_bvh_frame(b, 0);
  REQUIRE(p.size() == 3);
  CHECK(max_pos_diff(p, {{1, 2, 3}, {-9, 2, 3}, {-9, 2, 8}}) < 1e-12);
  const Skeleton s = skeleton_from_bvh(b);
  const MotionTarget y = extract_target(b);
  CHECK(max_pos_diff(fk_target_frame(s, y.row(0)), p) < 1e-5);
  CHECK(max_pos_diff(fk_euler_frame(s, b, 0), p) < 1e-12);
}

TEST_CASE("fk: target path equals FK on the raw Euler channels to 1e-4 cm on the real files", "[fk]") {
  for (const auto& path : {kGenea1, kZeggs, kPymo}) {
    INFO(path);
    const Bvh b = read_bvh(path);
    const Skeleton s = skeleton_from_bvh(b);
    const MotionTarget y = extract_target(b);
    const bool moving_bones = path == kGenea1;  // GENEA b_root's Yposition channel changes over time
    double worst = 0, worst_raw = 0;
    for (int t = 0; t < b.num_frames; ++t) {
      const auto pt = fk_target_frame(s, y.row(t));
      worst = std::max(worst, max_pos_diff(pt, fk_euler_frame(s, b, t)));
      if (!moving_bones) worst_raw = std::max(worst_raw, max_pos_diff(pt, fk_bvh_frame(b, t)));
    }
    CHECK(worst < 1e-4);
    CHECK(worst_raw < 1e-4);
    // Frame 0 is where the skeleton was taken, so even GENEA agrees with the raw channels there.
    CHECK(max_pos_diff(fk_target_frame(s, y.row(0)), fk_bvh_frame(b, 0)) < 1e-4);
  }
}

TEST_CASE("fk: fk_bvh_all is [T, N, 3] in file order", "[fk]") {
  const Bvh b = read_bvh(kPymo);
  const auto all = fk_bvh_all(b);
  REQUIRE(all.size() == size_t(b.num_frames) * b.nodes.size() * 3);
  const auto p = fk_bvh_frame(b, 100);
  const size_t N = b.nodes.size();
  for (size_t n = 0; n < N; ++n)
    for (int k = 0; k < 3; ++k) CHECK(all[(100 * N + n) * 3 + k] == Approx(p[n][k]).margin(1e-4));
}

TEST_CASE("motion target: layout [root | 6D per joint] from the channels", "[motion]") {
  const Bvh b = read_bvh(kGenea1);
  const MotionTarget y = extract_target(b);
  CHECK(y.dim == 501);
  CHECK(y.frames == 759);
  const auto joints = b.joint_nodes();
  for (int t : {0, 400, 758}) {
    const double* f = b.frame(t);
    for (int a = 0; a < 3; ++a) CHECK(y.row(t)[a] == float(f[a]));  // body_world X/Y/Z position
    for (int j : {0, 7, 33, 82}) {
      const int c = b.nodes[joints[j]].first_channel + 3;  // Z X Y rotation channels
      const auto d6 = euler_to_6d({f[c], f[c + 1], f[c + 2]}, parse_euler_order("ZXY"));
      for (int k = 0; k < 6; ++k) CHECK(y.row(t)[3 + 6 * j + k] == Approx(d6[k]).margin(1e-7));
    }
  }
}

TEST_CASE("motion target: back to BVH reproduces the pose, also from arbitrary network output", "[motion]") {
  for (const auto& path : {kGenea1, kZeggs, kPymo}) {
    INFO(path);
    const Bvh b = read_bvh(path);
    const Skeleton s = skeleton_from_bvh(b);
    const MotionTarget y = extract_target(b);
    const Bvh r = target_to_bvh(y, b);
    REQUIRE(r.num_frames == b.num_frames);
    CHECK(r.num_channels == b.num_channels);
    CHECK(r.frame_time == b.frame_time);
    double worst = 0;
    for (int t = 0; t < b.num_frames; t += 7)
      worst = std::max(worst, max_pos_diff(fk_bvh_frame(r, t), fk_euler_frame(s, b, t)));
    CHECK(worst < 1e-3);

    // Noise makes every 6D block non-orthonormal; decoding must still match the target FK.
    MotionTarget noisy = y;
    noisy.frames = 20;
    noisy.data.resize(size_t(20) * y.dim);
    std::mt19937 rng(7);
    std::normal_distribution<float> g(0, 0.3f);
    for (auto& v : noisy.data) v += g(rng);
    const Bvh rn = target_to_bvh(noisy, b);
    double worst_n = 0;
    for (int t = 0; t < 20; ++t) {
      for (int c = 0; c < rn.num_channels; ++c) REQUIRE(std::isfinite(rn.frame(t)[c]));
      worst_n = std::max(worst_n, max_pos_diff(fk_bvh_frame(rn, t), fk_target_frame(s, noisy.row(t))));
    }
    CHECK(worst_n < 1e-3);
  }
}

TEST_CASE("motion target: mismatched dims are errors", "[motion]") {
  const Bvh b = read_bvh(kPymo);
  MotionTarget y = extract_target(b);
  y.dim -= 6;
  CHECK_THROWS_WITH(target_to_bvh(y, b), Catch::Contains("skeleton has 23 joints"));
}

TEST_CASE("skeleton: JSON round trip is exact and bad JSON is an error", "[motion]") {
  const Skeleton s = skeleton_from_bvh(read_bvh(kZeggs));
  CHECK(s.num_joints() == 75);
  CHECK(s.num_end_sites() == 21);
  const nlohmann::json j = skeleton_to_json(s);
  const Skeleton r = skeleton_from_json(nlohmann::json::parse(j.dump()));
  CHECK(r.names == s.names);
  CHECK(r.parent == s.parent);
  CHECK(r.local_translation == s.local_translation);
  CHECK(r.end_site_names == s.end_site_names);
  CHECK(r.end_site_parent == s.end_site_parent);
  CHECK(r.end_site_offset == s.end_site_offset);
  CHECK(r.node_order == s.node_order);

  nlohmann::json missing = j;
  missing.erase("parent");
  CHECK_THROWS_WITH(skeleton_from_json(missing), Catch::Contains("missing field 'parent'"));
  nlohmann::json wrong = j;
  wrong["parent"][3] = 10;
  CHECK_THROWS_WITH(skeleton_from_json(wrong), Catch::Contains("joint 3"));
  nlohmann::json typed = j;
  typed["local_translation"] = "x";
  CHECK_THROWS_WITH(skeleton_from_json(typed), Catch::Contains("'local_translation' has the wrong type"));
}

TEST_CASE("fk: the moving target keeps the GENEA hip height through a written round trip; paper mode drops it",
          "[fk][target]") {
  for (const char* name : {"sample1", "sample2"}) {
    INFO(name);
    const std::string path = std::string(GXL_TESTDATA) + "/bvh/genea2023_skeleton/" + name + ".bvh";
    const Bvh b = read_bvh(path);
    TargetLayout moving;
    moving.moving = moving_channels(b);
    // GENEA 2023: only b_root's Yposition moves (79-91 cm in these samples).
    REQUIRE(moving.moving.size() == 1);
    const int root_child = 1;
    CHECK(b.nodes[size_t(b.joint_nodes()[root_child])].name == "b_root");
    CHECK(moving.moving[0] == TargetChannel{root_child, 1});
    const MotionTarget ym = extract_target(b, moving), yp = extract_target(b);
    CHECK(yp.dim == 501);
    CHECK(ym.dim == 502);
    for (int t = 0; t < b.num_frames; t += 97)
      for (int d = 0; d < 501; ++d) REQUIRE(ym.row(t)[d] == yp.row(t)[d]);  // the paper dims are untouched
    const fs::path out = fs::temp_directory_path() / (std::string("gxl_test_moving_") + name + ".bvh");
    write_bvh(out.string(), target_to_bvh(ym, b, moving));
    const Bvh rm = read_bvh(out.string());
    const Bvh rp = target_to_bvh(yp, b);
    double worst_m = 0, worst_p = 0, hip = 0;
    for (int t = 0; t < b.num_frames; ++t) {
      const auto p0 = fk_bvh_frame(b, t);
      worst_m = std::max(worst_m, max_pos_diff(p0, fk_bvh_frame(rm, t)));
      worst_p = std::max(worst_p, max_pos_diff(p0, fk_bvh_frame(rp, t)));
      hip = std::max(hip, std::fabs(rm.local_translation(b.joint_nodes()[1], t)[1] -
                                    b.local_translation(b.joint_nodes()[1], t)[1]));
    }
    CHECK(worst_m < 1e-3);  // every joint, every frame, after the 6-decimal writer
    CHECK(hip < 1e-3);
    CHECK(worst_p > 1.0);  // the paper target freezes the hip height at frame 0
    fs::remove(out);
    // The layout must match the target.
    CHECK_THROWS_AS(target_to_bvh(yp, b, moving), Error);
    // JSON names round trip against the skeleton's joints.
    const Skeleton s = skeleton_from_bvh(b);
    const auto j = target_channels_to_json(moving.moving, s.names);
    CHECK(j.dump() == R"([["b_root","Y"]])");
    CHECK(target_channels_from_json(j, s.names, "test") == moving.moving);
    CHECK_THROWS_WITH(target_channels_from_json(nlohmann::json::parse(R"([["b_nose","Y"]])"), s.names, "here"),
                      Catch::Contains("here") && Catch::Contains("b_nose"));
  }
  CHECK(parse_target_mode("moving", "x") == TargetMode::Moving);
  CHECK_THROWS_WITH(parse_target_mode("both", "config.json"),
                    Catch::Contains("config.json") && Catch::Contains("both"));
}
