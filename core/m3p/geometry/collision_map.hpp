#pragma once
// Exact, fast collision queries for a disk robot among polygonal obstacles.
//
// Built once from a World; afterwards every query is const and touches only immutable data, so a
// CollisionMap is safe to share between threads. The map keeps a uniform grid over the bounds;
// each cell lists (CSR layout) the obstacle edges within `max_radius_m` of the cell, and whether the
// cell centre lies inside an obstacle. A disk query tests the edges of one cell (exact point-segment
// distances) and decides inside/outside from the precomputed centre status, which is exact whenever
// the disk radius exceeds the cell half-diagonal (the segment from the query point to the cell
// centre then cannot cross an edge); smaller radii fall back to exact point-in-polygon tests. Edges
// shared by two obstacles on opposite sides (the diagonals of a triangulated mesh) are interior to
// the obstacle union and are dropped.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "m3p/common/executor.hpp"
#include "m3p/geometry/world.hpp"

namespace m3p {

/// IsDiskFree for one radius answered ahead of time where the answer is certain, on a grid of
/// square cells over the map's bounds (CollisionMap::BuildFreeDiskGrid): a cell is marked when the
/// disk of radius + the cell's half diagonal (+ 1 micrometre for rounding) about its centre is
/// free, so every point of the cell has a free disk of the radius. CertainlyFree(p) true implies
/// IsDiskFree(p, radius_m()) true; false says nothing (ask IsDiskFree). A particle filter's motion
/// update asks it first: the same answers, without the edge distances of most particles.
class FreeDiskGrid {
 public:
  double radius_m() const { return radius_m_; }
  double cell_m() const { return cell_m_; }
  std::size_t cells() const { return free_.size(); }
  std::size_t free_cells() const { return free_cells_; }
  std::size_t bytes() const { return free_.size(); }
  bool CertainlyFree(const Vec2& p) const {
    // A point a rounding away from its cell is as near the neighbour's centre: the slack covers it.
    const double fx = std::floor((p.x() - x0_) * inv_cell_), fy = std::floor((p.y() - y0_) * inv_cell_);
    if (!(fx >= 0.0 && fy >= 0.0 && fx < nx_ && fy < ny_)) return false;
    return free_[static_cast<std::size_t>(fy) * static_cast<std::size_t>(nx_) + static_cast<std::size_t>(fx)] != 0;
  }

 private:
  friend class CollisionMap;
  double radius_m_ = 0.0, cell_m_ = 0.1, inv_cell_ = 10.0;
  double x0_ = 0.0, y0_ = 0.0;
  int nx_ = 0, ny_ = 0;
  std::size_t free_cells_ = 0;
  std::vector<std::uint8_t> free_;
};

class CollisionMap {
 public:
  struct Options {
    double cell_m = 0.5;        ///< grid cell size
    double max_radius_m = 1.5;  ///< largest disk radius (and clearance) any query may ask about
  };

  explicit CollisionMap(World world);
  CollisionMap(World world, Options options);

  const World& world() const { return world_; }
  const Bounds& bounds() const { return world_.bounds; }
  const std::vector<Segment>& edges() const { return edges_; }
  const Options& options() const { return options_; }

  /// True when the disk of `radius` (<= max_radius_m) centred at p lies inside the bounds and does
  /// not intersect (touch counts) any obstacle.
  bool IsDiskFree(const Vec2& p, double radius) const;

  /// True when the disk swept along segment ab (a capsule) is free; exact.
  bool IsCapsuleFree(const Vec2& a, const Vec2& b, double radius) const;

  /// True when p lies inside an obstacle (boundary included) or outside the bounds.
  bool IsPointBlocked(const Vec2& p) const;

  /// Distance from p to the nearest obstacle edge or bound, capped at max_radius_m; 0 when p is
  /// inside an obstacle or outside the bounds.
  double Clearance(const Vec2& p) const;

  /// The FreeDiskGrid of `radius` with cells of `cell_m`, grown (if need be) so that the grid has at
  /// most `max_cells` cells; radius + the half diagonal must stay within max_radius_m (cells that
  /// would need more are left unmarked).
  FreeDiskGrid BuildFreeDiskGrid(double radius, double cell_m, const Executor& executor = Serial(),
                                 std::size_t max_cells = std::size_t{1} << 20) const;

  /// Indices (into edges()) of the edges within `radius` of p; brute force, for precomputation.
  std::vector<int> EdgesWithin(const Vec2& p, double radius) const;

 private:
  int CellIndex(int ix, int iy) const { return iy * nx_ + ix; }
  bool CellOf(const Vec2& p, int* ix, int* iy) const;
  bool InsideObstacleExact(const Vec2& p, int cell) const;
  bool InsideObstacle(const Vec2& p, int cell, double known_free_radius) const;

  World world_;
  Options options_;
  std::vector<Segment> edges_;
  int nx_ = 0, ny_ = 0;
  std::vector<std::uint32_t> cell_begin_;   // CSR offsets, size nx*ny+1
  std::vector<std::uint32_t> cell_edges_;   // per cell, by distance from the cell centre
  std::vector<double> cell_edge_distance_;  // ... and those distances
  double half_diagonal_m_ = 0.0;
  static constexpr double kDistanceSlackM = 1e-9;  // rounding of the stored distances
  std::vector<std::uint8_t> centre_inside_;
  std::vector<std::uint32_t> cell_obstacle_begin_;  // CSR offsets, size nx*ny+1
  std::vector<std::uint32_t> cell_obstacles_;       // obstacles whose bounding box meets the cell
};

}  // namespace m3p
