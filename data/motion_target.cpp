#include "data/motion_target.h"

#include "core/error.h"

namespace gxl {

MotionTarget extract_target(const Bvh& bvh) {
  const std::vector<int> joints = bvh.joint_nodes();
  MotionTarget m;
  m.frames = bvh.num_frames;
  m.dim = target_dim(int(joints.size()));
  m.data.resize(size_t(m.frames) * m.dim);
  for (int t = 0; t < m.frames; ++t) {
    float* y = m.row(t);
    const Vec3 root = bvh.local_translation(joints[0], t);
    for (int a = 0; a < 3; ++a) y[a] = float(root[a]);
    for (size_t j = 0; j < joints.size(); ++j) {
      const auto d6 = matrix_to_6d(bvh.local_rotation(joints[j], t));
      for (int k = 0; k < 6; ++k) y[3 + 6 * j + k] = float(d6[k]);
    }
  }
  return m;
}

Bvh target_to_bvh(const MotionTarget& target, const Bvh& tpl) {
  const std::vector<int> joints = tpl.joint_nodes();
  GXL_CHECK(target.dim == target_dim(int(joints.size())), "target_to_bvh: target has ", target.dim,
            " dims per frame, the template skeleton has ", joints.size(), " joints (expects ",
            target_dim(int(joints.size())), ")");
  GXL_CHECK(target.frames > 0 && target.data.size() == size_t(target.frames) * target.dim,
            "target_to_bvh: target holds ", target.data.size(), " values for ", target.frames, " frames of ",
            target.dim);
  GXL_CHECK(tpl.num_frames > 0, "target_to_bvh: the template has no frames (needed for its skeleton)");
  Bvh out;
  out.nodes = tpl.nodes;
  out.frame_time = tpl.frame_time;
  out.num_channels = tpl.num_channels;
  out.num_frames = target.frames;
  out.motion.resize(size_t(out.num_frames) * out.num_channels);
  for (int t = 0; t < out.num_frames; ++t) {
    const float* y = target.row(t);
    double* f = out.frame(t);
    for (size_t j = 0; j < joints.size(); ++j) {
      const BvhNode& nd = out.nodes[joints[j]];
      const Vec3 tr = j == 0 ? Vec3{y[0], y[1], y[2]} : tpl.local_translation(joints[j], 0);
      const Vec3 e = matrix_to_euler(sixd_to_matrix(y + 3 + 6 * j), nd.rotation_order());
      int r = 0;
      for (size_t c = 0; c < nd.channels.size(); ++c) {
        const BvhChannel ch = nd.channels[c];
        f[nd.first_channel + c] = is_position(ch) ? tr[channel_axis(ch)] : e[r++];
      }
    }
  }
  return out;
}

}  // namespace gxl
