#include "apps/motion_render.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "apps/viewer_page.h"
#include "core/error.h"
#include "data/forward_kinematics.h"

namespace gxl::app {

namespace {
constexpr double kElevation = 15.0 * M_PI / 180.0;
constexpr double kFacing = 180.0;   // cm between the main agent and the interlocutor, as in the viewer
constexpr double kBoneWidth = 3.6;  // cm
constexpr double kGrid = 25.0;      // cm between floor lines
constexpr double kBg[3] = {0.114, 0.125, 0.153};

RenderFigure placed(const Bvh& b, double yaw, double tz, const std::string& label, double r, double g, double bl) {
  RenderFigure f{label, {}, {}, r, g, bl};
  for (const auto& n : b.nodes) f.parent.push_back(n.parent);
  const Vec3 c = fk_bvh_frame(b, 0)[0];
  const double cs = std::cos(yaw), sn = std::sin(yaw);
  f.pose.resize(size_t(b.num_frames));
  for (int t = 0; t < b.num_frames; ++t) {
    auto p = fk_bvh_frame(b, t);
    for (auto& q : p) {
      const double x = q[0] - c[0], z = q[2] - c[2];
      q = Vec3{cs * x + sn * z, q[1], -sn * x + cs * z + tz};  // R_y(yaw), as three.js rotation.y
    }
    f.pose[size_t(t)] = std::move(p);
  }
  return f;
}
}  // namespace

MotionPainter::MotionPainter(const Bvh& main, const Bvh* inter, int width, int height)
    : width_(width), height_(height) {
  GXL_CHECK(main.num_frames > 0, "render: the main BVH has no frames");
  fps_ = main.fps();
  frames_ = main.num_frames;
  figs_.push_back(placed(main, facing_yaw(main), 0, inter ? "main agent" : "", 1.0, 0.55, 0.10));
  if (inter) {
    GXL_CHECK(inter->num_frames > 0, "render: the interlocutor BVH has no frames");
    figs_.push_back(placed(*inter, facing_yaw(*inter) + M_PI, kFacing, "interlocutor", 0.18, 0.77, 1.0));
    views_ = {{"side", M_PI / 2}, {"three-quarter", 35.0 * M_PI / 180.0}};
  } else {
    views_ = {{"front", 0.0}, {"side", M_PI / 2}};
  }
  double lo = INFINITY, xmin = INFINITY, xmax = -INFINITY, zmin = INFINITY, zmax = -INFINITY;
  for (const auto& f : figs_)
    for (size_t t = 0; t < f.pose.size(); t += 5)
      for (const auto& p : f.pose[t]) {
        lo = std::min(lo, p[1]);
        xmin = std::min(xmin, p[0]), xmax = std::max(xmax, p[0]);
        zmin = std::min(zmin, p[2]), zmax = std::max(zmax, p[2]);
      }
  floor_y_ = lo;
  cx_ = std::round(0.5 * (xmin + xmax) / kGrid) * kGrid;
  cz_ = std::round(0.5 * (zmin + zmax) / kGrid) * kGrid;
  extent_ = std::ceil((0.5 * std::max(xmax - xmin, zmax - zmin) + 50.0) / kGrid) * kGrid;
  for (auto& v : views_) {
    double umin = INFINITY, umax = -INFINITY, vmin = INFINITY, vmax = -INFINITY, u, w, d;
    for (const auto& f : figs_)
      for (size_t t = 0; t < f.pose.size(); t += 5)
        for (const auto& p : f.pose[t]) {
          project(v, p, u, w, d);
          umin = std::min(umin, u), umax = std::max(umax, u), vmin = std::min(vmin, w), vmax = std::max(vmax, w);
        }
    v.cu = 0.5 * (umin + umax);
    v.cv = 0.5 * (vmin + vmax);
    v.du = std::max(umax - umin, 60.0);
    v.dv = std::max(vmax - vmin, 60.0);
  }
}

// Orthographic camera turned by yaw about +Y and tilted down by kElevation: u right, up, depth toward the camera.
void MotionPainter::project(const View& v, const Vec3& p, double& u, double& up, double& depth) const {
  const double c = std::cos(v.yaw), s = std::sin(v.yaw);
  const double x = c * p[0] - s * p[2], z = s * p[0] + c * p[2];
  u = x;
  up = p[1] * std::cos(kElevation) - z * std::sin(kElevation);
  depth = p[1] * std::sin(kElevation) + z * std::cos(kElevation);
}

void MotionPainter::draw_view(cairo_t* cr, const View& v, int t, double x0, double y0, double w, double h,
                              bool labels) const {
  const double s = std::min(0.84 * w / v.du, 0.80 * h / v.dv);
  const double ox = x0 + 0.5 * w, oy = y0 + 0.52 * h;
  auto px = [&](const Vec3& p, double& X, double& Y, double& D) {
    double u, up;
    project(v, p, u, up, D);
    X = ox + (u - v.cu) * s;
    Y = oy - (up - v.cv) * s;
  };
  cairo_save(cr);
  cairo_rectangle(cr, x0, y0, w, h);
  cairo_clip(cr);
  // floor grid
  cairo_set_line_width(cr, 1.0);
  for (double k = -extent_; k <= extent_ + 1e-9; k += kGrid) {
    const bool major = std::fmod(std::fabs(k), 4 * kGrid) < 1e-6;
    cairo_set_source_rgb(cr, major ? 0.34 : 0.23, major ? 0.37 : 0.25, major ? 0.45 : 0.30);
    double X0, Y0, X1, Y1, d;
    px(Vec3{cx_ + k, floor_y_, cz_ - extent_}, X0, Y0, d);
    px(Vec3{cx_ + k, floor_y_, cz_ + extent_}, X1, Y1, d);
    cairo_move_to(cr, X0, Y0);
    cairo_line_to(cr, X1, Y1);
    cairo_stroke(cr);
    px(Vec3{cx_ - extent_, floor_y_, cz_ + k}, X0, Y0, d);
    px(Vec3{cx_ + extent_, floor_y_, cz_ + k}, X1, Y1, d);
    cairo_move_to(cr, X0, Y0);
    cairo_line_to(cr, X1, Y1);
    cairo_stroke(cr);
  }
  // bones, far to near, dimmed with distance
  struct Seg {
    double x0, y0, x1, y1, depth;
    const RenderFigure* f;
  };
  std::vector<Seg> segs;
  double dmin = INFINITY, dmax = -INFINITY;
  for (const auto& f : figs_) {
    const auto& pose = f.pose[size_t(std::min<size_t>(size_t(t), f.pose.size() - 1))];
    for (size_t n = 0; n < pose.size(); ++n) {
      if (f.parent[n] < 0) continue;
      Seg g{0, 0, 0, 0, 0, &f};
      double d0, d1;
      px(pose[n], g.x0, g.y0, d0);
      px(pose[size_t(f.parent[n])], g.x1, g.y1, d1);
      g.depth = 0.5 * (d0 + d1);
      dmin = std::min(dmin, g.depth), dmax = std::max(dmax, g.depth);
      segs.push_back(g);
    }
  }
  std::sort(segs.begin(), segs.end(), [](const Seg& a, const Seg& b) { return a.depth < b.depth; });
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_width(cr, std::max(2.0, kBoneWidth * s));
  for (const auto& g : segs) {
    const double a = dmax > dmin ? 0.35 * (dmax - g.depth) / (dmax - dmin) : 0.0;  // 0 near, 0.35 far
    cairo_set_source_rgb(cr, g.f->r * (1 - a) + kBg[0] * a, g.f->g * (1 - a) + kBg[1] * a,
                         g.f->b * (1 - a) + kBg[2] * a);
    cairo_move_to(cr, g.x0, g.y0);
    cairo_line_to(cr, g.x1, g.y1);
    cairo_stroke(cr);
  }
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, std::max(11.0, h / 36));
  if (labels) {
    for (const auto& f : figs_) {
      if (f.label.empty()) continue;
      const auto& pose = f.pose[size_t(std::min<size_t>(size_t(t), f.pose.size() - 1))];
      double bx = 0, by = INFINITY, d;
      for (const auto& p : pose) {
        double X, Y;
        px(p, X, Y, d);
        if (Y < by) bx = X, by = Y;
      }
      cairo_text_extents_t e;
      cairo_text_extents(cr, f.label.c_str(), &e);
      cairo_set_source_rgb(cr, f.r, f.g, f.b);
      cairo_move_to(cr, bx - 0.5 * e.width, std::max(by - 14, y0 + e.height + 4));
      cairo_show_text(cr, f.label.c_str());
    }
    cairo_set_source_rgb(cr, 0.65, 0.68, 0.75);
    cairo_move_to(cr, x0 + 12, y0 + h - 12);
    cairo_show_text(cr, v.name.c_str());
  }
  cairo_restore(cr);
}

