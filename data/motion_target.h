// Network target (docs/model-spec.md §6): per frame [root translation (3, cm) | 6D of each of the J joints |
// K moving translation channels (cm)], P = 3 + 6J + K, joints in BVH file order, 6D = first two columns of
// the local rotation matrix.
// Target modes ("target" in prepare and the model config):
// - "paper" (default): K = 0, exactly the paper's target. Non-root position channels are frozen at frame 0.
// - "moving": every non-root position channel that moves in the training data is a predicted dim as well,
//   in joint file order then X, Y, Z (GENEA 2023: b_root Yposition, the hip height; P = 502).
// Contract: extract_target(bvh, layout) reads the root's local translation (position channels, else
// OFFSET), every joint's Euler channels and the layout's translation channels. target_to_bvh decodes each
// 6D through Gram-Schmidt (any 6 numbers become a valid rotation), writes Euler angles in each joint's own
// order into the template's channel layout; the layout's channels take their predicted values, the other
// non-root position channels the template's frame-0 values (the fixed skeleton); frame time comes from the
// template.
#pragma once
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/bvh.h"

namespace gxl {

struct MotionTarget {
  int frames = 0;
  int dim = 0;              // 3 + 6J + K
  std::vector<float> data;  // [frames, dim], row-major
  const float* row(int t) const { return data.data() + size_t(t) * dim; }
  float* row(int t) { return data.data() + size_t(t) * dim; }
};

inline int target_dim(int joints) { return 3 + 6 * joints; }

enum class TargetMode { Paper, Moving };
// "paper" or "moving"; anything else is an error naming `where`.
TargetMode parse_target_mode(const std::string& s, const std::string& where);
const char* target_mode_name(TargetMode m);

// One predicted translation channel: joint index (into joint_nodes(), never the root) and axis 0..2.
struct TargetChannel {
  int joint = 0, axis = 0;
  bool operator==(const TargetChannel& o) const { return joint == o.joint && axis == o.axis; }
  bool operator<(const TargetChannel& o) const { return joint != o.joint ? joint < o.joint : axis < o.axis; }
};

struct TargetLayout {
  std::vector<TargetChannel> moving;  // sorted; empty in paper mode
  int dim(int joints) const { return target_dim(joints) + int(moving.size()); }
};

// Non-root position channels of `bvh` whose value varies over the frames (range > 1e-6 cm), sorted.
std::vector<TargetChannel> moving_channels(const Bvh& bvh);
// Sorted union of two channel lists.
std::vector<TargetChannel> merge_channels(const std::vector<TargetChannel>& a, const std::vector<TargetChannel>& b);

// JSON form: [["b_root", "Y"], ...] (joint name, axis letter); resolved against `joint_names` (file order).
nlohmann::json target_channels_to_json(const std::vector<TargetChannel>& c,
                                       const std::vector<std::string>& joint_names);
std::vector<TargetChannel> target_channels_from_json(const nlohmann::json& j,
                                                     const std::vector<std::string>& joint_names,
                                                     const std::string& where);

MotionTarget extract_target(const Bvh& bvh, const TargetLayout& layout = {});

// Throws gxl::Error if target.dim does not match the template's joint count and the layout.
Bvh target_to_bvh(const MotionTarget& target, const Bvh& layout_template, const TargetLayout& layout = {});

}  // namespace gxl
