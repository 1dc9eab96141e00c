// World positions by PyMO's rule (MocapParameterizer('position')), which the GENEA 2023 FGD scripts use
// (docs/metrics.md §1.1). It differs from the BVH convention of data/forward_kinematics.h:
// - the root's position is its own position channels (zero without 3 of them); its OFFSET is ignored;
// - any other node: p = p_parent + G_parent (offset + c), c = its position channels ADDED to the OFFSET
//   (zero without 3 of them); G = G_parent R, R the product of its rotations in channel order, identity
//   with fewer than 3 rotation channels.
// On GENEA 2023 BVH every position channel equals the OFFSET, so every bone is doubled; FGD's official
// normalisation was computed this way.
#pragma once
#include <vector>

#include "data/bvh.h"

namespace gxl {

// Positions of every node (joints and End Sites, BVH file order) in frame t, cm.
std::vector<Vec3> pymo_positions_frame(const Bvh& bvh, int t);
// The same with the nodes' local rotations of frame t given (local[n] = bvh.local_rotation(n, t)).
std::vector<Vec3> pymo_positions_frame(const Bvh& bvh, int t, const std::vector<Mat3>& local);

}  // namespace gxl
