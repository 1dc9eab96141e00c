// Skeleton: the fixed bone geometry FK uses for one speaker (docs/model-spec.md §7).
// Contract: joints in BVH file order with End Sites excluded (index j matches the j-th 6D block
// of a target frame); End Sites kept separately for positions and output. A joint's
// local_translation is its position channels in the chosen frame where it has them, else its
// OFFSET (the root's entry is informational: FK takes the root translation from the frame).
// Plain data so nn/ can consume it; JSON round trip is exact (checkpoint metadata).
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/bvh.h"

namespace gxl {

struct Skeleton {
  std::vector<std::string> names;                        // [J]
  std::vector<int> parent;                               // [J], -1 for the root (joint 0), parent < child
  std::vector<std::array<double, 3>> local_translation;  // [J], cm
  std::vector<std::string> end_site_names;               // [E]
  std::vector<int> end_site_parent;                      // [E], joint index
  std::vector<std::array<double, 3>> end_site_offset;    // [E], cm
  // File order of all J+E nodes: entry n is a joint index (< J) or J + end-site index.
  std::vector<int> node_order;
  // Translations predicted per frame ("moving" target, data/motion_target.h): entry k = {joint, axis} reads
  // target column 3 + 6J + k in place of local_translation[joint][axis]. Empty for the paper's target.
  std::vector<std::array<int, 2>> moving;

  int num_joints() const { return int(names.size()); }
  int num_end_sites() const { return int(end_site_names.size()); }
  int num_nodes() const { return num_joints() + num_end_sites(); }
  // Throws gxl::Error if sizes disagree, a parent does not precede its child or a moving entry is out of range.
  void validate() const;
};

// Bone geometry of `bvh` in frame `frame` (default: the first frame).
Skeleton skeleton_from_bvh(const Bvh& bvh, int frame = 0);

// [J]: 1 for finger joints: a name holding thumb, index, middle, ring, pinky or finger (any case), and
// every descendant of one. Their End Sites are finger nodes too.
std::vector<uint8_t> finger_joints(const Skeleton& s);

nlohmann::json skeleton_to_json(const Skeleton& s);
Skeleton skeleton_from_json(const nlohmann::json& j);  // validates; errors name the field

}  // namespace gxl
