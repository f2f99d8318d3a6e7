#include "m3p/render/painter.hpp"

#include <cairo.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "m3p/common/error.hpp"
#include "m3p/common/output_file.hpp"

namespace m3p {

namespace {

// Distinct colours for look-alike landmark IDs (cycled by ID).
Rgba IdColor(int id) {
  static const Rgba kPalette[] = {{0.90, 0.10, 0.10}, {0.95, 0.50, 0.05}, {0.60, 0.35, 0.10}, {0.85, 0.10, 0.60},
                                  {0.50, 0.10, 0.80}, {0.10, 0.35, 0.85}, {0.05, 0.60, 0.60}, {0.45, 0.45, 0.10}};
  return kPalette[static_cast<unsigned>(id * 7 + id / 3) % (sizeof kPalette / sizeof kPalette[0])];
}

}  // namespace

struct Painter::Impl {
  const Scenario* scenario;
  double scale;
  double x0, y0, x1, y1;  // world extent drawn [m]
  // Layout: title and caption above the map, the legend in a band below it.
  double margin_px = 40, top_px = 84, bottom_px = 64;
  int width = 0, height = 0;
  cairo_surface_t* surface = nullptr;
  cairo_t* cr = nullptr;
  std::map<int, int> id_count;

  double Px(double x) const { return margin_px + (x - x0) * scale; }
  double Py(double y) const { return top_px + (y1 - y) * scale; }
  void SetColor(Rgba c) { cairo_set_source_rgba(cr, c.r, c.g, c.b, c.a); }
  void Release() {
    if (cr) cairo_destroy(cr);
    if (surface) cairo_surface_destroy(surface);
    cr = nullptr;
    surface = nullptr;
  }
};

Painter::Painter(const Scenario& scenario, double px_per_m) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.scenario = &scenario;
  m.scale = px_per_m;
  const Bounds& b = scenario.world.bounds;
  m.x0 = b.x_min;
  m.x1 = b.x_max;
  m.y0 = b.y_min;
  m.y1 = b.y_max;
  for (const Polygon& p : scenario.world.obstacles)
    for (const Vec2& v : p.vertices) {
      m.x0 = std::min(m.x0, v.x());
      m.x1 = std::max(m.x1, v.x());
      m.y0 = std::min(m.y0, v.y());
      m.y1 = std::max(m.y1, v.y());
    }
  m.width = static_cast<int>(2 * m.margin_px + (m.x1 - m.x0) * m.scale);
  m.height = static_cast<int>(m.top_px + m.bottom_px + (m.y1 - m.y0) * m.scale);
  for (const Landmark& l : scenario.landmarks) ++m.id_count[l.id];
}

Painter::~Painter() { impl_->Release(); }

void Painter::Begin(const std::string& title) {
  Impl& m = *impl_;
  m.Release();
  m.surface = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, m.width, m.height);
  m.cr = cairo_create(m.surface);
  cairo_t* cr = m.cr;
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  // Workspace bounds.
  const Bounds& b = m.scenario->world.bounds;
  cairo_set_source_rgb(cr, 0.97, 0.97, 0.97);
  cairo_rectangle(cr, m.Px(b.x_min), m.Py(b.y_max), b.Width() * m.scale, b.Height() * m.scale);
  cairo_fill(cr);
  // Obstacles.
  for (const Polygon& p : m.scenario->world.obstacles) {
    if (p.vertices.size() < 3) continue;
    cairo_move_to(cr, m.Px(p.vertices[0].x()), m.Py(p.vertices[0].y()));
    for (std::size_t i = 1; i < p.vertices.size(); ++i)
      cairo_line_to(cr, m.Px(p.vertices[i].x()), m.Py(p.vertices[i].y()));
    cairo_close_path(cr);
    cairo_set_source_rgb(cr, 0.55, 0.55, 0.58);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.45, 0.45, 0.48);
    cairo_set_line_width(cr, 0.5);
    cairo_stroke(cr);
  }
  // Landmarks.
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 8.0);
  for (const Landmark& l : m.scenario->landmarks) {
    const bool unique = m.id_count[l.id] == 1;
    const double x = m.Px(l.position.x()), y = m.Py(l.position.y());
    if (unique) {
      cairo_rectangle(cr, x - 3.5, y - 3.5, 7, 7);
      cairo_set_source_rgb(cr, 0.1, 0.65, 0.2);
      cairo_fill(cr);
    } else {
      cairo_new_path(cr);
      cairo_arc(cr, x, y, 2.8, 0, 2 * kPi);
      m.SetColor(IdColor(l.id));
      cairo_fill(cr);
    }
    cairo_move_to(cr, x + 3.5, y - 3.0);
    cairo_set_source_rgba(cr, 0.15, 0.15, 0.15, 0.85);
    cairo_show_text(cr, std::to_string(l.id).c_str());
  }
  // Title.
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, 15.0);
  cairo_move_to(cr, m.margin_px, 24);
  cairo_show_text(cr, title.c_str());
}

