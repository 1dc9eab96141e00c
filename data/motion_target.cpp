#include "data/motion_target.h"

#include <algorithm>

#include "core/error.h"

namespace gxl {

TargetMode parse_target_mode(const std::string& s, const std::string& where) {
  if (s == "paper") return TargetMode::Paper;
  if (s == "moving") return TargetMode::Moving;
  fail(where, ": target must be 'paper' or 'moving', got '", s, "'");
}

const char* target_mode_name(TargetMode m) { return m == TargetMode::Moving ? "moving" : "paper"; }

std::vector<TargetChannel> moving_channels(const Bvh& bvh) {
  const std::vector<int> joints = bvh.joint_nodes();
  std::vector<TargetChannel> out;
  for (size_t j = 1; j < joints.size(); ++j) {
    const BvhNode& nd = bvh.nodes[size_t(joints[j])];
    for (int axis = 0; axis < 3; ++axis)
      for (size_t c = 0; c < nd.channels.size(); ++c) {
        if (!is_position(nd.channels[c]) || channel_axis(nd.channels[c]) != axis || bvh.num_frames == 0) continue;
        double lo = bvh.frame(0)[nd.first_channel + c], hi = lo;
        for (int t = 1; t < bvh.num_frames; ++t) {
          const double v = bvh.frame(t)[nd.first_channel + c];
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
        if (hi - lo > 1e-6) out.push_back({int(j), axis});
      }
  }
  return out;
}

std::vector<TargetChannel> merge_channels(const std::vector<TargetChannel>& a, const std::vector<TargetChannel>& b) {
  std::vector<TargetChannel> out;
  std::set_union(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(out));
  return out;
}

nlohmann::json target_channels_to_json(const std::vector<TargetChannel>& c,
                                       const std::vector<std::string>& joint_names) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& ch : c) j.push_back({joint_names.at(size_t(ch.joint)), std::string(1, char('X' + ch.axis))});
  return j;
}

std::vector<TargetChannel> target_channels_from_json(const nlohmann::json& j,
                                                     const std::vector<std::string>& joint_names,
                                                     const std::string& where) {
  GXL_CHECK(j.is_array(), where, ": moving channels must be an array of [joint, axis]");
  std::vector<TargetChannel> out;
  for (const auto& e : j) {
    GXL_CHECK(e.is_array() && e.size() == 2 && e[0].is_string() && e[1].is_string(), where, ": moving channel entry ",
              e.dump(), " is not [joint name, \"X\"|\"Y\"|\"Z\"]");
    const std::string name = e[0].get<std::string>(), ax = e[1].get<std::string>();
    auto it = std::find(joint_names.begin(), joint_names.end(), name);
    GXL_CHECK(it != joint_names.end() && it != joint_names.begin(), where, ": moving channel joint '", name,
              "' is not a non-root joint of the skeleton");
    GXL_CHECK(ax == "X" || ax == "Y" || ax == "Z", where, ": moving channel axis '", ax, "' of '", name,
              "' is not X, Y or Z");
    out.push_back({int(it - joint_names.begin()), ax[0] - 'X'});
  }
  std::sort(out.begin(), out.end());
  GXL_CHECK(std::adjacent_find(out.begin(), out.end()) == out.end(), where, ": a moving channel is listed twice");
  return out;
}

MotionTarget extract_target(const Bvh& bvh, const TargetLayout& layout) {
  const std::vector<int> joints = bvh.joint_nodes();
  const int J = int(joints.size());
  for (const auto& ch : layout.moving)
    GXL_CHECK(ch.joint > 0 && ch.joint < J && ch.axis >= 0 && ch.axis < 3, "extract_target: moving channel (joint ",
              ch.joint, ", axis ", ch.axis, ") outside the skeleton's ", J, " joints");
  MotionTarget m;
  m.frames = bvh.num_frames;
  m.dim = layout.dim(J);
  m.data.resize(size_t(m.frames) * m.dim);
  for (int t = 0; t < m.frames; ++t) {
    float* y = m.row(t);
    const Vec3 root = bvh.local_translation(joints[0], t);
    for (int a = 0; a < 3; ++a) y[a] = float(root[a]);
    for (size_t j = 0; j < joints.size(); ++j) {
      const auto d6 = matrix_to_6d(bvh.local_rotation(joints[j], t));
      for (int k = 0; k < 6; ++k) y[3 + 6 * j + k] = float(d6[k]);
    }
    for (size_t k = 0; k < layout.moving.size(); ++k) {
      const TargetChannel& ch = layout.moving[k];
      y[target_dim(J) + int(k)] = float(bvh.local_translation(joints[size_t(ch.joint)], t)[ch.axis]);
    }
  }
  return m;
}

Bvh target_to_bvh(const MotionTarget& target, const Bvh& tpl, const TargetLayout& layout) {
  const std::vector<int> joints = tpl.joint_nodes();
  const int J = int(joints.size());
  GXL_CHECK(target.dim == layout.dim(J), "target_to_bvh: target has ", target.dim,
            " dims per frame, the template skeleton has ", joints.size(), " joints and the layout ",
            layout.moving.size(), " moving channels (expects ", layout.dim(J), ")");
  GXL_CHECK(target.frames > 0 && target.data.size() == size_t(target.frames) * target.dim,
            "target_to_bvh: target holds ", target.data.size(), " values for ", target.frames, " frames of ",
            target.dim);
  GXL_CHECK(tpl.num_frames > 0, "target_to_bvh: the template has no frames (needed for its skeleton)");
  for (const auto& ch : layout.moving)
    GXL_CHECK(ch.joint > 0 && ch.joint < J && ch.axis >= 0 && ch.axis < 3, "target_to_bvh: moving channel (joint ",
              ch.joint, ", axis ", ch.axis, ") outside the template's ", J, " joints");
  GXL_CHECK(std::is_sorted(layout.moving.begin(), layout.moving.end()),
            "target_to_bvh: moving channels must be sorted by joint, then axis");
  Bvh out;
  out.nodes = tpl.nodes;
  out.frame_time = tpl.frame_time;
  out.num_channels = tpl.num_channels;
  out.num_frames = target.frames;
  out.motion.resize(size_t(out.num_frames) * out.num_channels);
  for (int t = 0; t < out.num_frames; ++t) {
    const float* y = target.row(t);
    double* f = out.frame(t);
    size_t k = 0;  // next moving channel (sorted by joint)
    for (size_t j = 0; j < joints.size(); ++j) {
      const BvhNode& nd = out.nodes[joints[j]];
      Vec3 tr = j == 0 ? Vec3{y[0], y[1], y[2]} : tpl.local_translation(joints[j], 0);
      for (; k < layout.moving.size() && layout.moving[k].joint == int(j); ++k)
        tr[layout.moving[k].axis] = y[target_dim(J) + int(k)];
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
