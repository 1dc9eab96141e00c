// The 56 joints of the GENEA 2023 skeleton that FGD and the kinematic statistics use, in the challenge's order
// (docs/metrics.md, notation), and the upper-body subset of beat consistency (§3).
#pragma once
#include <string>
#include <vector>

#include "data/bvh.h"

namespace gxl {

const std::vector<std::string>& genea_joints();  // 56 names
// Indices into genea_joints() of the spine, neck, head, shoulders, arms, forearms and wrists.
const std::vector<int>& genea_upper_body();
// Node index in bvh.nodes of each of the 56 joints; a missing joint is a gxl::Error naming `file` and the joint.
std::vector<int> genea_joint_nodes(const Bvh& bvh, const std::string& file);

}  // namespace gxl