void Painter::Caption(const std::vector<std::string>& lines) {
  Impl& m = *impl_;
  cairo_t* cr = m.cr;
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 11.0);
  cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
  double y = 42;
  for (const std::string& line : lines) {
    cairo_move_to(cr, m.margin_px, y);
    cairo_show_text(cr, line.c_str());
    y += 14;
  }
}

void Painter::DrawRoadmap(const FirmRoadmap& roadmap, bool edges) {
  Impl& m = *impl_;
  cairo_t* cr = m.cr;
  if (edges) {
    cairo_set_line_width(cr, 0.6);
    cairo_set_source_rgba(cr, 0.2, 0.6, 0.75, 0.25);
    for (const FirmEdge& e : roadmap.edges) {
      const Pose& a = roadmap.nodes[e.from].pose;
      const Pose& b = roadmap.nodes[e.to].pose;
      cairo_move_to(cr, m.Px(a.x()), m.Py(a.y()));
      cairo_line_to(cr, m.Px(b.x()), m.Py(b.y()));
      cairo_stroke(cr);
    }
  }
  for (const FirmNode& n : roadmap.nodes) {
    cairo_new_path(cr);
    cairo_arc(cr, m.Px(n.pose.x()), m.Py(n.pose.y()), 3.2, 0, 2 * kPi);
    if (n.observable) {
      m.SetColor(colors::kRoadmap);
    } else {
      cairo_set_source_rgba(cr, 0.7, 0.7, 0.7, 1.0);
    }
    cairo_fill(cr);
  }
}

void Painter::DrawNodePath(const FirmRoadmap& roadmap, const std::vector<int>& nodes, Rgba color, double width_px) {
  std::vector<Pose> poses;
  for (int n : nodes) poses.push_back(roadmap.nodes[n].pose);
  DrawPolyline(poses, color, width_px);
}

void Painter::DrawPolyline(const std::vector<Pose>& waypoints, Rgba color, double width_px, bool dashed) {
  Impl& m = *impl_;
  if (waypoints.size() < 2) return;
  cairo_t* cr = m.cr;
  cairo_set_line_width(cr, width_px);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  if (dashed) {
    const double d[] = {6.0, 4.0};
    cairo_set_dash(cr, d, 2, 0);
  }
  m.SetColor(color);
  cairo_new_path(cr);
  cairo_move_to(cr, m.Px(waypoints[0].x()), m.Py(waypoints[0].y()));
  for (std::size_t i = 1; i < waypoints.size(); ++i) cairo_line_to(cr, m.Px(waypoints[i].x()), m.Py(waypoints[i].y()));
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0);
}

void Painter::DrawPath(const std::vector<Pose>& poses, Rgba color, double width_px, bool dashed) {
  // Break the path where it jumps (a kidnapping), so no line is drawn through walls.
  std::vector<Pose> piece;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (!piece.empty() && (Position(poses[i]) - Position(piece.back())).norm() > 0.5) {
      DrawPolyline(piece, color, width_px, dashed);
      piece.clear();
    }
    piece.push_back(poses[i]);
  }
  DrawPolyline(piece, color, width_px, dashed);
}

void Painter::DrawRobot(const Pose& pose, Rgba fill, Rgba outline) {
  Impl& m = *impl_;
  cairo_t* cr = m.cr;
  const double r = m.scenario->robot_radius_m * m.scale;
  const double x = m.Px(pose.x()), y = m.Py(pose.y());
  cairo_new_path(cr);
  cairo_arc(cr, x, y, r, 0, 2 * kPi);
  m.SetColor(fill);
  cairo_fill_preserve(cr);
  m.SetColor(outline);
  cairo_set_line_width(cr, 2.0);
  cairo_stroke(cr);
  cairo_move_to(cr, x, y);
  cairo_line_to(cr, x + r * std::cos(pose[2]), y - r * std::sin(pose[2]));
  cairo_stroke(cr);
}