void MotionPainter::frame(cairo_t* cr, int t) const {
  cairo_set_source_rgb(cr, kBg[0], kBg[1], kBg[2]);
  cairo_paint(cr);
  const double w = 0.5 * width_;
  for (size_t i = 0; i < views_.size(); ++i) draw_view(cr, views_[i], t, double(i) * w, 0, w, height_, true);
  cairo_set_source_rgb(cr, 0.30, 0.33, 0.40);
  cairo_set_line_width(cr, 1);
  cairo_move_to(cr, w + 0.5, 0);
  cairo_line_to(cr, w + 0.5, height_);
  cairo_stroke(cr);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f s", double(t) / fps_);
  cairo_select_font_face(cr, "monospace", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, std::max(12.0, height_ / 30.0));
  cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
  cairo_move_to(cr, 14, 14 + std::max(12.0, height_ / 30.0));
  cairo_show_text(cr, buf);
}

void MotionPainter::cell(cairo_t* cr, int t, double x, double y, double w, double h) const {
  cairo_save(cr);
  cairo_rectangle(cr, x, y, w, h);
  cairo_set_source_rgb(cr, kBg[0], kBg[1], kBg[2]);
  cairo_fill(cr);
  cairo_restore(cr);
  draw_view(cr, views_[0], t, x, y, w, h, false);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.1f s", double(t) / fps_);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 13);
  cairo_set_source_rgb(cr, 0.85, 0.85, 0.85);
  cairo_move_to(cr, x + 8, y + 18);
  cairo_show_text(cr, buf);
}

}  // namespace gxl::app
