#include "data/skeleton.h"

#include <cctype>

#include "core/error.h"

namespace gxl {

void Skeleton::validate() const {
  const size_t J = names.size(), E = end_site_names.size();
  GXL_CHECK(J > 0, "skeleton: no joints");
  GXL_CHECK(parent.size() == J && local_translation.size() == J, "skeleton: names has ", J, " entries but parent has ",
            parent.size(), " and local_translation ", local_translation.size());
  GXL_CHECK(end_site_parent.size() == E && end_site_offset.size() == E, "skeleton: end_site_names has ", E,
            " entries but end_site_parent has ", end_site_parent.size(), " and end_site_offset ",
            end_site_offset.size());
  GXL_CHECK(parent[0] == -1, "skeleton: joint 0 (", names[0], ") must be the root (parent -1), has parent ", parent[0]);
  for (size_t j = 1; j < J; ++j)
    GXL_CHECK(parent[j] >= 0 && size_t(parent[j]) < j, "skeleton: joint ", j, " (", names[j], ") has parent ",
              parent[j], ", expected an earlier joint index");
  for (size_t e = 0; e < E; ++e)
    GXL_CHECK(end_site_parent[e] >= 0 && size_t(end_site_parent[e]) < J, "skeleton: end site ", e, " has parent ",
              end_site_parent[e], ", expected a joint index < ", J);
  GXL_CHECK(node_order.size() == J + E, "skeleton: node_order has ", node_order.size(), " entries, expected ", J + E);
  std::vector<char> seen(J + E, 0);
  for (int n : node_order) {
    GXL_CHECK(n >= 0 && size_t(n) < J + E && !seen[n], "skeleton: node_order is not a permutation of 0..", J + E - 1);
    seen[n] = 1;
  }
  for (size_t k = 0; k < moving.size(); ++k) {
    GXL_CHECK(moving[k][0] > 0 && size_t(moving[k][0]) < J && moving[k][1] >= 0 && moving[k][1] < 3,
              "skeleton: moving[", k, "] = {", moving[k][0], ", ", moving[k][1], "}, expected {non-root joint < ", J,
              ", axis 0..2}");
    for (size_t i = 0; i < k; ++i)
      GXL_CHECK(moving[i] != moving[k], "skeleton: moving[", k, "] repeats moving[", i, "]");
  }
}

Skeleton skeleton_from_bvh(const Bvh& bvh, int frame) {
  GXL_CHECK(frame >= 0 && frame < bvh.num_frames, "skeleton_from_bvh: frame ", frame, " out of range (", bvh.num_frames,
            " frames)");
  Skeleton s;
  std::vector<int> joint_of(bvh.nodes.size(), -1);
  for (int n = 0; n < int(bvh.nodes.size()); ++n) {
    const BvhNode& nd = bvh.nodes[n];
    if (nd.end_site) continue;
    joint_of[n] = s.num_joints();
    s.names.push_back(nd.name);
    s.parent.push_back(nd.parent < 0 ? -1 : joint_of[nd.parent]);
    s.local_translation.push_back(bvh.local_translation(n, frame));
  }
  const int J = s.num_joints();
  for (int n = 0; n < int(bvh.nodes.size()); ++n) {
    const BvhNode& nd = bvh.nodes[n];
    if (nd.end_site) {
      s.node_order.push_back(J + s.num_end_sites());
      s.end_site_names.push_back(nd.name);
      s.end_site_parent.push_back(joint_of[nd.parent]);
      s.end_site_offset.push_back(nd.offset);
    } else {
      s.node_order.push_back(joint_of[n]);
    }
  }
  s.validate();
  return s;
}

std::vector<uint8_t> finger_joints(const Skeleton& s) {
  std::vector<uint8_t> f(s.names.size(), 0);
  for (size_t j = 0; j < s.names.size(); ++j) {
    std::string l = s.names[j];
    for (auto& c : l) c = char(std::tolower(static_cast<unsigned char>(c)));
    bool named = false;
    for (const char* w : {"thumb", "index", "middle", "ring", "pinky", "finger"})
      named = named || l.find(w) != std::string::npos;
    f[j] = named || (s.parent[j] >= 0 && f[size_t(s.parent[j])]);  // parents precede children
  }
  return f;
}

nlohmann::json skeleton_to_json(const Skeleton& s) {
  nlohmann::json j{{"names", s.names},
                   {"parent", s.parent},
                   {"local_translation", s.local_translation},
                   {"end_site_names", s.end_site_names},
                   {"end_site_parent", s.end_site_parent},
                   {"end_site_offset", s.end_site_offset},
                   {"node_order", s.node_order}};
  if (!s.moving.empty()) j["moving"] = s.moving;  // absent for the paper's target
  return j;
}

namespace {
template <class T>
void get_field(const nlohmann::json& j, const char* key, T& out) {
  GXL_CHECK(j.is_object() && j.contains(key), "skeleton json: missing field '", key, "'");
  try {
    out = j.at(key).get<T>();
  } catch (const nlohmann::json::exception& e) {
    fail("skeleton json: field '", key, "' has the wrong type: ", e.what());
  }
}
}  // namespace

Skeleton skeleton_from_json(const nlohmann::json& j) {
  Skeleton s;
  get_field(j, "names", s.names);
  get_field(j, "parent", s.parent);
  get_field(j, "local_translation", s.local_translation);
  get_field(j, "end_site_names", s.end_site_names);
  get_field(j, "end_site_parent", s.end_site_parent);
  get_field(j, "end_site_offset", s.end_site_offset);
  get_field(j, "node_order", s.node_order);
  if (j.contains("moving")) get_field(j, "moving", s.moving);
  s.validate();
  return s;
}

}  // namespace gxl