void Painter::DrawCovariance(const Gaussian& g, Rgba color, double min_px) {
  Impl& m = *impl_;
  cairo_t* cr = m.cr;
  Eigen::SelfAdjointEigenSolver<Mat2> es(g.cov.topLeftCorner<2, 2>());
  const Vec2 ev = es.eigenvalues().cwiseMax(0.0);
  const Vec2 major = es.eigenvectors().col(1);
  const double a = std::max(0.5 * min_px, 3.0 * std::sqrt(ev[1]) * m.scale);
  const double b = std::max(0.5 * min_px, 3.0 * std::sqrt(ev[0]) * m.scale);
  cairo_save(cr);
  cairo_translate(cr, m.Px(g.mean.x()), m.Py(g.mean.y()));
  cairo_rotate(cr, -std::atan2(major.y(), major.x()));
  cairo_scale(cr, a, b);
  cairo_new_path(cr);
  cairo_arc(cr, 0, 0, 1, 0, 2 * kPi);
  cairo_restore(cr);
  m.SetColor(color);
  cairo_set_line_width(cr, 1.5);
  cairo_stroke(cr);
}

void Painter::DrawBelief(const GaussianMixture& belief, Rgba color) {
  Impl& m = *impl_;
  cairo_t* cr = m.cr;
  for (const Mode& mode : belief.modes()) {
    DrawRobot(mode.g.mean, Rgba{color.r, color.g, color.b, 0.35}, color);
    DrawCovariance(mode.g, color, 10.0);
    char label[64];
    std::snprintf(label, sizeof label, "m%d  w=%.2f", mode.label, mode.weight);
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
    cairo_set_font_size(cr, 11.0);
    cairo_set_source_rgb(cr, 0.6, 0.05, 0.05);
    cairo_move_to(cr, m.Px(mode.g.mean.x()) + 12, m.Py(mode.g.mean.y()) + 4);
    cairo_show_text(cr, label);
  }
}

void Painter::DrawMarker(const Vec2& p, Rgba color, double size_px, const std::string& label) {
  Impl& m = *impl_;
  cairo_t* cr = m.cr;
  const double x = m.Px(p.x()), y = m.Py(p.y());
  cairo_new_path(cr);
  cairo_move_to(cr, x - size_px, y - size_px);
  cairo_line_to(cr, x + size_px, y + size_px);
  cairo_move_to(cr, x - size_px, y + size_px);
  cairo_line_to(cr, x + size_px, y - size_px);
  m.SetColor(color);
  cairo_set_line_width(cr, 2.5);
  cairo_stroke(cr);
  if (!label.empty()) {
    cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
    cairo_set_font_size(cr, 13.0);
    cairo_move_to(cr, x + size_px + 3, y - size_px);
    cairo_show_text(cr, label.c_str());
  }
}

void Painter::Legend(const std::vector<std::pair<Rgba, std::string>>& rows) {
  Impl& m = *impl_;
  cairo_t* cr = m.cr;
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 11.0);
  // Two columns in the band below the map.
  const double column = 0.5 * (m.width - 2 * m.margin_px);
  const double top = m.height - m.bottom_px + 14;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const double x = m.margin_px + column * static_cast<double>(i % 2);
    const double y = top + 18.0 * static_cast<double>(i / 2);
    cairo_new_path(cr);
    cairo_rectangle(cr, x, y - 8, 18, 8);
    m.SetColor(rows[i].first);
    cairo_fill(cr);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    cairo_move_to(cr, x + 24, y);
    cairo_show_text(cr, rows[i].second.c_str());
  }
}

void Painter::Save(const std::string& path) {
  Impl& m = *impl_;
  M3P_CHECK(m.surface != nullptr, "Painter::Save before Begin");
  cairo_surface_flush(m.surface);
  // Encoded in memory, then written atomically: a picture is either complete or absent, never truncated.
  std::string png;
  const cairo_status_t st = cairo_surface_write_to_png_stream(
      m.surface,
      [](void* closure, const unsigned char* data, unsigned int length) {
        static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
        return CAIRO_STATUS_SUCCESS;
      },
      &png);
  if (st != CAIRO_STATUS_SUCCESS)
    throw InputError(path, "--render", std::string("cannot encode the picture: ") + cairo_status_to_string(st));
  WriteFileAtomically(path, png, "--render");
}

}  // namespace m3p
