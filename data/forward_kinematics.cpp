#include "data/forward_kinematics.h"

#include "core/error.h"

namespace gxl {

namespace {
Eigen::Vector3d ev(const Vec3& v) { return {v[0], v[1], v[2]}; }
Vec3 av(const Eigen::Vector3d& v) { return {v[0], v[1], v[2]}; }

// Shared by both skeleton paths: local(j) gives joint j's local rotation.
template <class LocalFn>
std::vector<Vec3> fk_skeleton(const Skeleton& skel, const Eigen::Vector3d& root, LocalFn local) {
  const int J = skel.num_joints(), E = skel.num_end_sites();
  std::vector<Mat3> G(J);
  std::vector<Eigen::Vector3d> p(J);
  for (int j = 0; j < J; ++j) {
    const Mat3 m = local(j);
    const int q = skel.parent[j];
    if (q < 0) {
      G[j] = m;
      p[j] = root;
    } else {
      G[j] = G[q] * m;
      p[j] = p[q] + G[q] * ev(skel.local_translation[j]);
    }
  }
  std::vector<Vec3> out(size_t(J + E));
  for (int n = 0; n < J + E; ++n) {
    const int k = skel.node_order[n];
    if (k < J) {
      out[n] = av(p[k]);
    } else {
      const int e = k - J, q = skel.end_site_parent[e];
      out[n] = av(p[q] + G[q] * ev(skel.end_site_offset[e]));
    }
  }
  return out;
}
}  // namespace

template <class S>
std::vector<Vec3> fk_target_frame(const Skeleton& skel, const S* y) {
  const Eigen::Vector3d root{double(y[0]), double(y[1]), double(y[2])};
  auto local = [&](int j) { return sixd_to_matrix(y + 3 + 6 * j); };
  if (skel.moving.empty()) return fk_skeleton(skel, root, local);
  Skeleton s = skel;  // the frame's predicted translations replace those bones
  const int base = 3 + 6 * skel.num_joints();
  for (size_t k = 0; k < skel.moving.size(); ++k)
    s.local_translation[size_t(skel.moving[k][0])][size_t(skel.moving[k][1])] = double(y[base + int(k)]);
  return fk_skeleton(s, root, local);
}

template std::vector<Vec3> fk_target_frame<float>(const Skeleton&, const float*);
template std::vector<Vec3> fk_target_frame<double>(const Skeleton&, const double*);

std::vector<Vec3> fk_euler_frame(const Skeleton& skel, const Bvh& bvh, int t) {
  GXL_CHECK(t >= 0 && t < bvh.num_frames, "fk_euler_frame: frame ", t, " out of range (", bvh.num_frames, " frames)");
  const std::vector<int> joints = bvh.joint_nodes();
  GXL_CHECK(int(joints.size()) == skel.num_joints() && int(bvh.nodes.size()) == skel.num_nodes(),
            "fk_euler_frame: BVH has ", joints.size(), " joints / ", bvh.nodes.size(), " nodes, skeleton ",
            skel.num_joints(), " / ", skel.num_nodes());
  return fk_skeleton(skel, ev(bvh.local_translation(joints[0], t)),
                     [&](int j) { return bvh.local_rotation(joints[j], t); });
}

std::vector<Vec3> fk_bvh_frame(const Bvh& bvh, int t) {
  std::vector<Mat3> local(bvh.nodes.size());
  GXL_CHECK(t >= 0 && t < bvh.num_frames, "fk_bvh_frame: frame ", t, " out of range (", bvh.num_frames, " frames)");
  for (size_t n = 0; n < local.size(); ++n) local[n] = bvh.local_rotation(int(n), t);
  return fk_bvh_frame(bvh, t, local);
}

std::vector<Vec3> fk_bvh_frame(const Bvh& bvh, int t, const std::vector<Mat3>& local) {
  GXL_CHECK(t >= 0 && t < bvh.num_frames, "fk_bvh_frame: frame ", t, " out of range (", bvh.num_frames, " frames)");
  const size_t N = bvh.nodes.size();
  std::vector<Mat3> G(N);
  std::vector<Eigen::Vector3d> p(N);
  std::vector<Vec3> out(N);
  for (size_t n = 0; n < N; ++n) {
    const BvhNode& nd = bvh.nodes[n];
    const Eigen::Vector3d tr = ev(bvh.local_translation(int(n), t));
    const Mat3& m = local[n];
    if (nd.parent < 0) {
      G[n] = m;
      p[n] = tr;
    } else {
      G[n] = G[nd.parent] * m;
      p[n] = p[nd.parent] + G[nd.parent] * tr;
    }
    out[n] = av(p[n]);
  }
  return out;
}

std::vector<float> fk_bvh_all(const Bvh& bvh) {
  const size_t N = bvh.nodes.size();
  std::vector<float> out(size_t(bvh.num_frames) * N * 3);
  for (int t = 0; t < bvh.num_frames; ++t) {
    auto pos = fk_bvh_frame(bvh, t);
    for (size_t n = 0; n < N; ++n)
      for (int a = 0; a < 3; ++a) out[(size_t(t) * N + n) * 3 + a] = float(pos[n][a]);
  }
  return out;
}

}  // namespace gxl
