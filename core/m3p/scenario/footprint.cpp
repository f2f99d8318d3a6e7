// The setup footprint of a scenario (what its collision grid, landmark hash, occluder lists and Algorithm 1
// lattice will cost) estimated before anything is allocated, and the geometry fingerprint saved roadmaps
// carry. The estimates replay the loop bounds of CollisionMap's and LandmarkSensor's constructors and of
// SampleLatticePoses in floating point, so that an absurd scenario gives a large number, not an overflow.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>

#include "m3p/belief/initial_belief.hpp"
#include "m3p/belief/measurement_update.hpp"
#include "m3p/common/error.hpp"
#include "m3p/common/format.hpp"
#include "m3p/common/limits.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/scenario/scenario.hpp"

namespace m3p {

namespace {

std::string Count(double v) {
  char buf[64];
  if (v < 1e7)
    std::snprintf(buf, sizeof(buf), "%.0f", v);
  else
    std::snprintf(buf, sizeof(buf), "%.3g", v);
  return buf;
}

/// Cells of a grid of `cell` over `extent` as the constructors compute them (ceil, at least 1).
double Cells(double extent, double cell) { return std::max(1.0, std::ceil(extent / cell)); }

}  // namespace

FootprintParams DefaultFootprintParams() {
  FootprintParams p;
  p.collision_cell_m = CollisionMap::Options{}.cell_m;
  p.collision_max_radius_m = CollisionMap::Options{}.max_radius_m;
  p.landmark_margin_m = MeasurementUpdateParams{}.margin_max_m;
  p.lattice_spacing_m = InitialBeliefParams{}.spacing_m;
  p.lattice_heading_step_rad = InitialBeliefParams{}.heading_step_rad;
  return p;
}

SetupFootprint EstimateSetupFootprint(const Scenario& s, const FootprintParams& p) {
  SetupFootprint f;
  const Bounds& b = s.world.bounds;
  const double cell = p.collision_cell_m;
  const double nx = Cells(b.Width(), cell), ny = Cells(b.Height(), cell);
  f.collision_cells = nx * ny;

  // CollisionMap: every edge visits the cells of its bounding box grown by the reach, clipped to the grid,
  // and is listed in those within reach; every obstacle is listed in the cells of its bounding box, and
  // each cell centre is tested against the obstacles listed there (all their vertices, at worst).
  const double reach = p.collision_max_radius_m + 0.5 * std::sqrt(2.0) * cell + 0.25 * cell;
  auto box_cells = [&](double x0, double x1, double y0, double y1) {
    const double ix0 = std::max(0.0, std::floor((x0 - b.x_min) / cell));
    const double ix1 = std::min(nx - 1, std::floor((x1 - b.x_min) / cell));
    const double iy0 = std::max(0.0, std::floor((y0 - b.y_min) / cell));
    const double iy1 = std::min(ny - 1, std::floor((y1 - b.y_min) / cell));
    return (ix1 >= ix0 && iy1 >= iy0) ? (ix1 - ix0 + 1) * (iy1 - iy0 + 1) : 0.0;
  };
  double edges = 0.0, edge_cell_tests = 0.0, owner_entries = 0.0, centre_tests = 0.0;
  for (const Polygon& polygon : s.world.obstacles) {
    const std::size_t n = polygon.vertices.size();
    if (n == 0) continue;
    Vec2 lo = polygon.vertices.front(), hi = lo;
    for (std::size_t i = 0; i < n; ++i) {
      const Vec2& a = polygon.vertices[i];
      const Vec2& c = polygon.vertices[(i + 1) % n];
      lo = lo.cwiseMin(a);
      hi = hi.cwiseMax(a);
      edges += 1.0;
      edge_cell_tests += box_cells(std::min(a.x(), c.x()) - reach, std::max(a.x(), c.x()) + reach,
                                   std::min(a.y(), c.y()) - reach, std::max(a.y(), c.y()) + reach);
    }
    const double owned = box_cells(lo.x(), hi.x(), lo.y(), hi.y());
    owner_entries += owned;
    centre_tests += owned * static_cast<double>(n);
  }
  f.collision_tests = edge_cell_tests + centre_tests;
  f.collision_list_entries = edge_cell_tests + owner_entries;

  // LandmarkSensor: a hash of cells range + margin over the bounds grown by one cell on each side (+1),
  // and each landmark's occluders found by a brute-force pass over all edges.
  const double lcell = s.sensor.range_m + p.landmark_margin_m;
  f.landmark_cells =
      (std::ceil((b.Width() + 2 * lcell) / lcell) + 1) * (std::ceil((b.Height() + 2 * lcell) / lcell) + 1);
  f.occluder_tests = static_cast<double>(s.landmarks.size()) * edges;

  // SampleLatticePoses: x and y from the bound plus an offset in [0, spacing), round(2 pi / step) headings.
  const double spacing = p.lattice_spacing_m;
  const double headings = std::max(1.0, std::round(2.0 * kPi / p.lattice_heading_step_rad));
  f.lattice_poses = (std::floor(b.Width() / spacing) + 1) * (std::floor(b.Height() / spacing) + 1) * headings;
  return f;
}

void CheckSetupFootprint(const Scenario& s, const FootprintParams& p) {
  auto fail = [&](const std::string& field, const std::string& expected) {
    throw InputError(s.source, field, expected);
  };
  if (!(p.collision_cell_m > 0 && p.lattice_spacing_m > 0 && p.lattice_heading_step_rad > 0))
    throw InvariantError("CheckSetupFootprint: non-positive grid parameters");
  const SetupFootprint f = EstimateSetupFootprint(s, p);
  const Bounds& b = s.world.bounds;
  std::string bounds = "[";
  bounds += Num(b.x_min) + ", " + Num(b.x_max) + "] x [" + Num(b.y_min) + ", " + Num(b.y_max) + "] (" +
            Num(b.Width() * b.Height()) + " m^2)";
  // !(x <= limit) also refuses NaN.
  if (!(f.collision_cells <= limits::kMaxGridCells))
    fail("world.bounds", "expected at most " + Count(limits::kMaxGridCells) + " collision-grid cells of " +
                             Num(p.collision_cell_m) + " m (about " +
                             Count(limits::kMaxGridCells * p.collision_cell_m * p.collision_cell_m) + " m^2), got " +
                             Count(f.collision_cells) + " for the bounds " + bounds);
  if (!(f.lattice_poses <= limits::kMaxLatticePoses))
    fail("world.bounds", "expected at most " + Count(limits::kMaxLatticePoses) +
                             " poses in Algorithm 1's lattice (spacing " + Num(p.lattice_spacing_m) + " m, " +
                             Count(std::round(2.0 * kPi / p.lattice_heading_step_rad)) + " headings), got " +
                             Count(f.lattice_poses) + " for the bounds " + bounds +
                             " (a coarser initial_belief spacing or smaller bounds)");
  if (!(f.landmark_cells <= limits::kMaxGridCells))
    fail("sensor.range_m", "expected a range for which the landmark hash (cells of range + " +
                               Num(p.landmark_margin_m) + " m) has at most " + Count(limits::kMaxGridCells) +
                               " cells, got " + Count(f.landmark_cells) + " cells for range " + Num(s.sensor.range_m) +
                               " m and the bounds " + bounds);
  if (!(f.collision_list_entries <= limits::kMaxGridListEntries))
    fail("world.obstacles", "expected obstacles whose collision-grid lists (each edge in the cells within " +
                                Num(p.collision_max_radius_m) + " m of it, each polygon in the cells of its " +
                                "bounding box) hold at most " + Count(limits::kMaxGridListEntries) + " entries, got " +
                                Count(f.collision_list_entries) + ": fewer, smaller or shorter-edged obstacles");
  if (!(f.collision_tests + f.occluder_tests <= limits::kMaxSetupTests)) {
    const bool grid = f.collision_tests >= f.occluder_tests;
    fail(grid ? "world.obstacles" : "landmarks",
         "expected a world whose setup costs at most " + Count(limits::kMaxSetupTests) + " elementary tests, got " +
             Count(f.collision_tests) + " for the collision grid (" + Count(f.collision_cells) +
             " cells, edges over their reach and every cell centre against " + "every obstacle vertex) and " +
             Count(f.occluder_tests) + " for the landmarks' occluders (" + std::to_string(s.landmarks.size()) +
             " landmarks x obstacle edges): fewer or simpler obstacles" +
             (grid ? " or smaller bounds" : " or fewer landmarks"));
  }
}

std::string ScenarioGeometryFingerprint(const Scenario& s) {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a 64
  auto bytes = [&](const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= p[i];
      h *= 1099511628211ull;
    }
  };
  auto number = [&](double v) {
    if (v == 0.0) v = 0.0;  // -0 and +0 are the same geometry
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof(bits));
    bytes(&bits, sizeof(bits));
  };
  auto count = [&](std::uint64_t n) { bytes(&n, sizeof(n)); };
  const Bounds& b = s.world.bounds;
  for (double v : {b.x_min, b.x_max, b.y_min, b.y_max}) number(v);
  count(s.world.obstacles.size());
  for (const Polygon& polygon : s.world.obstacles) {
    count(polygon.vertices.size());
    for (const Vec2& v : polygon.vertices) {
      number(v.x());
      number(v.y());
    }
  }
  number(s.robot_radius_m);
  count(s.landmarks.size());
  for (const Landmark& l : s.landmarks) {
    count(static_cast<std::uint64_t>(static_cast<std::int64_t>(l.id)));
    number(l.position.x());
    number(l.position.y());
  }
  char hex[17];
  std::snprintf(hex, sizeof(hex), "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

}  // namespace m3p
