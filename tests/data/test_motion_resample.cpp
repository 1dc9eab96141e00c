#include <catch2/catch.hpp>

#include <cmath>

#include "core/error.h"
#include "data/bvh.h"
#include "data/forward_kinematics.h"
#include "data/motion_resample.h"

using namespace gxl;

namespace {
const std::string kPymo = std::string(GXL_TESTDATA) + "/bvh/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh";

double max_pos_diff(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double w = 0;
  for (size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < 3; ++k) w = std::max(w, std::fabs(a[i][k] - b[i][k]));
  return w;
}

// One root joint with 6 channels at 60 fps, given per-frame root X and Euler (Z, X, Y).
Bvh one_joint(const std::vector<std::array<double, 4>>& frames) {
  std::string s =
      "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      "End Site\n{\nOFFSET 0 10 0\n}\n}\nMOTION\nFrames: " +
      std::to_string(frames.size()) + "\nFrame Time: 0.0166667\n";
  for (const auto& f : frames)
    s += std::to_string(f[0]) + " 0 0 " + std::to_string(f[1]) + " " + std::to_string(f[2]) + " " +
         std::to_string(f[3]) + "\n";
  return parse_bvh(s, "synthetic.bvh");
}
}  // namespace

TEST_CASE("resample: 120 fps PyMO walk to 30 fps keeps every 4th frame exactly", "[motion]") {
  const Bvh in = read_bvh(kPymo);
  REQUIRE(in.fps() == 120);
  const Bvh out = resample_bvh(in, 30);
  CHECK(out.fps() == 30);
  CHECK(out.frame_time == Approx(1.0 / 30));
  CHECK(out.num_frames == (in.num_frames - 1) / 4 + 1);  // 266: the last output frame is input frame 1060
  CHECK(out.num_channels == in.num_channels);
  for (int i = 0; i < out.num_frames; ++i)
    for (int c = 0; c < in.num_channels; ++c) REQUIRE(out.frame(i)[c] == in.frame(4 * i)[c]);
}

TEST_CASE("resample: in-between frames interpolate rotations on the sphere", "[motion]") {
  // 60 -> 40 fps: output frame 1 sits halfway between input frames 1 and 2.
  const Bvh in = one_joint({{0, 0, 0, 0}, {2, 10, 0, 0}, {4, 90, 0, 0}, {6, 0, 0, 0}});
  const Bvh out = resample_bvh(in, 40);
  REQUIRE(out.num_frames == 3);  // times 0, 1/40, 2/40 (input spans 3/60)
  CHECK(out.frame(1)[0] == Approx(3.0));
  CHECK(out.frame(1)[3] == Approx(50.0));               // single-axis slerp = angle midpoint
  CHECK(out.frame(2)[3] == Approx(0.0).margin(1e-12));  // t = 2/40 = 3/60: input frame 3 copied
  CHECK(out.frame(2)[0] == Approx(6.0));
}

TEST_CASE("resample: slerp takes the short way across +-180 and matches matrices", "[motion]") {
  const Bvh in = one_joint({{0, 170, 20, 5}, {0, -170, 20, 5}});
  const Bvh out = resample_bvh(in, 120);  // 60 -> 120: frame 1 is the midpoint
  REQUIRE(out.num_frames == 3);
  const Mat3 m = out.local_rotation(0, 1);
  const Eigen::Quaterniond qa(in.local_rotation(0, 0)), qb(in.local_rotation(0, 1));
  const Mat3 want = qa.slerp(0.5, qb).toRotationMatrix();
  CHECK((m - want).cwiseAbs().maxCoeff() < 1e-6);
  // Short way: the Z angle lands near 180, not near 0; unwrapped towards the input angles.
  CHECK(std::fabs(std::fabs(out.frame(1)[3]) - 180) < 1.0);
}

TEST_CASE("resample: a non-integer ratio stays close to the linearly blended poses", "[motion]") {
  const Bvh in = read_bvh(kPymo);
  const Bvh out = resample_bvh(in, 50);  // 2.4 input frames per output frame
  CHECK(out.num_frames == int(std::floor(1063 / 2.4)) + 1);
  double worst = 0;
  for (int i = 1; i < out.num_frames; i += 5) {
    const double u = i * 2.4;
    const int k = int(std::floor(u + 1e-9));
    const double w = u - k;
    auto a = fk_bvh_frame(in, k), b = fk_bvh_frame(in, std::min(k + 1, in.num_frames - 1)), p = fk_bvh_frame(out, i);
    for (size_t n = 0; n < a.size(); ++n)
      for (int c = 0; c < 3; ++c) a[n][c] = (1 - w) * a[n][c] + w * b[n][c];
    worst = std::max(worst, max_pos_diff(a, p));
  }
  CHECK(worst < 0.5);  // cm; neighbouring frames are 8 ms apart
  CHECK(worst > 0.0);
  CHECK_THROWS_AS(resample_bvh(in, 0), Error);
  CHECK_THROWS_AS(resample_bvh(in, -30), Error);
}
