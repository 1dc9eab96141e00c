#include "metrics/kinematics.h"

#include <cmath>

#include "core/error.h"
#include "data/forward_kinematics.h"
#include "data/pymo_positions.h"
#include "metrics/genea_joints.h"

namespace gxl {

namespace {
template <class Fk>
JointPositions positions(const Bvh& bvh, const std::string& file, Fk fk) {
  const std::vector<int> nodes = genea_joint_nodes(bvh, file);
  JointPositions x;
  x.file = file;
  x.fps = bvh.fps();
  x.frames = bvh.num_frames;
  x.p.resize(size_t(bvh.num_frames) * 56 * 3);
  for (int t = 0; t < bvh.num_frames; ++t) {
    const std::vector<Vec3> all = fk(bvh, t);
    for (int j = 0; j < 56; ++j)
      for (int a = 0; a < 3; ++a) x.p[(size_t(t) * 56 + size_t(j)) * 3 + size_t(a)] = all[size_t(nodes[size_t(j)])][a];
  }
  return x;
}

JointPositions empty_like(const Bvh& bvh, const std::string& file) {
  JointPositions x;
  x.file = file;
  x.fps = bvh.fps();
  x.frames = bvh.num_frames;
  x.p.resize(size_t(bvh.num_frames) * 56 * 3);
  return x;
}

double norm3(double a, double b, double c) { return std::sqrt(a * a + b * b + c * c); }
}  // namespace

JointPositions bvh_joint_positions(const Bvh& bvh, const std::string& file) {
  return positions(bvh, file, [](const Bvh& b, int t) { return fk_bvh_frame(b, t); });
}

JointPositions pymo_joint_positions(const Bvh& bvh, const std::string& file) {
  return positions(bvh, file, [](const Bvh& b, int t) { return pymo_positions_frame(b, t); });
}

void both_joint_positions(const Bvh& bvh, const std::string& file, JointPositions& a, JointPositions& b) {
  const std::vector<int> nodes = genea_joint_nodes(bvh, file);
  a = empty_like(bvh, file);
  b = empty_like(bvh, file);
  std::vector<Mat3> local(bvh.nodes.size());
  for (int t = 0; t < bvh.num_frames; ++t) {
    for (size_t n = 0; n < local.size(); ++n) local[n] = bvh.local_rotation(int(n), t);
    const std::vector<Vec3> pa = fk_bvh_frame(bvh, t, local), pb = pymo_positions_frame(bvh, t, local);
    for (int j = 0; j < 56; ++j)
      for (int k = 0; k < 3; ++k) {
        const size_t i = (size_t(t) * 56 + size_t(j)) * 3 + size_t(k);
        a.p[i] = pa[size_t(nodes[size_t(j)])][k];
        b.p[i] = pb[size_t(nodes[size_t(j)])][k];
      }
  }
}

KinematicStats kinematic_stats(const JointPositions& x) {
  GXL_CHECK(x.frames >= 4, x.file, ": ", x.frames, " frames; jerk needs at least 4");
  const double f = x.fps;
  double sa = 0, sj = 0;
  for (int t = 0; t + 2 < x.frames; ++t)
    for (int j = 0; j < 56; ++j) {
      const double *p0 = x.at(t, j), *p1 = x.at(t + 1, j), *p2 = x.at(t + 2, j);
      sa += norm3(p2[0] - 2 * p1[0] + p0[0], p2[1] - 2 * p1[1] + p0[1], p2[2] - 2 * p1[2] + p0[2]);
      if (t + 3 < x.frames) {
        const double* p3 = x.at(t + 3, j);
        // third difference p3 - 3 p2 + 3 p1 - p0
        sj += norm3(p3[0] - 3 * p2[0] + 3 * p1[0] - p0[0], p3[1] - 3 * p2[1] + 3 * p1[1] - p0[1],
                    p3[2] - 3 * p2[2] + 3 * p1[2] - p0[2]);
      }
    }
  KinematicStats s;
  s.acceleration = sa / (double(x.frames - 2) * 56) * f * f;
  s.jerk = sj / (double(x.frames - 3) * 56) * f * f * f;
  return s;
}

Histogram::Histogram(double w, double t) : width(w), top(t) {
  GXL_CHECK(w > 0 && t > 0 && std::lround(t / w) >= 1, "histogram: bin width ", w, " and top ", t, " give no bins");
  counts.assign(size_t(std::lround(t / w)), 0.0);
}

// numpy's uniform-bin path: index = floor((v - lo) * n / (hi - lo)), v == hi to the last bin, then corrected
// against the edges linspace(lo, hi, n + 1) so that floating error cannot move a value across an edge.
void Histogram::add(double v) {
  const int64_t n = int64_t(counts.size());
  if (!(v >= 0 && v <= top)) return;
  int64_t i = int64_t(std::floor(v * (double(n) / top)));
  if (i == n) i = n - 1;
  auto edge = [&](int64_t k) { return k == n ? top : double(k) * (top / double(n)); };
  if (v < edge(i)) --i;
  if (i < n - 1 && v >= edge(i + 1)) ++i;
  counts[size_t(i)] += 1;
}

void add_speeds(Histogram& h, const JointPositions& x) {
  for (int t = 0; t + 1 < x.frames; ++t)
    for (int j = 0; j < 56; ++j) {
      const double *a = x.at(t, j), *b = x.at(t + 1, j);
      h.add(norm3(b[0] - a[0], b[1] - a[1], b[2] - a[2]) * x.fps);
    }
}

void add_accelerations(Histogram& h, const JointPositions& x) {
  const double f2 = double(x.fps) * x.fps;
  for (int t = 0; t + 2 < x.frames; ++t)
    for (int j = 0; j < 56; ++j) {
      const double *p0 = x.at(t, j), *p1 = x.at(t + 1, j), *p2 = x.at(t + 2, j);
      h.add(norm3(p2[0] - 2 * p1[0] + p0[0], p2[1] - 2 * p1[1] + p0[1], p2[2] - 2 * p1[2] + p0[2]) * f2);
    }
}

}  // namespace gxl
