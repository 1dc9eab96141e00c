#include "metrics/genea_joints.h"

#include "core/error.h"

namespace gxl {

const std::vector<std::string>& genea_joints() {
  static const std::vector<std::string> k = {
      "body_world",      "b_root",      "b_l_upleg",       "b_l_leg",     "b_r_upleg",     "b_r_leg",
      "b_spine0",        "b_spine1",    "b_spine2",        "b_spine3",    "b_l_shoulder",  "b_l_arm",
      "b_l_arm_twist",   "b_l_forearm", "b_l_wrist_twist", "b_l_wrist",   "b_l_pinky1",    "b_l_pinky2",
      "b_l_pinky3",      "b_l_ring1",   "b_l_ring2",       "b_l_ring3",   "b_l_middle1",   "b_l_middle2",
      "b_l_middle3",     "b_l_index1",  "b_l_index2",      "b_l_index3",  "b_l_thumb0",    "b_l_thumb1",
      "b_l_thumb2",      "b_l_thumb3",  "b_r_shoulder",    "b_r_arm",     "b_r_arm_twist", "b_r_forearm",
      "b_r_wrist_twist", "b_r_wrist",   "b_r_thumb0",      "b_r_thumb1",  "b_r_thumb2",    "b_r_thumb3",
      "b_r_pinky1",      "b_r_pinky2",  "b_r_pinky3",      "b_r_middle1", "b_r_middle2",   "b_r_middle3",
      "b_r_ring1",       "b_r_ring2",   "b_r_ring3",       "b_r_index1",  "b_r_index2",    "b_r_index3",
      "b_neck0",         "b_head"};
  return k;
}

const std::vector<int>& genea_upper_body() {
  static const std::vector<int> k = [] {
    const char* names[] = {"b_spine0",     "b_spine1",     "b_spine2",    "b_spine3",    "b_neck0",
                           "b_head",       "b_l_shoulder", "b_l_arm",     "b_l_forearm", "b_l_wrist",
                           "b_r_shoulder", "b_r_arm",      "b_r_forearm", "b_r_wrist"};
    std::vector<int> v;
    for (const char* n : names)
      for (size_t j = 0; j < genea_joints().size(); ++j)
        if (genea_joints()[j] == n) v.push_back(int(j));
    return v;
  }();
  return k;
}

std::vector<int> genea_joint_nodes(const Bvh& bvh, const std::string& file) {
  std::vector<int> out;
  for (const std::string& name : genea_joints()) {
    int found = -1;
    for (size_t n = 0; n < bvh.nodes.size(); ++n)
      if (!bvh.nodes[n].end_site && bvh.nodes[n].name == name) found = int(n);
    GXL_CHECK(found >= 0, file, ": joint '", name,
              "' of the GENEA 2023 skeleton is missing (FGD and the kinematic statistics need all 56)");
    out.push_back(found);
  }
  return out;
}

}  // namespace gxl
