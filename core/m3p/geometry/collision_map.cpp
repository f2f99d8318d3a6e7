#include "m3p/geometry/collision_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <tuple>

#include "m3p/common/error.hpp"

namespace m3p {

namespace {

// Key of an undirected edge with exactly equal endpoints (mesh diagonals share vertices exactly).
using EdgeKey = std::tuple<double, double, double, double>;

EdgeKey Key(const Vec2& a, const Vec2& b) {
  if (std::tie(a.x(), a.y()) < std::tie(b.x(), b.y())) return {a.x(), a.y(), b.x(), b.y()};
  return {b.x(), b.y(), a.x(), a.y()};
}

}  // namespace

CollisionMap::CollisionMap(World world) : CollisionMap(std::move(world), Options{}) {}

CollisionMap::CollisionMap(World world, Options options) : world_(std::move(world)), options_(options) {
  M3P_CHECK(options_.cell_m > 0.0 && options_.max_radius_m > 0.0, "CollisionMap: bad options");
  M3P_CHECK(world_.bounds.Width() > 0.0 && world_.bounds.Height() > 0.0, "CollisionMap: empty bounds");
  for (Polygon& poly : world_.obstacles) MakeCounterClockwise(&poly);

  // Collect edges; an undirected edge used once forwards and once backwards (by two CCW polygons)
  // separates two obstacles and is interior to their union.
  std::map<EdgeKey, std::pair<int, int>> uses;  // key -> (forward uses, backward uses)
  std::vector<std::pair<Segment, EdgeKey>> all;
  for (const Polygon& poly : world_.obstacles) {
    const std::size_t n = poly.vertices.size();
    for (std::size_t i = 0; i < n; ++i) {
      const Vec2& a = poly.vertices[i];
      const Vec2& b = poly.vertices[(i + 1) % n];
      if ((a - b).norm() == 0.0) continue;
      const EdgeKey k = Key(a, b);
      const bool forward = std::tie(a.x(), a.y()) < std::tie(b.x(), b.y());
      auto& u = uses[k];
      (forward ? u.first : u.second)++;
      all.push_back({Segment{a, b}, k});
    }
  }
  std::map<EdgeKey, bool> emitted;
  for (const auto& [seg, k] : all) {
    const auto& u = uses[k];
    if (u.first > 0 && u.second > 0) continue;  // interior edge
    if (emitted[k]) continue;                   // exact duplicate on the same side
    emitted[k] = true;
    edges_.push_back(seg);
  }

  const Bounds& b = world_.bounds;
  nx_ = std::max(1, static_cast<int>(std::ceil(b.Width() / options_.cell_m)));
  ny_ = std::max(1, static_cast<int>(std::ceil(b.Height() / options_.cell_m)));
  const double half_diag = 0.5 * std::sqrt(2.0) * options_.cell_m;
  half_diagonal_m_ = half_diag;
  // A quarter-cell of slack lets IsCapsuleFree sample the segment at quarter-cell steps.
  const double reach = options_.max_radius_m + half_diag + 0.25 * options_.cell_m;

  std::vector<std::vector<std::uint32_t>> lists(static_cast<std::size_t>(nx_) * ny_);
  for (std::size_t e = 0; e < edges_.size(); ++e) {
    const Segment& s = edges_[e];
    const int ix0 =
        std::max(0, static_cast<int>(std::floor((std::min(s.a.x(), s.b.x()) - reach - b.x_min) / options_.cell_m)));
    const int ix1 = std::min(
        nx_ - 1, static_cast<int>(std::floor((std::max(s.a.x(), s.b.x()) + reach - b.x_min) / options_.cell_m)));
    const int iy0 =
        std::max(0, static_cast<int>(std::floor((std::min(s.a.y(), s.b.y()) - reach - b.y_min) / options_.cell_m)));
    const int iy1 = std::min(
        ny_ - 1, static_cast<int>(std::floor((std::max(s.a.y(), s.b.y()) + reach - b.y_min) / options_.cell_m)));
    for (int iy = iy0; iy <= iy1; ++iy) {
      for (int ix = ix0; ix <= ix1; ++ix) {
        const Vec2 c(b.x_min + (ix + 0.5) * options_.cell_m, b.y_min + (iy + 0.5) * options_.cell_m);
        // Any point of the cell is within half_diag of its centre: this keeps every edge within
        // max_radius_m of some point of the cell.
        if (PointSegmentDistance(c, s.a, s.b) <= reach)
          lists[CellIndex(ix, iy)].push_back(static_cast<std::uint32_t>(e));
      }
    }
  }
  // Each cell's edges sorted by their distance from the cell centre (ties by index), with the
  // distances: a query near the centre stops at the first edge too far to matter.
  cell_begin_.resize(lists.size() + 1);
  cell_begin_[0] = 0;
  std::vector<std::pair<double, std::uint32_t>> sorted;
  for (std::size_t i = 0; i < lists.size(); ++i) {
    cell_begin_[i + 1] = cell_begin_[i] + static_cast<std::uint32_t>(lists[i].size());
    const int iy = static_cast<int>(i) / nx_, ix = static_cast<int>(i) % nx_;
    const Vec2 c(b.x_min + (ix + 0.5) * options_.cell_m, b.y_min + (iy + 0.5) * options_.cell_m);
    sorted.clear();
    for (std::uint32_t e : lists[i]) sorted.emplace_back(PointSegmentDistance(c, edges_[e].a, edges_[e].b), e);
    std::sort(sorted.begin(), sorted.end());
    for (const auto& [d, e] : sorted) {
      cell_edges_.push_back(e);
      cell_edge_distance_.push_back(d);
    }
  }
  // Per cell, the obstacles whose bounding box meets the cell: a point can only be inside those.
  // Built from each obstacle's box, so construction is linear in the covered area rather than
  // cells x obstacles (worlds of hundreds of rooms have thousands of wall pieces).
  std::vector<std::vector<std::uint32_t>> owners(lists.size());
  for (std::size_t o = 0; o < world_.obstacles.size(); ++o) {
    const std::vector<Vec2>& v = world_.obstacles[o].vertices;
    if (v.empty()) continue;
    Vec2 lo = v.front(), hi = v.front();
    for (const Vec2& q : v) {
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
    if (hi.x() < b.x_min || lo.x() > b.x_max || hi.y() < b.y_min || lo.y() > b.y_max) continue;
    const int ix0 = std::clamp(static_cast<int>(std::floor((lo.x() - b.x_min) / options_.cell_m)), 0, nx_ - 1);
    const int ix1 = std::clamp(static_cast<int>(std::floor((hi.x() - b.x_min) / options_.cell_m)), 0, nx_ - 1);
    const int iy0 = std::clamp(static_cast<int>(std::floor((lo.y() - b.y_min) / options_.cell_m)), 0, ny_ - 1);
    const int iy1 = std::clamp(static_cast<int>(std::floor((hi.y() - b.y_min) / options_.cell_m)), 0, ny_ - 1);
    for (int iy = iy0; iy <= iy1; ++iy)
      for (int ix = ix0; ix <= ix1; ++ix) owners[CellIndex(ix, iy)].push_back(static_cast<std::uint32_t>(o));
  }
  cell_obstacle_begin_.resize(owners.size() + 1);
  cell_obstacle_begin_[0] = 0;
  for (std::size_t i = 0; i < owners.size(); ++i) {
    cell_obstacle_begin_[i + 1] = cell_obstacle_begin_[i] + static_cast<std::uint32_t>(owners[i].size());
    cell_obstacles_.insert(cell_obstacles_.end(), owners[i].begin(), owners[i].end());
  }
  centre_inside_.resize(lists.size());
  for (int iy = 0; iy < ny_; ++iy)
    for (int ix = 0; ix < nx_; ++ix) {
      const Vec2 c(b.x_min + (ix + 0.5) * options_.cell_m, b.y_min + (iy + 0.5) * options_.cell_m);
      centre_inside_[CellIndex(ix, iy)] = InsideObstacleExact(c, CellIndex(ix, iy)) ? 1 : 0;
    }
}

bool CollisionMap::CellOf(const Vec2& p, int* ix, int* iy) const {
  const Bounds& b = world_.bounds;
  if (!(p.x() >= b.x_min && p.x() <= b.x_max && p.y() >= b.y_min && p.y() <= b.y_max)) return false;
  *ix = std::min(nx_ - 1, static_cast<int>((p.x() - b.x_min) / options_.cell_m));
  *iy = std::min(ny_ - 1, static_cast<int>((p.y() - b.y_min) / options_.cell_m));
  return true;
}

bool CollisionMap::InsideObstacleExact(const Vec2& p, int cell) const {
  // Only obstacles whose bounding box meets p's cell can contain p (p lies in the cell).
  for (std::uint32_t k = cell_obstacle_begin_[cell]; k < cell_obstacle_begin_[cell + 1]; ++k)
    if (world_.obstacles[cell_obstacles_[k]].Contains(p)) return true;
  return false;
}

bool CollisionMap::InsideObstacle(const Vec2& p, int cell, double known_free_radius) const {
  // If no edge lies within known_free_radius of p and the cell centre is closer than that, the
  // segment p -> centre crosses no edge, so p shares the centre's status.
  const int iy = cell / nx_, ix = cell % nx_;
  const Vec2 c(world_.bounds.x_min + (ix + 0.5) * options_.cell_m, world_.bounds.y_min + (iy + 0.5) * options_.cell_m);
  if ((p - c).norm() < known_free_radius) return centre_inside_[cell] != 0;
  return InsideObstacleExact(p, cell);
}

bool CollisionMap::IsDiskFree(const Vec2& p, double radius) const {
  M3P_CHECK(radius <= options_.max_radius_m, "CollisionMap::IsDiskFree: radius above max_radius_m");
  const Bounds& b = world_.bounds;
  if (p.x() - radius < b.x_min || p.x() + radius > b.x_max || p.y() - radius < b.y_min || p.y() + radius > b.y_max)
    return false;
  int ix, iy;
  if (!CellOf(p, &ix, &iy)) return false;
  const int cell = CellIndex(ix, iy);
  // An edge within `radius` of p is within radius + half a diagonal of the cell centre.
  const double reach = radius + half_diagonal_m_ + kDistanceSlackM;
  for (std::uint32_t k = cell_begin_[cell]; k < cell_begin_[cell + 1] && cell_edge_distance_[k] <= reach; ++k) {
    const Segment& s = edges_[cell_edges_[k]];
    if (PointSegmentDistance(p, s.a, s.b) <= radius) return false;
  }
  return !InsideObstacle(p, cell, radius);
}

FreeDiskGrid CollisionMap::BuildFreeDiskGrid(double radius, double cell_m, const Executor& ex,
                                             std::size_t max_cells) const {
  M3P_CHECK(cell_m > 0.0 && max_cells > 0 && radius >= 0.0,
            "BuildFreeDiskGrid: the cell size and the cell bound must be positive, the radius non-negative");
  FreeDiskGrid g;
  g.radius_m_ = radius;
  const CellGrid layout = FitCellGrid(world_.bounds, cell_m, max_cells);
  g.cell_m_ = layout.cell_m;
  g.x0_ = layout.x0;
  g.y0_ = layout.y0;
  g.nx_ = layout.nx;
  g.ny_ = layout.ny;
  // Every point p of a cell is within the half diagonal of its centre c, so p's disk of `radius`
  // lies in c's disk of `grown`: free when that one is (the micrometre covers the rounding of p's
  // cell and of the distances).
  g.inv_cell_ = 1.0 / g.cell_m_;
  const double grown = radius + 0.5 * std::sqrt(2.0) * g.cell_m_ + 1e-6;
  g.free_.assign(static_cast<std::size_t>(g.nx_) * static_cast<std::size_t>(g.ny_), 0);
  if (grown > options_.max_radius_m) return g;
  std::vector<std::size_t> row_free(static_cast<std::size_t>(g.ny_), 0);
  ex.ForRange(static_cast<std::size_t>(g.ny_), 1, [&](std::size_t r0, std::size_t r1) {
    for (std::size_t iy = r0; iy < r1; ++iy) {
      for (int ix = 0; ix < g.nx_; ++ix) {
        const Vec2 c(g.x0_ + (ix + 0.5) * g.cell_m_, g.y0_ + (static_cast<double>(iy) + 0.5) * g.cell_m_);
        const bool free = IsDiskFree(c, grown);
        g.free_[iy * static_cast<std::size_t>(g.nx_) + static_cast<std::size_t>(ix)] = free ? 1 : 0;
        row_free[iy] += free;
      }
    }
  });
  for (std::size_t n : row_free) g.free_cells_ += n;
  return g;
}

bool CollisionMap::IsPointBlocked(const Vec2& p) const {
  int ix, iy;
  if (!CellOf(p, &ix, &iy)) return true;
  const int cell = CellIndex(ix, iy);
  double nearest = options_.max_radius_m;
  for (std::uint32_t k = cell_begin_[cell]; k < cell_begin_[cell + 1]; ++k) {
    const Segment& s = edges_[cell_edges_[k]];
    nearest = std::min(nearest, PointSegmentDistance(p, s.a, s.b));
  }
  if (nearest <= 0.0) return true;
  return InsideObstacle(p, cell, nearest);
}

double CollisionMap::Clearance(const Vec2& p) const {
  int ix, iy;
  if (!CellOf(p, &ix, &iy)) return 0.0;
  const Bounds& b = world_.bounds;
  double d = std::min({options_.max_radius_m, p.x() - b.x_min, b.x_max - p.x(), p.y() - b.y_min, b.y_max - p.y()});
  const int cell = CellIndex(ix, iy);
  double nearest_edge = options_.max_radius_m;
  for (std::uint32_t k = cell_begin_[cell]; k < cell_begin_[cell + 1]; ++k) {
    const Segment& s = edges_[cell_edges_[k]];
    nearest_edge = std::min(nearest_edge, PointSegmentDistance(p, s.a, s.b));
  }
  if (nearest_edge <= 0.0 || InsideObstacle(p, cell, nearest_edge)) return 0.0;
  return std::min(d, nearest_edge);
}

bool CollisionMap::IsCapsuleFree(const Vec2& a, const Vec2& b, double radius) const {
  if (!IsDiskFree(a, radius) || !IsDiskFree(b, radius)) return false;
  // The bounds are convex, so the end disks being inside keeps the whole capsule inside. With both
  // ends outside every obstacle, the capsule is free iff no edge comes within `radius` of ab.
  // Walk the cells the segment crosses (a grid traversal, both ends inside the bounds): every point
  // p of ab lies in a visited cell, and an edge within `radius` of p is within radius + half a
  // diagonal of that cell's centre, so each cell's edges beyond that distance can be skipped.
  const Bounds& bd = world_.bounds;
  const double reach = radius + half_diagonal_m_ + kDistanceSlackM;
  const double inv = 1.0 / options_.cell_m;
  const double fx = (a.x() - bd.x_min) * inv, fy = (a.y() - bd.y_min) * inv;
  const double gx = (b.x() - bd.x_min) * inv, gy = (b.y() - bd.y_min) * inv;
  int ix = std::clamp(static_cast<int>(fx), 0, nx_ - 1), iy = std::clamp(static_cast<int>(fy), 0, ny_ - 1);
  const int jx = std::clamp(static_cast<int>(gx), 0, nx_ - 1), jy = std::clamp(static_cast<int>(gy), 0, ny_ - 1);
  const double dx = gx - fx, dy = gy - fy;
  const int sx = dx > 0 ? 1 : -1, sy = dy > 0 ? 1 : -1;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  // Parameter t in [0, 1] along ab at which the walk crosses the next vertical / horizontal line.
  double t_x = dx != 0.0 ? ((sx > 0 ? ix + 1 : ix) - fx) / dx : kInf;
  double t_y = dy != 0.0 ? ((sy > 0 ? iy + 1 : iy) - fy) / dy : kInf;
  const double step_x = dx != 0.0 ? sx / dx : kInf, step_y = dy != 0.0 ? sy / dy : kInf;
  for (int guard = 0; guard <= nx_ + ny_ + 2; ++guard) {
    const int cell = CellIndex(ix, iy);
    for (std::uint32_t k = cell_begin_[cell]; k < cell_begin_[cell + 1] && cell_edge_distance_[k] <= reach; ++k) {
      const Segment& s = edges_[cell_edges_[k]];
      if (SegmentSegmentDistance(a, b, s.a, s.b) <= radius) return false;
    }
    if (ix == jx && iy == jy) break;
    // Step into the neighbour the segment enters next (both when it passes a corner exactly).
    if (t_x < t_y) {
      ix += sx;
      t_x += step_x;
    } else if (t_y < t_x) {
      iy += sy;
      t_y += step_y;
    } else {
      // Through a corner: the two side cells hold only the corner point, which the diagonal cell
      // shares, so stepping diagonally still visits a cell containing every point of ab.
      ix += sx;
      iy += sy;
      t_x += step_x;
      t_y += step_y;
    }
    if (ix < 0 || ix >= nx_ || iy < 0 || iy >= ny_) break;  // rounding at the far end
  }
  return true;
}

std::vector<int> CollisionMap::EdgesWithin(const Vec2& p, double radius) const {
  std::vector<int> out;
  // The point of an edge closest to p lies in the box p +- radius, hence in one of the box's cells,
  // and every cell lists each edge that comes within half a cell diagonal of its centre (and more):
  // the edges listed by the box's cells are a superset, which the exact test filters. When the box
  // leaves the grid (edges beyond the bounds), all edges are tested.
  const Bounds& b = world_.bounds;
  const bool inside =
      p.x() - radius >= b.x_min && p.x() + radius <= b.x_max && p.y() - radius >= b.y_min && p.y() + radius <= b.y_max;
  if (!inside) {
    for (std::size_t e = 0; e < edges_.size(); ++e)
      if (PointSegmentDistance(p, edges_[e].a, edges_[e].b) <= radius) out.push_back(static_cast<int>(e));
    return out;
  }
  const int ix0 = std::clamp(static_cast<int>(std::floor((p.x() - radius - b.x_min) / options_.cell_m)), 0, nx_ - 1);
  const int ix1 = std::clamp(static_cast<int>(std::floor((p.x() + radius - b.x_min) / options_.cell_m)), 0, nx_ - 1);
  const int iy0 = std::clamp(static_cast<int>(std::floor((p.y() - radius - b.y_min) / options_.cell_m)), 0, ny_ - 1);
  const int iy1 = std::clamp(static_cast<int>(std::floor((p.y() + radius - b.y_min) / options_.cell_m)), 0, ny_ - 1);
  for (int iy = iy0; iy <= iy1; ++iy)
    for (int ix = ix0; ix <= ix1; ++ix) {
      const int cell = CellIndex(ix, iy);
      for (std::uint32_t k = cell_begin_[cell]; k < cell_begin_[cell + 1]; ++k)
        out.push_back(static_cast<int>(cell_edges_[k]));
    }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  out.erase(std::remove_if(out.begin(), out.end(),
                           [&](int e) { return PointSegmentDistance(p, edges_[e].a, edges_[e].b) > radius; }),
            out.end());
  return out;
}

}  // namespace m3p
