// Geometry: CollisionMap queries against brute-force exact oracles, and the primitive predicates
// (segment intersection, point-segment distance, point in polygon) on known answers.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "m3p/common/rng.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/geometry/world.hpp"

namespace {

using namespace m3p;

Polygon Rect(double x0, double y0, double x1, double y1) {
  return Polygon{"rect", {Vec2(x0, y0), Vec2(x1, y0), Vec2(x1, y1), Vec2(x0, y1)}};
}

// A world with two rectangles, a square split into four triangles around its centre (a triangle fan
// whose spokes are interior edges; one triangle given clockwise), and a regular hexagon.
World TestWorld() {
  World w{Bounds{0.0, 10.0, 0.0, 8.0}, {}};
  w.obstacles.push_back(Rect(1.0, 1.0, 3.0, 2.0));
  w.obstacles.push_back(Rect(6.5, 5.0, 7.5, 7.5));
  const Vec2 c(5.0, 2.0);
  const Vec2 corners[4] = {Vec2(4.0, 1.0), Vec2(6.0, 1.0), Vec2(6.0, 3.0), Vec2(4.0, 3.0)};
  for (int i = 0; i < 4; ++i) {
    Polygon t{"fan", {corners[i], corners[(i + 1) % 4], c}};
    if (i == 2) std::reverse(t.vertices.begin(), t.vertices.end());  // clockwise input
    w.obstacles.push_back(t);
  }
  Polygon hex{"hex", {}};
  for (int i = 0; i < 6; ++i) hex.vertices.emplace_back(2.5 + std::cos(i * kPi / 3.0), 5.5 + std::sin(i * kPi / 3.0));
  w.obstacles.push_back(hex);
  return w;
}

// Independent oracle over the original (convex) polygons of the world.
struct Oracle {
  World world;

