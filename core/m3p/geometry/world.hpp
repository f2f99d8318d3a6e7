#pragma once
// The static world: a rectangular workspace and polygonal obstacles (their footprints).

#include <cstddef>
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

/// A grid of square cells over a world's bounds, for tables precomputed per cell (the particle
/// filter's visibility and free-disk grids): cells of the requested size, grown so that the grid has
/// at most `max_cells` cells (FitCellGrid).
struct CellGrid {
  double cell_m = 0.0;
  double x0 = 0.0, y0 = 0.0;  ///< the bounds' lower corner
  int nx = 1, ny = 1;
};
/// The CellGrid over `b` with cells of `cell_m` (> 0), grown by 1% steps until nx x ny <= max_cells.
CellGrid FitCellGrid(const Bounds& b, double cell_m, std::size_t max_cells);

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
