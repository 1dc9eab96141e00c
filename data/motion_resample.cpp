#include "data/motion_resample.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.h"

namespace gxl {

Bvh resample_bvh(const Bvh& in, double fps_out) {
  GXL_CHECK(std::isfinite(fps_out) && fps_out > 0 && fps_out <= 10000,
            "resample: target fps must be in (0, 10000], got ", fps_out);
  GXL_CHECK(in.num_frames > 0, "resample: input has no frames");
  const double fps_in = in.fps();
  GXL_CHECK(fps_in > 0, "resample: input Frame Time ", in.frame_time, " gives no usable frame rate");
  const double ratio = fps_in / fps_out;  // input frames per output frame
  const double frames_out = std::floor((in.num_frames - 1) / ratio + 1e-9) + 1;
  // 2^27 doubles is 1 GB: far beyond any real take, and small enough to be a safe bound.
  constexpr int64_t kMaxValues = int64_t(1) << 27;
  if (frames_out * std::max(in.num_channels, 1) > double(kMaxValues)) {
    char n[64];
    std::snprintf(n, sizeof n, "%.0f", frames_out);
    fail("resample: ", in.num_frames, " frames at ", fps_in, " fps resampled to ", fps_out, " fps would be ", n,
         " frames x ", in.num_channels, " channels, more than ", kMaxValues, " values");
  }
  const int n_out = int(frames_out);

  Bvh out;
  out.nodes = in.nodes;
  out.num_channels = in.num_channels;
  out.frame_time = 1.0 / fps_out;
  out.num_frames = n_out;
  out.motion.resize(size_t(n_out) * out.num_channels);
  for (int i = 0; i < n_out; ++i) {
    const double u = i * ratio;
    int k0 = int(std::floor(u + 1e-9));
    double w = u - k0;
    if (w < 1e-9) w = 0;
    if (k0 >= in.num_frames - 1) {
      k0 = in.num_frames - 1;
      w = 0;
    }
    double* f = out.frame(i);
    const double* a = in.frame(k0);
    if (w == 0) {
      std::copy(a, a + in.num_channels, f);
      continue;
    }
    const double* b = in.frame(k0 + 1);
    for (size_t n = 0; n < in.nodes.size(); ++n) {
      const BvhNode& nd = in.nodes[n];
      if (nd.end_site) continue;
      const bool slerp = nd.rotation_count() == 3;
      for (size_t c = 0; c < nd.channels.size(); ++c) {
        const int col = nd.first_channel + int(c);
        if (is_position(nd.channels[c]) || !slerp) f[col] = (1 - w) * a[col] + w * b[col];
      }
      if (!slerp) continue;
      const EulerOrder o = nd.rotation_order();
      const Eigen::Quaterniond qa(in.local_rotation(int(n), k0)), qb(in.local_rotation(int(n), k0 + 1));
      const Mat3 m = qa.slerp(w, qb).toRotationMatrix();  // Eigen's slerp takes the short arc
      const Vec3 e = matrix_to_euler(m, o);
      const Vec3 ea = in.euler(int(n), k0), eb = in.euler(int(n), k0 + 1);
      int r = 0;
      for (size_t c = 0; c < nd.channels.size(); ++c) {
        if (is_position(nd.channels[c])) continue;
        const double ref = (1 - w) * ea[r] + w * eb[r];
        f[nd.first_channel + int(c)] = e[r] + 360.0 * std::round((ref - e[r]) / 360.0);
        ++r;
      }
    }
  }
  return out;
}

}  // namespace gxl
