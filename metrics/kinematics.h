// Kinematic statistics of motion (docs/metrics.md §2): positions of the 56 GENEA joints by the BVH convention
// (data/forward_kinematics.h), average acceleration and jerk per file, and speed / acceleration histograms
// with numpy.histogram's binning.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "data/bvh.h"

namespace gxl {

// World positions of the 56 joints, cm: p[(t * 56 + j) * 3 + axis].
struct JointPositions {
  std::string file;
  int fps = 30;
  int frames = 0;
  std::vector<double> p;
  const double* at(int t, int j) const { return p.data() + (size_t(t) * 56 + size_t(j)) * 3; }
};

// BVH convention (position channels replace the OFFSET).
JointPositions bvh_joint_positions(const Bvh& bvh, const std::string& file);
// PyMO's rule (data/pymo_positions.h), for FGD.
JointPositions pymo_joint_positions(const Bvh& bvh, const std::string& file);
// Both at once, each frame's rotations computed once (evaluate needs both).
void both_joint_positions(const Bvh& bvh, const std::string& file, JointPositions& bvh_rule, JointPositions& pymo_rule);

struct KinematicStats {
  double acceleration = 0;  // mean_{t,j} |second difference| * fps^2, cm/s^2
  double jerk = 0;          // mean_{t,j} |third difference| * fps^3, cm/s^3
};
// Fewer than 4 frames is an error naming the file.
KinematicStats kinematic_stats(const JointPositions& x);

// numpy.histogram(values, bins=round(top / width), range=(0, top)): equal bins on [0, top], the last one
// closed, values outside dropped.
struct Histogram {
  double width = 1, top = 200;
  std::vector<double> counts;
  Histogram() = default;
  Histogram(double width, double top);
  void add(double v);
};

// |p[t+1, j] - p[t, j]| * fps for all t, j.
void add_speeds(Histogram& h, const JointPositions& x);
// |p[t+2, j] - 2 p[t+1, j] + p[t, j]| * fps^2 for all t, j.
void add_accelerations(Histogram& h, const JointPositions& x);

}  // namespace gxl
