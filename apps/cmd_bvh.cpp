// gesturexl bvh: inspect and convert BVH motion (info, positions, resample, roundtrip).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "apps/args.h"
#include "apps/commands.h"
#include "core/error.h"
#include "data/bvh.h"
#include "data/forward_kinematics.h"
#include "data/motion_resample.h"
#include "data/motion_target.h"
#include "data/npy.h"
#include "data/pymo_positions.h"

namespace gxl::app {

namespace {

int info(const Bvh& b, const std::string& path) {
  const auto joints = b.joint_nodes();
  std::printf("file:        %s\n", path.c_str());
  std::printf("joints:      %zu (+ %zu End Sites = %zu nodes)\n", joints.size(), b.nodes.size() - joints.size(),
              b.nodes.size());
  std::printf("channels:    %d per frame\n", b.num_channels);
  std::printf("frames:      %d\n", b.num_frames);
  std::printf("frame time:  %.9g s (%d fps, %.3f s)\n", b.frame_time, b.fps(), b.num_frames / double(b.fps()));
  std::printf("target dim:  %d (3 + 6 x %zu)\n", target_dim(int(joints.size())), joints.size());
  std::map<std::string, int> orders, layouts;
  for (int n : joints) {
    orders[b.nodes[n].rotation_order().str()]++;
    std::string l = std::to_string(b.nodes[n].channels.size());
    for (auto c : b.nodes[n].channels) l += std::string(" ") + channel_name(c);
    layouts[l]++;
  }
  std::printf("euler orders:");
  for (auto& [o, n] : orders) std::printf(" %s x%d", o.c_str(), n);
  std::printf("\nchannel layouts:\n");
  for (auto& [l, n] : layouts) std::printf("  %3d x CHANNELS %s\n", n, l.c_str());
  // Position channels replace OFFSET (docs/model-spec.md §7); show where that changes the skeleton.
  int shown = 0, mismatched = 0;
  double worst = 0;
  for (int n : joints) {
    if (!b.nodes[n].has_position()) continue;
    const Vec3 t = b.local_translation(n, 0), o = b.nodes[n].offset;
    const double d = std::max({std::fabs(t[0] - o[0]), std::fabs(t[1] - o[1]), std::fabs(t[2] - o[2])});
    worst = std::max(worst, d);
    if (d > 1e-4) {
      ++mismatched;
      if (shown++ < 10)
        std::printf("  offset-vs-channel: %-20s OFFSET (%.4f %.4f %.4f) frame-0 channels (%.4f %.4f %.4f)%s\n",
                    b.nodes[n].name.c_str(), o[0], o[1], o[2], t[0], t[1], t[2],
                    b.nodes[n].parent < 0 ? " [root]" : "");
    }
  }
  std::printf("offset-vs-channel mismatch: %d joint(s) differ by > 1e-4 (max |channel - OFFSET| %.6g)\n", mismatched,
              worst);
  // The target keeps one bone set per speaker (frame 0), so moving non-root position channels are lost.
  for (int n : joints) {
    const BvhNode& nd = b.nodes[n];
    if (nd.parent < 0) continue;
    for (size_t c = 0; c < nd.channels.size(); ++c) {
      if (!is_position(nd.channels[c])) continue;
      double lo = b.frame(0)[nd.first_channel + c], hi = lo;
      for (int t = 1; t < b.num_frames; ++t) {
        const double v = b.frame(t)[nd.first_channel + c];
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
      if (hi - lo > 1e-6)
        std::printf(
            "moving bone: %s %s ranges %.4f .. %.4f (the paper target keeps frame 0; --target moving predicts it)\n",
            nd.name.c_str(), channel_name(nd.channels[c]), lo, hi);
    }
  }
  for (const auto& w : b.warnings) std::printf("warning: %s\n", w.c_str());
  return 0;
}

std::string input_of(const Args& a, const char* sub) {
  GXL_CHECK(a.positional().size() == 2, "bvh ", sub, ": expected exactly one input FILE after '", sub, "'");
  return a.positional()[1];
}

}  // namespace

int cmd_bvh(int argc, char** argv) {
  Args a(
      "bvh",
      {{"--out", true, "output path (.npy for positions, .bvh for resample/roundtrip); never the input"},
       {"--fps", true, "resample: target frame rate (default 30)"},
       {"--layout", true, "resample/roundtrip: 'original' (default) or 'rot3' (root 6 channels, others 3 rotations)"},
       {"--pymo", false, "positions: PyMO's rule (position channels added to OFFSET), as the GENEA FGD scripts use"},
       {"--target", true,
        "roundtrip: 'paper' (default: 3 + 6J dims) or 'moving' (also every non-root position channel that moves)"}},
      argc, argv, 2);
  const std::string synopsis =
      "(info FILE | positions FILE --out P.npy | resample FILE --fps 30 --out OUT.bvh | roundtrip FILE --out OUT.bvh "
      "[--target moving])";
  if (a.help() || a.positional().empty()) {
    std::printf("%s", a.usage(synopsis,
                              "  gesturexl bvh info testdata/bvh/zeggs/067_Speech_2_x_1_0.bvh\n"
                              "  gesturexl bvh positions sample1.bvh --out sample1_pos.npy   # [T, N, 3] float32 cm\n"
                              "  gesturexl bvh resample walk120.bvh --fps 30 --out walk30.bvh\n"
                              "  gesturexl bvh roundtrip sample1.bvh --out sample1_rt.bvh     # through the 6D target")
                          .c_str());
    return a.help() ? 0 : 2;
  }
  const std::string sub = a.positional()[0];
  BvhLayout layout = BvhLayout::Original;
  const std::string ls = a.str("--layout", "original");
  GXL_CHECK(ls == "original" || ls == "rot3", "bvh: --layout must be 'original' or 'rot3', got '", ls, "'");
  if (ls == "rot3") layout = BvhLayout::RootPosRot3;

  if (sub == "info") {
    const std::string in = input_of(a, "info");
    return info(read_bvh(in), in);
  }
  if (sub == "positions") {
    const std::string in = input_of(a, "positions"), out = a.str("--out");
    check_not_same_file(out, in);
    const Bvh b = read_bvh(in);
    std::vector<float> p;
    if (a.has("--pymo")) {
      for (int t = 0; t < b.num_frames; ++t)
        for (const Vec3& v : pymo_positions_frame(b, t))
          for (double c : v) p.push_back(float(c));
    } else {
      p = fk_bvh_all(b);
    }
    write_npy(out, {b.num_frames, int64_t(b.nodes.size()), 3}, p.data());
    std::printf("wrote %s: [%d, %zu, 3] float32 cm\n", out.c_str(), b.num_frames, b.nodes.size());
    return 0;
  }
  if (sub == "resample") {
    const std::string in = input_of(a, "resample"), out = a.str("--out");
    check_not_same_file(out, in);
    const double fps = a.real("--fps", 30.0);
    const Bvh b = read_bvh(in);
    const Bvh r = resample_bvh(b, fps);
    write_bvh(out, r, layout, {in});
    std::printf("wrote %s: %d frames at %g fps (from %d at %d fps)\n", out.c_str(), r.num_frames, fps, b.num_frames,
                b.fps());
    return 0;
  }
  if (sub == "roundtrip") {
    const std::string in = input_of(a, "roundtrip"), out = a.str("--out");
    check_not_same_file(out, in);
    const Bvh b = read_bvh(in);
    TargetLayout tl;
    if (parse_target_mode(a.str("--target", "paper"), "bvh roundtrip --target") == TargetMode::Moving)
      tl.moving = moving_channels(b);
    const Bvh r = target_to_bvh(extract_target(b, tl), b, tl);
    // Report how far the 6D path moved the joints (float32 target, frame-0 bones except the moving channels).
    double worst = 0;
    for (int t = 0; t < b.num_frames; ++t) {
      const auto p0 = fk_bvh_frame(b, t), p1 = fk_bvh_frame(r, t);
      for (size_t n = 0; n < p0.size(); ++n)
        for (int k = 0; k < 3; ++k) worst = std::max(worst, std::fabs(p0[n][k] - p1[n][k]));
    }
    write_bvh(out, r, layout, {in});
    std::printf(
        "wrote %s: %d frames; target %d dims (%zu moving channels); max joint position change through the "
        "6D target %.3g cm%s\n",
        out.c_str(), r.num_frames, tl.dim(b.num_joints()), tl.moving.size(), worst,
        worst > 1e-3 && tl.moving.empty()
            ? " (non-root position channels that move are frozen at frame 0: see 'bvh info', --target moving)"
            : "");
    return 0;
  }
  fail("bvh: unknown action '", sub, "' (expected info, positions, resample or roundtrip)");
}

}  // namespace gxl::app
