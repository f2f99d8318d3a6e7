#pragma once
// The static world: a rectangular workspace and polygonal obstacles (their footprints).

#include <string>
#include <vector>

#include "m3p/common/types.hpp"

namespace m3p {

struct Bounds {
  double x_min = 0.0, x_max = 0.0, y_min = 0.0, y_max = 0.0;  ///< [m]
  double Width() const { return x_max - x_min; }
  double Height() const { return y_max - y_min; }
  bool Contains(const Vec2& p) const { return p.x() >= x_min && p.x() <= x_max && p.y() >= y_min && p.y() <= y_max; }
};

/// A simple polygon (no self-intersections), stored counter-clockwise.
struct Polygon {
  std::string name;
  std::vector<Vec2> vertices;

  double SignedArea() const;
  /// Exact point-in-polygon (crossing number); points on the boundary count as inside.
  bool Contains(const Vec2& p) const;
};

/// Makes the polygon counter-clockwise (reverses it when its signed area is negative).
void MakeCounterClockwise(Polygon* polygon);

struct World {
  Bounds bounds;
  std::vector<Polygon> obstacles;
};

struct Segment {
  Vec2 a, b;
};

/// Euclidean distance from point p to segment ab.
double PointSegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b);
/// True when closed segments pq and ab intersect (touching counts).
bool SegmentsIntersect(const Vec2& p, const Vec2& q, const Vec2& a, const Vec2& b);
/// Distance between segments pq and ab (0 when they intersect).
double SegmentSegmentDistance(const Vec2& p, const Vec2& q, const Vec2& a, const Vec2& b);

}  // namespace m3p
