#include "m3p/geometry/world.hpp"

#include <algorithm>
#include <cmath>

namespace m3p {

double Polygon::SignedArea() const {
  double a = 0.0;
  const std::size_t n = vertices.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2& p = vertices[i];
    const Vec2& q = vertices[(i + 1) % n];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * a;
}

bool Polygon::Contains(const Vec2& p) const {
  const std::size_t n = vertices.size();
  if (n < 3) return false;
  bool inside = false;
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2& a = vertices[i];
    const Vec2& b = vertices[j];
    if (PointSegmentDistance(p, a, b) <= 1e-12) return true;  // on the boundary
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x_cross = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (p.x() < x_cross) inside = !inside;
    }
  }
  return inside;
}

void MakeCounterClockwise(Polygon* polygon) {
  if (polygon->SignedArea() < 0.0) std::reverse(polygon->vertices.begin(), polygon->vertices.end());
}

CellGrid FitCellGrid(const Bounds& b, double cell_m, std::size_t max_cells) {
  CellGrid g;
  const double area = std::max(b.Width(), cell_m) * std::max(b.Height(), cell_m);
  g.cell_m = std::max(cell_m, std::sqrt(area / static_cast<double>(max_cells)) * 1.0001);
  g.x0 = b.x_min;
  g.y0 = b.y_min;
  for (;;) {
    g.nx = std::max(1, static_cast<int>(std::ceil(b.Width() / g.cell_m)));
    g.ny = std::max(1, static_cast<int>(std::ceil(b.Height() / g.cell_m)));
    if (static_cast<std::size_t>(g.nx) * static_cast<std::size_t>(g.ny) <= max_cells) break;
    g.cell_m *= 1.01;
  }
  return g;
}

double PointSegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0.0 ? (p - a).dot(ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (a + t * ab - p).norm();
}

namespace {
double Cross(const Vec2& o, const Vec2& a, const Vec2& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}
bool OnSegment(const Vec2& p, const Vec2& q, const Vec2& r) {  // r collinear with pq: within its box?
  return std::min(p.x(), q.x()) <= r.x() && r.x() <= std::max(p.x(), q.x()) && std::min(p.y(), q.y()) <= r.y() &&
         r.y() <= std::max(p.y(), q.y());
}
}  // namespace

bool SegmentsIntersect(const Vec2& p, const Vec2& q, const Vec2& a, const Vec2& b) {
  const double d1 = Cross(a, b, p);
  const double d2 = Cross(a, b, q);
  const double d3 = Cross(p, q, a);
  const double d4 = Cross(p, q, b);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0))) return true;
  if (d1 == 0 && OnSegment(a, b, p)) return true;
  if (d2 == 0 && OnSegment(a, b, q)) return true;
  if (d3 == 0 && OnSegment(p, q, a)) return true;
  if (d4 == 0 && OnSegment(p, q, b)) return true;
  return false;
}

double SegmentSegmentDistance(const Vec2& p, const Vec2& q, const Vec2& a, const Vec2& b) {
  if (SegmentsIntersect(p, q, a, b)) return 0.0;
  return std::min(std::min(PointSegmentDistance(p, a, b), PointSegmentDistance(q, a, b)),
                  std::min(PointSegmentDistance(a, p, q), PointSegmentDistance(b, p, q)));
}

}  // namespace m3p
