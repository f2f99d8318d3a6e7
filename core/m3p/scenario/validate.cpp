// ValidateScenario: the values no episode can run with. Fields are named as in m3p's YAML format
// (profiles/SCENARIOS.md), whatever the scenario's source, and angles are reported in the unit of that
// format (degrees for the sensor's field of view and bearing noise). Sizes are checked against
// common/limits.hpp before anything is allocated for them.

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "m3p/common/error.hpp"
#include "m3p/common/format.hpp"
#include "m3p/common/limits.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/scenario/scenario.hpp"

namespace m3p {

namespace {

std::string Point(const Vec2& p) {
  std::ostringstream out;
  out.precision(10);
  out << "(" << p.x() << ", " << p.y() << ")";
  return out.str();
}

std::string BoundsText(const Bounds& b) {
  std::ostringstream out;
  out.precision(10);
  out << "[" << b.x_min << ", " << b.x_max << "] x [" << b.y_min << ", " << b.y_max << "]";
  return out.str();
}

class Validator {
 public:
  explicit Validator(const Scenario& s) : s_(s) {}

  [[noreturn]] void Fail(const std::string& field, const std::string& expected) const {
    throw InputError(s_.source, field, expected);
  }

  void Finite(const std::string& field, double v) const {
    if (!std::isfinite(v)) Fail(field, "expected a finite number, got " + Num(v));
  }
  /// `shown` is the value in the unit of the field's name (v itself unless it was converted).
  void Positive(const std::string& field, double v, double shown) const {
    if (!(std::isfinite(v) && v > 0.0)) Fail(field, "expected a number > 0, got " + Num(shown));
  }
  void Positive(const std::string& field, double v) const { Positive(field, v, v); }
  void NonNegative(const std::string& field, double v) const {
    if (!(std::isfinite(v) && v >= 0.0)) Fail(field, "expected a number >= 0, got " + Num(v));
  }
  /// A finite coordinate within +-limits::kMaxCoordinateM.
  void Coordinate(const std::string& field, double v) const {
    Finite(field, v);
    if (std::abs(v) > limits::kMaxCoordinateM)
      Fail(field, "expected a coordinate within +-" + Num(limits::kMaxCoordinateM) + " m, got " + Num(v));
  }

  /// A simple polygon (no two edges cross or touch except neighbours at their shared vertex) with
  /// non-zero area. Repeated consecutive vertices are allowed (they add no edge, as in CollisionMap).
  void SimplePolygon(const std::string& field, const Polygon& polygon) const {
    std::vector<Vec2> v;
    for (const Vec2& p : polygon.vertices)
      if (v.empty() || p != v.back()) v.push_back(p);
    while (v.size() > 1 && v.front() == v.back()) v.pop_back();
    const std::string what = polygon.name.empty() ? std::string() : " (" + polygon.name + ")";
    const Polygon distinct{polygon.name, v};
    auto no_area = [&] {
      Fail(field, "expected a polygon with non-zero area" + what + ", got area " + Num(distinct.SignedArea()) +
                      " m^2 from " + std::to_string(v.size()) + " distinct vertices");
    };
    if (v.size() < 3) no_area();
    // All on one line: no area (rather than "doubles back", which such a polygon also does).
    const Vec2 d = v[1] - v[0];
    if (std::all_of(v.begin(), v.end(), [&](const Vec2& p) {
          const Vec2 e = p - v[0];
          return std::abs(d.x() * e.y() - d.y() * e.x()) <= 1e-12 * d.norm() * e.norm();
        }))
      no_area();
    const std::size_t n = v.size();
    std::vector<Vec2> lo(n), hi(n);
    for (std::size_t i = 0; i < n; ++i) {
      lo[i] = v[i].cwiseMin(v[(i + 1) % n]);
      hi[i] = v[i].cwiseMax(v[(i + 1) % n]);
    }
    for (std::size_t i = 0; i < n; ++i) {
      // A spike: the edge after vertex i + 1 turns straight back along the edge before it.
      const Vec2 d0 = v[(i + 1) % n] - v[i], d1 = v[(i + 2) % n] - v[(i + 1) % n];
      if (d0.x() * d1.y() - d0.y() * d1.x() == 0.0 && d0.dot(d1) < 0.0)
        Fail(field, "expected a simple polygon" + what + "; it doubles back on itself at vertex " +
                        std::to_string((i + 1) % n) + " " + Point(v[(i + 1) % n]));
      for (std::size_t j = i + 2; j < n; ++j) {
        if (i == 0 && j == n - 1) continue;  // neighbours through vertex 0
        if (hi[i].x() < lo[j].x() || hi[j].x() < lo[i].x() || hi[i].y() < lo[j].y() || hi[j].y() < lo[i].y()) continue;
        if (SegmentsIntersect(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]))
          Fail(field, "expected a simple polygon" + what + "; its edges " + Point(v[i]) + "-" + Point(v[(i + 1) % n]) +
                          " and " + Point(v[j]) + "-" + Point(v[(j + 1) % n]) + " cross");
      }
    }
    // Checked after simplicity: a symmetric bow-tie has zero signed area but is better described as crossing.
    if (std::abs(distinct.SignedArea()) <= 1e-9) no_area();
  }

