// Drawing BVH motion with Cairo for `gesturexl render`: each video frame shows two orthographic views of the
// figures (bones as thick anti-aliased lines, back to front, on a floor grid seen from 15 degrees above), and a
// contact sheet shows one view per cell.
// Contract: positions come from fk_bvh_frame (data/forward_kinematics.h), placed as in the HTML viewer (main agent
// centred facing +Z, an interlocutor 180 cm in front facing it). Each view's scale and centre are fixed for the
// whole clip (fitted to every 5th frame), so the camera never moves. Views: monadic front + side; dyadic side
// (both in profile) + three-quarter. Frames past a figure's end hold its last pose.
#pragma once
#include <cairo.h>

#include <string>
#include <vector>

#include "data/bvh.h"

namespace gxl::app {

struct RenderFigure {
  std::string label;
  std::vector<int> parent;              // [N] node parents, -1 for the root
  std::vector<std::vector<Vec3>> pose;  // [T][N] placed positions, cm
  double r, g, b;
};

class MotionPainter {
 public:
  // main (and optional interlocutor) motion; width x height is the video frame.
  MotionPainter(const Bvh& main, const Bvh* interlocutor, int width, int height);
  int frames() const { return frames_; }
  int fps() const { return fps_; }
  // Video frame t on the whole surface (width x height).
  void frame(cairo_t* cr, int t) const;
  // Contact-sheet cell: view 0 of frame t in the rectangle, with its time.
  void cell(cairo_t* cr, int t, double x, double y, double w, double h) const;

 private:
  struct View {
    std::string name;
    double yaw;                             // radians: the camera turns about +Y
    double cu = 0, cv = 0, du = 1, dv = 1;  // centre and extent of the clip in view coordinates (cm)
  };
  void project(const View& v, const Vec3& p, double& u, double& up, double& depth) const;
  void draw_view(cairo_t* cr, const View& v, int t, double x, double y, double w, double h, bool labels) const;

  std::vector<RenderFigure> figs_;
  std::vector<View> views_;
  int frames_ = 0, fps_ = 30, width_, height_;
  double floor_y_ = 0, cx_ = 0, cz_ = 0, extent_ = 100;  // floor level, centre and half-size of the grid
};

}  // namespace gxl::app
