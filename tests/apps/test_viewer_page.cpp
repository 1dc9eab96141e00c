// The viewer page's C++ side: the BVH rewrite for three.js's BVHLoader and the figure heading (the page itself is
// tested in headless chromium by tests/browser/viewer_test.mjs).
#include <catch2/catch.hpp>
#include <cmath>
#include <string>

#include "apps/viewer_page.h"
#include "data/bvh.h"

using namespace gxl;
using namespace gxl::app;

namespace {
Bvh hips(double yaw_deg) {
  const std::string text =
      "HIERARCHY\nROOT Hips\n{\n OFFSET 1 2 3\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation "
      "Xrotation\n JOINT LeftUpLeg\n {\n  OFFSET 10 0 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n  End Site\n  "
      "{\n   OFFSET 0 -40 0\n  }\n }\n JOINT RightUpLeg\n {\n  OFFSET -10 5 0\n  CHANNELS 4 Yposition Zrotation "
      "Yrotation Xrotation\n  End Site\n  {\n   OFFSET 0 -40 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: "
      "0.0333333\n50 90 -20 0 " +
      std::to_string(yaw_deg) + " 0 0 0 0 3 0 0 0\n";
  return parse_bvh(text, "hips.bvh");
}
}  // namespace

TEST_CASE("view: the heading from left/right joints turns the figure to face +Z", "[view]") {
  for (double deg : {0.0, 90.0, 30.0, -120.0, 179.0}) {
    INFO(deg);
    const double y = facing_yaw(hips(deg));
    const double want = -deg * M_PI / 180.0;
    CHECK(std::remainder(y - want, 2 * M_PI) == Approx(0).margin(1e-9));
  }
}

TEST_CASE("view: embedded BVH zero the OFFSET axes that have position channels, and only those", "[view]") {
  const Bvh b = hips(0);
  const Bvh t = parse_bvh(bvh_for_three(b), "three.bvh");
  REQUIRE(t.nodes.size() == b.nodes.size());
  CHECK(t.nodes[0].offset == Vec3{0, 0, 0});    // Hips: three position channels
  CHECK(t.nodes[1].offset == Vec3{10, 0, 0});   // LeftUpLeg: rotations only, OFFSET kept
  CHECK(t.nodes[3].offset == Vec3{-10, 0, 0});  // RightUpLeg: Yposition only (OFFSET y was 5)
  CHECK(t.motion == b.motion);
  // The loader's rule (OFFSET + channel) on the rewritten file gives data/bvh.h's rule (channel replaces OFFSET).
  for (size_t n = 0; n < b.nodes.size(); ++n)
    for (int k = 0; k < 3; ++k) {
      double loader = t.nodes[n].offset[k];
      for (size_t c = 0; c < t.nodes[n].channels.size(); ++c)
        if (is_position(t.nodes[n].channels[c]) && channel_axis(t.nodes[n].channels[c]) == k)
          loader += t.frame(0)[t.nodes[n].first_channel + int(c)];
      CHECK(loader == Approx(b.local_translation(int(n), 0)[k]));
    }
}