  static double Cross(const Vec2& a, const Vec2& b, const Vec2& p) {
    return (b.x() - a.x()) * (p.y() - a.y()) - (b.y() - a.y()) * (p.x() - a.x());
  }
  // Convex polygon containment, either orientation; boundary counts as inside.
  static bool ConvexContains(const Polygon& poly, const Vec2& p) {
    bool pos = false, neg = false;
    const std::size_t n = poly.vertices.size();
    for (std::size_t i = 0; i < n; ++i) {
      const double c = Cross(poly.vertices[i], poly.vertices[(i + 1) % n], p);
      pos |= c > 0.0;
      neg |= c < 0.0;
    }
    return !(pos && neg);
  }
  static double SegDist(const Vec2& p, const Vec2& a, const Vec2& b) {
    // Projection onto the segment, written independently of m3p::PointSegmentDistance.
    const double dx = b.x() - a.x(), dy = b.y() - a.y();
    const double l2 = dx * dx + dy * dy;
    double t = l2 > 0.0 ? ((p.x() - a.x()) * dx + (p.y() - a.y()) * dy) / l2 : 0.0;
    t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
    return std::hypot(a.x() + t * dx - p.x(), a.y() + t * dy - p.y());
  }
  bool Inside(const Vec2& p) const {
    for (const Polygon& poly : world.obstacles)
      if (ConvexContains(poly, p)) return true;
    return false;
  }
  double EdgeDistance(const Vec2& p) const {
    double d = std::numeric_limits<double>::infinity();
    for (const Polygon& poly : world.obstacles) {
      const std::size_t n = poly.vertices.size();
      for (std::size_t i = 0; i < n; ++i) d = std::min(d, SegDist(p, poly.vertices[i], poly.vertices[(i + 1) % n]));
    }
    return d;
  }
  double BoundsDistance(const Vec2& p) const {
    const Bounds& b = world.bounds;
    return std::min({p.x() - b.x_min, b.x_max - p.x(), p.y() - b.y_min, b.y_max - p.y()});
  }
  // Signed-ish clearance: distance to the nearest edge or bound, negative when blocked.
  double Clearance(const Vec2& p) const {
    const double db = BoundsDistance(p);
    if (db < 0.0 || Inside(p)) return -1.0;
    return std::min(db, EdgeDistance(p));
  }
  bool DiskFree(const Vec2& p, double r) const { return BoundsDistance(p) >= r && !Inside(p) && EdgeDistance(p) > r; }
  // True when the answer for (p, r) is within rounding of the decision boundary.
  bool NearBoundary(const Vec2& p, double r) const {
    return std::abs(BoundsDistance(p) - r) < 1e-9 || std::abs(EdgeDistance(p) - r) < 1e-9 || EdgeDistance(p) < 1e-9;
  }
};

// Random points: half uniform over (slightly beyond) the bounds, half near a random obstacle edge.
Vec2 RandomPoint(Rng& rng, const World& w) {
  if (rng.Uniform01() < 0.5) return Vec2(rng.Uniform(-0.5, 10.5), rng.Uniform(-0.5, 8.5));
  const Polygon& poly = w.obstacles[rng.UniformInt(w.obstacles.size())];
  const std::size_t i = rng.UniformInt(poly.vertices.size());
  const Vec2& a = poly.vertices[i];
  const Vec2& b = poly.vertices[(i + 1) % poly.vertices.size()];
  const Vec2 on = a + rng.Uniform01() * (b - a);
  return on + Vec2(rng.Uniform(-1.2, 1.2), rng.Uniform(-1.2, 1.2));
}

// Interior edges of the triangle fan are dropped: 4 + 4 rectangle edges, 4 fan boundary edges, 6 hexagon edges.
TEST(CollisionMapTest, DropsInteriorEdgesOfTriangulatedObstacle) {
  const CollisionMap map(TestWorld());
  EXPECT_EQ(map.edges().size(), 18u);
  for (const Segment& s : map.edges()) {
    // No kept edge touches the fan's centre (every spoke ends there).
    EXPECT_GT((s.a - Vec2(5.0, 2.0)).norm(), 1e-9);
    EXPECT_GT((s.b - Vec2(5.0, 2.0)).norm(), 1e-9);
  }
}

// IsDiskFree agrees with the exact oracle on random points and radii, for two grid resolutions.
TEST(CollisionMapTest, IsDiskFreeMatchesBruteForceOracle) {
  const Oracle oracle{TestWorld()};
  for (const CollisionMap::Options opt : {CollisionMap::Options{}, CollisionMap::Options{0.37, 1.0}}) {
    const CollisionMap map(TestWorld(), opt);
    Rng rng(StreamKey(11, StreamPurpose::kMonteCarlo, {static_cast<std::uint64_t>(opt.cell_m * 100)}));
    int checked = 0, free_count = 0;
    for (int n = 0; n < 20000; ++n) {
      const Vec2 p = RandomPoint(rng, oracle.world);
      const double r = rng.Uniform(0.05, 1.0);
      if (oracle.NearBoundary(p, r)) continue;
      const bool expected = oracle.DiskFree(p, r);
      ASSERT_EQ(map.IsDiskFree(p, r), expected)
          << "p=(" << p.x() << ", " << p.y() << ") r=" << r << " cell=" << opt.cell_m;
      ++checked;
      free_count += expected;
    }
    EXPECT_GT(checked, 19000);
    EXPECT_GT(free_count, 3000);  // both outcomes well represented
    EXPECT_GT(checked - free_count, 3000);
  }
}

// Touching counts as a collision: a disk exactly tangent to an edge is not free.
TEST(CollisionMapTest, IsDiskFreeTouchingIsCollision) {
  const CollisionMap map(TestWorld());
  EXPECT_FALSE(map.IsDiskFree(Vec2(2.0, 2.5), 0.5));  // tangent to the top of rectangle 1
  EXPECT_TRUE(map.IsDiskFree(Vec2(2.0, 2.5), 0.49));
  EXPECT_FALSE(map.IsDiskFree(Vec2(5.0, 2.0), 0.05));  // fan centre, inside the obstacle
  EXPECT_FALSE(map.IsDiskFree(Vec2(5.2, 1.9), 0.05));  // near a spoke, inside the obstacle
  EXPECT_TRUE(map.IsDiskFree(Vec2(0.5, 0.5), 0.5));    // touching the bounds is allowed
  EXPECT_FALSE(map.IsDiskFree(Vec2(0.5, 0.5), 0.5000001));
  EXPECT_FALSE(map.IsDiskFree(Vec2(-0.1, 4.0), 0.05));  // outside the bounds
}

// IsCapsuleFree is consistent with dense sampling of the segment (1 mm) in both directions.
TEST(CollisionMapTest, IsCapsuleFreeMatchesDenseSampling) {
  const Oracle oracle{TestWorld()};
  for (const CollisionMap::Options opt : {CollisionMap::Options{}, CollisionMap::Options{0.37, 1.0}}) {
    const CollisionMap map(TestWorld(), opt);
    Rng rng(StreamKey(12, StreamPurpose::kMonteCarlo, {static_cast<std::uint64_t>(opt.cell_m * 100)}));
    int said_free = 0, said_blocked = 0, clear_by_margin = 0;
    for (int n = 0; n < 2000; ++n) {
      const Vec2 a = RandomPoint(rng, oracle.world);
      const double ang = rng.Uniform(-kPi, kPi), len = rng.Uniform(0.0, 1.5);
      const Vec2 b = a + len * Vec2(std::cos(ang), std::sin(ang));
      const double r = rng.Uniform(0.05, 1.0);
      const bool capsule = map.IsCapsuleFree(a, b, r);
      const int steps = std::max(1, static_cast<int>(std::ceil(len / 1e-3)));
      double min_clear = std::numeric_limits<double>::infinity();
      for (int i = 0; i <= steps; ++i)
        min_clear = std::min(min_clear, oracle.Clearance(a + (b - a) * (double(i) / steps)));
      if (capsule) {
        ++said_free;
        // Free capsule -> every sample disk free (up to rounding at the boundary).
        EXPECT_GT(min_clear, r - 1e-9) << "n=" << n;
      } else {
        ++said_blocked;
      }
      if (min_clear > r + 2e-3) {
        ++clear_by_margin;
        EXPECT_TRUE(capsule) << "n=" << n << " a=(" << a.x() << "," << a.y() << ") b=(" << b.x() << "," << b.y()
                             << ") r=" << r;
      }
    }
    EXPECT_GT(said_free, 300);
    EXPECT_GT(said_blocked, 300);
    EXPECT_GT(clear_by_margin, 300);
  }
}

// A capsule through an obstacle is blocked although both end disks are free.
TEST(CollisionMapTest, IsCapsuleFreeDetectsObstacleBetweenFreeEnds) {
  const CollisionMap map(TestWorld());
  const Vec2 a(2.0, 0.4), b(2.0, 2.6);  // across rectangle 1 (y 1..2)
  ASSERT_TRUE(map.IsDiskFree(a, 0.2));
  ASSERT_TRUE(map.IsDiskFree(b, 0.2));
  EXPECT_FALSE(map.IsCapsuleFree(a, b, 0.2));
  EXPECT_FALSE(map.IsCapsuleFree(Vec2(0.5, 2.25), Vec2(3.5, 2.25), 0.3));  // grazes the top edge
  EXPECT_TRUE(map.IsCapsuleFree(Vec2(0.5, 2.25), Vec2(3.5, 2.25), 0.2));
  EXPECT_TRUE(map.IsCapsuleFree(Vec2(8.5, 1.0), Vec2(8.5, 1.0), 0.5));  // degenerate capsule = disk
}

// Clearance() equals the oracle distance to the nearest edge or bound, capped at max_radius_m.
TEST(CollisionMapTest, ClearanceMatchesOracle) {
  const Oracle oracle{TestWorld()};
  for (const CollisionMap::Options opt : {CollisionMap::Options{}, CollisionMap::Options{0.37, 1.0}}) {
    const CollisionMap map(TestWorld(), opt);
    Rng rng(StreamKey(13, StreamPurpose::kMonteCarlo, {static_cast<std::uint64_t>(opt.cell_m * 100)}));
    int positive = 0, capped = 0;
    for (int n = 0; n < 20000; ++n) {
      const Vec2 p = RandomPoint(rng, oracle.world);
      if (oracle.EdgeDistance(p) < 1e-9 || std::abs(oracle.BoundsDistance(p)) < 1e-9) continue;
      const double c = oracle.Clearance(p);
      const double expected = c < 0.0 ? 0.0 : std::min(c, opt.max_radius_m);
      ASSERT_NEAR(map.Clearance(p), expected, 1e-12) << "p=(" << p.x() << ", " << p.y() << ")";
      positive += expected > 0.0;
      capped += expected == opt.max_radius_m;
    }
    EXPECT_GT(positive, 5000);
    EXPECT_GT(capped, 100);
  }
}

// IsPointBlocked: inside an obstacle (boundary included), free space, outside the bounds.
TEST(CollisionMapTest, IsPointBlockedKnownAnswersAndOracle) {
  const CollisionMap map(TestWorld());
  EXPECT_TRUE(map.IsPointBlocked(Vec2(2.0, 1.5)));   // rectangle interior
  EXPECT_TRUE(map.IsPointBlocked(Vec2(3.0, 1.5)));   // rectangle boundary
  EXPECT_TRUE(map.IsPointBlocked(Vec2(5.0, 2.0)));   // fan centre (on interior edges only)
  EXPECT_TRUE(map.IsPointBlocked(Vec2(4.5, 1.5)));   // on a spoke
  EXPECT_TRUE(map.IsPointBlocked(Vec2(2.5, 5.5)));   // hexagon centre
  EXPECT_FALSE(map.IsPointBlocked(Vec2(8.5, 1.0)));  // free
  EXPECT_FALSE(map.IsPointBlocked(Vec2(3.0001, 1.5)));
  EXPECT_FALSE(map.IsPointBlocked(Vec2(0.0, 0.0)));   // on the bounds: inside them
  EXPECT_TRUE(map.IsPointBlocked(Vec2(-0.01, 4.0)));  // outside the bounds
  EXPECT_TRUE(map.IsPointBlocked(Vec2(5.0, 8.01)));
  const Oracle oracle{TestWorld()};
  Rng rng(StreamKey(14, StreamPurpose::kMonteCarlo));
  for (int n = 0; n < 20000; ++n) {
    const Vec2 p = RandomPoint(rng, oracle.world);
    if (oracle.EdgeDistance(p) < 1e-9) continue;
    const bool expected = !oracle.world.bounds.Contains(p) || oracle.Inside(p);
    ASSERT_EQ(map.IsPointBlocked(p), expected) << "p=(" << p.x() << ", " << p.y() << ")";
  }
}

// SegmentsIntersect: proper crossings, touching, collinear overlap and degenerate segments.
TEST(WorldTest, SegmentsIntersectKnownAnswers) {
  const auto I = [](Vec2 p, Vec2 q, Vec2 a, Vec2 b) { return SegmentsIntersect(p, q, a, b); };
  EXPECT_TRUE(I({0, 0}, {2, 2}, {0, 2}, {2, 0}));        // X crossing
  EXPECT_FALSE(I({0, 0}, {1, 0}, {0, 1}, {1, 1}));       // parallel
  EXPECT_TRUE(I({0, 0}, {2, 0}, {1, 0}, {1, 3}));        // T: endpoint on the other segment
  EXPECT_TRUE(I({0, 0}, {1, 1}, {1, 1}, {2, 0}));        // shared endpoint
  EXPECT_FALSE(I({0, 0}, {1, 0}, {1.5, -1}, {1.5, 1}));  // would cross beyond the end
  EXPECT_TRUE(I({0, 0}, {3, 0}, {1, 0}, {2, 0}));        // collinear, contained
  EXPECT_TRUE(I({0, 0}, {2, 0}, {1, 0}, {4, 0}));        // collinear, overlapping
  EXPECT_TRUE(I({0, 0}, {1, 0}, {1, 0}, {2, 0}));        // collinear, touching
  EXPECT_FALSE(I({0, 0}, {1, 0}, {1.5, 0}, {2, 0}));     // collinear, disjoint
  EXPECT_TRUE(I({1, 1}, {1, 1}, {0, 0}, {2, 2}));        // degenerate point on the segment
  EXPECT_FALSE(I({1, 1.1}, {1, 1.1}, {0, 0}, {2, 2}));   // degenerate point off the segment
  EXPECT_TRUE(I({1, 1}, {1, 1}, {1, 1}, {1, 1}));        // two equal points
  EXPECT_FALSE(I({1, 1}, {1, 1}, {1, 2}, {1, 2}));       // two distinct points
  EXPECT_TRUE(I({0, 2}, {2, 0}, {0, 0}, {2, 2}));        // symmetric in argument order
  EXPECT_TRUE(I({2, 2}, {0, 0}, {2, 0}, {0, 2}));
}

// PointSegmentDistance and SegmentSegmentDistance: perpendicular foot, beyond the ends, degenerate.
TEST(WorldTest, DistancesKnownAnswers) {
  EXPECT_DOUBLE_EQ(PointSegmentDistance({1, 1}, {0, 0}, {2, 0}), 1.0);
  EXPECT_DOUBLE_EQ(PointSegmentDistance({3, 0}, {0, 0}, {2, 0}), 1.0);
  EXPECT_DOUBLE_EQ(PointSegmentDistance({-3, 4}, {0, 0}, {2, 0}), 5.0);
  EXPECT_DOUBLE_EQ(PointSegmentDistance({1, 0}, {0, 0}, {2, 0}), 0.0);
  EXPECT_DOUBLE_EQ(PointSegmentDistance({3, 4}, {0, 0}, {0, 0}), 5.0);  // degenerate segment
  EXPECT_NEAR(PointSegmentDistance({1, 0}, {-1, 0}, {1, 2}), std::sqrt(2.0), 1e-15);
  EXPECT_DOUBLE_EQ(SegmentSegmentDistance({0, 0}, {2, 2}, {0, 2}, {2, 0}), 0.0);
  EXPECT_DOUBLE_EQ(SegmentSegmentDistance({0, 0}, {1, 0}, {0, 2}, {1, 2}), 2.0);
  EXPECT_DOUBLE_EQ(SegmentSegmentDistance({0, 0}, {1, 0}, {2, 1}, {2, 5}), std::sqrt(2.0));
  EXPECT_DOUBLE_EQ(SegmentSegmentDistance({0, 0}, {4, 0}, {2, 1}, {2, 5}), 1.0);
}

// Polygon::Contains: interior, exterior, boundary (edges and vertices), concave notch, either orientation.
TEST(WorldTest, PolygonContainsKnownAnswers) {
  Polygon l{"L", {Vec2(0, 0), Vec2(2, 0), Vec2(2, 1), Vec2(1, 1), Vec2(1, 2), Vec2(0, 2)}};
  EXPECT_DOUBLE_EQ(l.SignedArea(), 3.0);
  EXPECT_TRUE(l.Contains({0.5, 0.5}));
  EXPECT_TRUE(l.Contains({0.5, 1.5}));
  EXPECT_TRUE(l.Contains({1.5, 0.5}));
  EXPECT_FALSE(l.Contains({1.5, 1.5}));  // the notch
  EXPECT_FALSE(l.Contains({3.0, 0.5}));
  EXPECT_FALSE(l.Contains({-0.1, 1.0}));
  EXPECT_TRUE(l.Contains({2.0, 0.5}));   // on an edge
  EXPECT_TRUE(l.Contains({1.0, 1.5}));   // on the notch edge
  EXPECT_TRUE(l.Contains({1.0, 1.0}));   // reflex vertex
  EXPECT_TRUE(l.Contains({0.0, 0.0}));   // convex vertex
  EXPECT_TRUE(l.Contains({0.5, 1.0}));   // horizontal line through a vertex, inside
  EXPECT_FALSE(l.Contains({2.5, 1.0}));  // same line, outside
  Polygon cw = l;
  std::reverse(cw.vertices.begin(), cw.vertices.end());
  EXPECT_DOUBLE_EQ(cw.SignedArea(), -3.0);
  EXPECT_TRUE(cw.Contains({0.5, 1.5}));
  EXPECT_FALSE(cw.Contains({1.5, 1.5}));
  MakeCounterClockwise(&cw);
  EXPECT_DOUBLE_EQ(cw.SignedArea(), 3.0);
  EXPECT_FALSE((Polygon{"seg", {Vec2(0, 0), Vec2(1, 1)}}.Contains({0.5, 0.5})));  // fewer than 3 vertices
}

}  // namespace
