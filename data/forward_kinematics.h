// Plain (no autodiff) forward kinematics, in cm (docs/specs.md §3.2, docs/model-spec.md §7).
// G_j = G_parent M_j, p_j = p_parent + G_parent t_j, root p = root translation, End Site
// p = p_parent + G_parent offset. Both entry points return positions of every node (joints and
// End Sites) in BVH file order, [N] with N = J + E.
#pragma once
#include <vector>

#include "data/bvh.h"
#include "data/skeleton.h"

namespace gxl {

// From one target frame y = [root translation (3) | 6D x J | K predicted translations] (de-standardised),
// decoded through Gram-Schmidt, using the skeleton's bone translations except its `moving` ones.
template <class S>
std::vector<Vec3> fk_target_frame(const Skeleton& skel, const S* y);

// From the raw Euler channels of frame t with the skeleton's fixed bone translations (root
// translation from the frame): the same geometry as the target path, without the 6D round trip.
std::vector<Vec3> fk_euler_frame(const Skeleton& skel, const Bvh& bvh, int t);

// From the raw channels of frame t alone (Euler angles, per-frame position channels where
// present). Differs from the skeleton paths where non-root position channels move over time
// (GENEA b_root's Yposition does).
std::vector<Vec3> fk_bvh_frame(const Bvh& bvh, int t);
// The same with the nodes' local rotations of frame t given (local[n] = bvh.local_rotation(n, t)), so a caller
// that needs them twice computes them once.
std::vector<Vec3> fk_bvh_frame(const Bvh& bvh, int t, const std::vector<Mat3>& local);

// All frames of a BVH as [T, N, 3] float32, row-major (for .npy export).
std::vector<float> fk_bvh_all(const Bvh& bvh);

}  // namespace gxl
