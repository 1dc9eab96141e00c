// Network target (docs/model-spec.md §6): per frame [root translation (3, cm) | 6D of each of the J joints],
// P = 3 + 6J, joints in BVH file order, 6D = first two columns of the local rotation matrix.
// Contract: extract_target(bvh) reads the root's local translation (position channels, else
// OFFSET) and every joint's Euler channels. target_to_bvh decodes each 6D through Gram-Schmidt
// (any 6 numbers become a valid rotation), writes Euler angles in each joint's own order into the
// template's channel layout; non-root position channels take the template's frame-0 values (the
// fixed skeleton), frame time comes from the template.
#pragma once
#include <vector>

#include "data/bvh.h"

namespace gxl {

struct MotionTarget {
  int frames = 0;
  int dim = 0;              // 3 + 6J
  std::vector<float> data;  // [frames, dim], row-major
  const float* row(int t) const { return data.data() + size_t(t) * dim; }
  float* row(int t) { return data.data() + size_t(t) * dim; }
};

inline int target_dim(int joints) { return 3 + 6 * joints; }

MotionTarget extract_target(const Bvh& bvh);

// Throws gxl::Error if target.dim does not match the template's joint count.
Bvh target_to_bvh(const MotionTarget& target, const Bvh& layout_template);

}  // namespace gxl