  /// Position inside the bounds, robot disk free of the obstacles and inside the bounds.
  void FreePose(const std::string& field, const Pose& pose, const CollisionMap& map) const {
    Finite(field + ".x", pose.x());
    Finite(field + ".y", pose.y());
    Finite(field + ".theta_rad", pose.z());
    const Vec2 p = Position(pose);
    const Bounds& b = s_.world.bounds;
    if (!b.Contains(p)) Fail(field, "expected a position inside the bounds " + BoundsText(b) + ", got " + Point(p));
    const std::string what = "expected a pose whose robot disk (radius " + Num(s_.robot_radius_m) + " m) ";
    const double r = s_.robot_radius_m;
    if (p.x() - r < b.x_min || p.x() + r > b.x_max || p.y() - r < b.y_min || p.y() + r > b.y_max)
      Fail(field, what + "lies inside the bounds " + BoundsText(b) + "; at " + Point(p) + " it crosses them");
    if (!map.IsDiskFree(p, r)) Fail(field, what + "is collision free; " + Point(p) + " is in collision");
  }

 private:
  const Scenario& s_;
};

}  // namespace

void ValidateScenario(const Scenario& scenario, bool require_kidnap) {
  const Validator v(scenario);

  const UnicycleParams& m = scenario.motion;
  v.Positive("motion.dt_s", m.dt_s);
  v.Positive("motion.v_max_mps", m.v_max_mps);
  v.Positive("motion.omega_max_radps", m.omega_max_radps);
  v.NonNegative("motion.sigma_v_mps", m.sigma_v_mps);
  v.NonNegative("motion.eta_v", m.eta_v);
  v.NonNegative("motion.sigma_omega_radps", m.sigma_omega_radps);
  v.NonNegative("motion.eta_omega", m.eta_omega);

  const SensorParams& sp = scenario.sensor;
  v.Positive("sensor.range_m", sp.range_m);
  if (!(std::isfinite(sp.min_range_m) && sp.min_range_m >= 0.0 && sp.min_range_m < sp.range_m))
    v.Fail("sensor.min_range_m", "expected a number in [0, range_m) (metres), got " + Num(sp.min_range_m));
  if (!(std::isfinite(sp.half_fov_rad) && sp.half_fov_rad > 0.0 && sp.half_fov_rad <= kPi))
    v.Fail("sensor.half_fov_deg", "expected a number in (0, 180] (degrees), got " + Num(RadToDeg(sp.half_fov_rad)));
  v.Positive("sensor.sigma_range_m", sp.sigma_range_m);
  v.Positive("sensor.sigma_bearing_deg", sp.sigma_bearing_rad, RadToDeg(sp.sigma_bearing_rad));
  v.NonNegative("sensor.eta_range", sp.eta_range);
  v.NonNegative("sensor.eta_bearing", sp.eta_bearing);

  // The collision map answers disk queries up to its max_radius_m.
  const double max_radius_m = CollisionMap::Options{}.max_radius_m;
  if (!(std::isfinite(scenario.robot_radius_m) && scenario.robot_radius_m > 0.0 &&
        scenario.robot_radius_m <= max_radius_m))
    v.Fail("robot.radius_m",
           "expected a number in (0, " + Num(max_radius_m) + "], got " + Num(scenario.robot_radius_m));

  // FIRM samples at most max_nodes nodes: a larger minimum would silently become max_nodes.
  const int max_nodes = limits::kFirmMaxNodesDefault;
  if (scenario.min_roadmap_nodes < 1 || scenario.min_roadmap_nodes > max_nodes)
    v.Fail("roadmap.min_nodes", "expected an integer in [1, " + std::to_string(max_nodes) +
                                    "] (FIRM grows its roadmap to at most " + std::to_string(max_nodes) +
                                    " nodes), got " + std::to_string(scenario.min_roadmap_nodes));

  const Bounds& b = scenario.world.bounds;
  v.Coordinate("world.bounds.x_min", b.x_min);
  v.Coordinate("world.bounds.x_max", b.x_max);
  v.Coordinate("world.bounds.y_min", b.y_min);
  v.Coordinate("world.bounds.y_max", b.y_max);
  if (!(b.x_min < b.x_max && b.y_min < b.y_max))
    v.Fail("world.bounds", "expected x_min < x_max and y_min < y_max, got " + BoundsText(b));

  std::size_t total_vertices = 0;
  for (const Polygon& polygon : scenario.world.obstacles) total_vertices += polygon.vertices.size();
  if (total_vertices > limits::kMaxObstacleVertices)
    v.Fail("world.obstacles", "expected at most " + std::to_string(limits::kMaxObstacleVertices) +
                                  " obstacle vertices in all, got " + std::to_string(total_vertices));
  for (std::size_t i = 0; i < scenario.world.obstacles.size(); ++i) {
    const std::string path = "world.obstacles[" + std::to_string(i) + "].polygon";
    const Polygon& polygon = scenario.world.obstacles[i];
    if (polygon.vertices.size() < 3)
      v.Fail(path, "expected at least 3 vertices, got " + std::to_string(polygon.vertices.size()));
    if (polygon.vertices.size() > limits::kMaxPolygonVertices)
      v.Fail(path, "expected at most " + std::to_string(limits::kMaxPolygonVertices) + " vertices, got " +
                       std::to_string(polygon.vertices.size()));
    for (std::size_t j = 0; j < polygon.vertices.size(); ++j) {
      const std::string vertex = path + "[" + std::to_string(j) + "]";
      if (!polygon.vertices[j].allFinite())
        v.Fail(vertex, "expected finite coordinates, got " + Point(polygon.vertices[j]));
      v.Coordinate(vertex + "[0]", polygon.vertices[j].x());
      v.Coordinate(vertex + "[1]", polygon.vertices[j].y());
    }
    v.SimplePolygon(path, polygon);
  }

  if (scenario.landmarks.empty()) v.Fail("landmarks", "expected at least one landmark, got none");
  if (scenario.landmarks.size() > limits::kMaxLandmarks)
    v.Fail("landmarks", "expected at most " + std::to_string(limits::kMaxLandmarks) + " landmarks, got " +
                            std::to_string(scenario.landmarks.size()));
  for (std::size_t i = 0; i < scenario.landmarks.size(); ++i) {
    const std::string path = "landmarks[" + std::to_string(i) + "]";
    v.Coordinate(path + ".x", scenario.landmarks[i].position.x());
    v.Coordinate(path + ".y", scenario.landmarks[i].position.y());
  }

  if (require_kidnap && !scenario.kidnap) v.Fail("kidnap", "missing (required for a recovery run)");
  if (scenario.kidnap_trigger) {
    const KidnapTrigger& t = *scenario.kidnap_trigger;
    if (t.center) {
      v.Finite("kidnap_trigger.x", t.center->x());
      v.Finite("kidnap_trigger.y", t.center->y());
    }
    v.Positive("kidnap_trigger.radius_m", t.radius_m);
    if (t.after_step && *t.after_step < 0)
      v.Fail("kidnap_trigger.after_step", "expected an integer >= 0, got " + std::to_string(*t.after_step));
  }
  // Everything an episode allocates for this world, before the collision map of the pose checks is built.
  CheckSetupFootprint(scenario, DefaultFootprintParams());

  if (!scenario.start && !scenario.goal && !scenario.kidnap) return;
  const CollisionMap map(scenario.world);
  if (scenario.start) v.FreePose("start", *scenario.start, map);
  if (scenario.goal) v.FreePose("goal", *scenario.goal, map);
  if (scenario.kidnap) v.FreePose("kidnap", *scenario.kidnap, map);
}

}  // namespace m3p
