// Frame-rate conversion of BVH motion (e.g. the 120 fps PyMO file to 30 fps).
// Contract: output frame i sits at time i / fps_out, the input's frame k at k / fps_in with
// fps_in = round(1 / Frame Time) (times are never accumulated). Frames run while i/fps_out does
// not pass the last input frame. Position channels are interpolated linearly; a joint with all
// three rotation channels is interpolated by quaternion slerp and written back as Euler angles in
// its own order, unwrapped by multiples of 360 towards the neighbouring input angles; joints with
// 1-2 rotation channels interpolate their angles linearly. Output frames that coincide with an
// input frame copy it exactly.
#pragma once
#include "data/bvh.h"

namespace gxl {

Bvh resample_bvh(const Bvh& in, double fps_out);

}  // namespace gxl
