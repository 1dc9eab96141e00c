#include "data/pymo_positions.h"

#include "core/error.h"

namespace gxl {

std::vector<Vec3> pymo_positions_frame(const Bvh& bvh, int t) {
  std::vector<Mat3> local(bvh.nodes.size());
  GXL_CHECK(t >= 0 && t < bvh.num_frames, "pymo_positions_frame: frame ", t, " out of range");
  for (size_t n = 0; n < local.size(); ++n) local[n] = bvh.local_rotation(int(n), t);
  return pymo_positions_frame(bvh, t, local);
}

std::vector<Vec3> pymo_positions_frame(const Bvh& bvh, int t, const std::vector<Mat3>& local) {
  GXL_CHECK(t >= 0 && t < bvh.num_frames, "pymo_positions_frame: frame ", t, " out of range (", bvh.num_frames,
            " frames)");
  const size_t N = bvh.nodes.size();
  std::vector<Mat3> G(N);
  std::vector<Eigen::Vector3d> p(N);
  std::vector<Vec3> out(N);
  const double* f = bvh.frame(t);
  for (size_t n = 0; n < N; ++n) {
    const BvhNode& nd = bvh.nodes[n];
    // c: the position channels when all three are present (PyMO reads X, Y, Z by name), else zero
    Eigen::Vector3d c(0, 0, 0);
    int npos = 0;
    for (size_t k = 0; k < nd.channels.size(); ++k)
      if (is_position(nd.channels[k])) {
        c[channel_axis(nd.channels[k])] = f[nd.first_channel + int(k)];
        ++npos;
      }
    if (npos < 3) c.setZero();
    const Mat3 R = nd.end_site || nd.rotation_count() < 3 ? Mat3::Identity() : local[n];
    if (nd.parent < 0) {
      G[n] = R;
      p[n] = c;
    } else {
      const Eigen::Vector3d k = Eigen::Vector3d(nd.offset[0], nd.offset[1], nd.offset[2]) + c;
      G[n] = G[size_t(nd.parent)] * R;
      p[n] = p[size_t(nd.parent)] + G[size_t(nd.parent)] * k;
    }
    out[n] = {p[n][0], p[n][1], p[n][2]};
  }
  return out;
}

}  // namespace gxl
