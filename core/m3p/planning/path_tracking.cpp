#include "m3p/planning/path_tracking.hpp"

#include <algorithm>
#include <cmath>

#include "m3p/planning/controls.hpp"

namespace m3p {

namespace {

// A straight line (kappa = 0) or a circular arc of the reference, parameterised by arc length.
struct Primitive {
  Vec2 p0 = Vec2::Zero();
  double heading0 = 0.0;
  double kappa = 0.0;  ///< signed, left turns positive
  double length = 0.0;
  double s0 = 0.0;  ///< arc length of the stretch at p0

  double HeadingAt(double s) const { return heading0 + kappa * s; }
  Vec2 PointAt(double s) const {
    if (kappa == 0.0) return p0 + s * Vec2(std::cos(heading0), std::sin(heading0));
    const double h = heading0 + kappa * s;
    return p0 + Vec2(std::sin(h) - std::sin(heading0), std::cos(heading0) - std::cos(h)) / kappa;
  }
  /// Arc length of the point nearest to x, clamped to [0, length].
  double Project(const Vec2& x) const {
    if (kappa == 0.0) return std::clamp((x - p0).dot(Vec2(std::cos(heading0), std::sin(heading0))), 0.0, length);
    const Vec2 centre = p0 + Vec2(-std::sin(heading0), std::cos(heading0)) / kappa;
    const double psi0 = std::atan2(p0.y() - centre.y(), p0.x() - centre.x());
    const double psi = std::atan2(x.y() - centre.y(), x.x() - centre.x());
    return std::clamp(WrapAngle(psi - psi0) / kappa, 0.0, length);
  }
};

double Direction(const Vec2& a, const Vec2& b) { return std::atan2(b.y() - a.y(), b.x() - a.x()); }

// The G1 reference of the stretch pts[a..b] (no corner strictly inside).
std::vector<Primitive> StretchReference(const std::vector<Vec2>& pts, std::size_t a, std::size_t b,
                                        const PathTrackingParams& p) {
  std::vector<Primitive> out;
  double s = 0.0;
  const auto add = [&](const Vec2& from, double heading, double kappa, double length) {
    if (length <= 1e-9) return;
    out.push_back(Primitive{from, heading, kappa, length, s});
    s += length;
  };
  Vec2 cursor = pts[a];
  for (std::size_t j = a + 1; j < b; ++j) {
    const double in = Direction(pts[j - 1], pts[j]), outd = Direction(pts[j], pts[j + 1]);
    const double delta = WrapAngle(outd - in);
    if (std::abs(delta) < 1e-9) continue;
    const double t =
        std::min({p.max_fillet_tangent_m, 0.5 * (pts[j] - pts[j - 1]).norm(), 0.5 * (pts[j + 1] - pts[j]).norm()});
    const Vec2 u_in(std::cos(in), std::sin(in)), u_out(std::cos(outd), std::sin(outd));
    const Vec2 f0 = pts[j] - t * u_in;
    add(cursor, in, 0.0, (f0 - cursor).dot(u_in));
    if (t > 1e-9) {
      const double radius = t / std::tan(0.5 * std::abs(delta));
      add(f0, in, std::copysign(1.0 / radius, delta), radius * std::abs(delta));
      cursor = pts[j] + t * u_out;
    } else {
      cursor = pts[j];
    }
  }
  const double last = Direction(pts[b - 1], pts[b]);
  add(cursor, last, 0.0, (pts[b] - cursor).dot(Vec2(std::cos(last), std::sin(last))));
  return out;
}

class NominalRobot {
 public:
  NominalRobot(const Pose& start, const UnicycleModel& model, std::vector<Control>* out)
      : x_(start), model_(model), out_(out) {}
  const Pose& pose() const { return x_; }
  void Apply(const Control& u) {
    out_->push_back(u);
    x_ = model_.Propagate(x_, u);
  }
  void ApplyAll(const std::vector<Control>& us) {
    for (const Control& u : us) Apply(u);
  }

 private:
  Pose x_;
  const UnicycleModel& model_;
  std::vector<Control>* out_;
};

}  // namespace

std::string PathTrackingParams::Invalid() const {
  if (!(corner_turn_rad > 0.0 && corner_turn_rad <= kPi)) return "corner_turn_rad: expected a value in (0, pi]";
  if (!(std::isfinite(max_fillet_tangent_m) && max_fillet_tangent_m >= 0.0))
    return "max_fillet_tangent_m: expected a finite value >= 0";
  if (!(turn_in_place_above_rad >= 0.0 && turn_in_place_above_rad <= kPi))
    return "turn_in_place_above_rad: expected a value in [0, pi]";
  if (!(std::isfinite(heading_gain_per_m) && heading_gain_per_m >= 0.0))
    return "heading_gain_per_m: expected a finite value >= 0";
  if (!(std::isfinite(lateral_gain_per_m2) && lateral_gain_per_m2 >= 0.0))
    return "lateral_gain_per_m2: expected a finite value >= 0";
  if (!(std::isfinite(end_tolerance_m) && end_tolerance_m > 0.0)) return "end_tolerance_m: expected a finite value > 0";
  return {};
}

TrackedControls TrackPath(const Pose& start, const std::vector<Pose>& waypoints, const UnicycleModel& model,
                          const PathTrackingParams& p, bool align_final_heading) {
  const UnicycleParams& up = model.params();
  TrackedControls out;
  NominalRobot robot(start, model, &out.controls);

  // Positions, without points closer than 1 mm to the previous one (the end point always kept).
  std::vector<Vec2> pts{Position(start)};
  for (const Pose& w : waypoints) {
    if ((Position(w) - pts.back()).norm() >= 1e-3) {
      pts.push_back(Position(w));
    } else if (&w == &waypoints.back() && pts.size() > 1) {
      pts.back() = Position(w);
    }
  }

  // Stretches between corners (none when the path has no length).
  std::vector<std::size_t> cuts{0};
  if (pts.size() < 2) cuts.clear();
  for (std::size_t j = 1; j + 1 < pts.size(); ++j)
    if (std::abs(WrapAngle(Direction(pts[j], pts[j + 1]) - Direction(pts[j - 1], pts[j]))) > p.corner_turn_rad)
      cuts.push_back(j);
  if (pts.size() >= 2) cuts.push_back(pts.size() - 1);

  // Step budget: twice the time of driving the whole polyline at v_max and turning every vertex at
  // omega_max, plus slack. Tracking needs about that time once; running out is a failure.
  double length = 0.0, turning = 0.0;
  for (std::size_t j = 1; j < pts.size(); ++j) {
    length += (pts[j] - pts[j - 1]).norm();
    if (j + 1 < pts.size())
      turning += std::abs(WrapAngle(Direction(pts[j], pts[j + 1]) - Direction(pts[j - 1], pts[j])));
  }
  const long budget =
      static_cast<long>(2.0 * (length / up.v_max_mps + (turning + kPi) / up.omega_max_radps) / up.dt_s) + 100;

  for (std::size_t c = 0; c + 1 < cuts.size(); ++c) {
    const std::vector<Primitive> ref = StretchReference(pts, cuts[c], cuts[c + 1], p);
    if (ref.empty()) continue;
    const double total = ref.back().s0 + ref.back().length;
    const double heading_error = WrapAngle(robot.pose()[2] - ref.front().heading0);
    if (std::abs(heading_error) > p.turn_in_place_above_rad) {
      std::vector<Control> turn;
      AppendTurnInPlace(robot.pose()[2], ref.front().heading0, up, &turn);
      robot.ApplyAll(turn);
      ++out.turns_in_place;
    }
    std::size_t ci = 0;
    for (;;) {
      if (static_cast<long>(out.controls.size()) > budget) return out;  // ok = false
      const Vec2 x = Position(robot.pose());
      double sl = ref[ci].Project(x);
      while (sl >= ref[ci].length - 1e-9 && ci + 1 < ref.size()) sl = ref[++ci].Project(x);
      const double remaining = total - (ref[ci].s0 + sl);
      if (remaining <= 1e-4) break;
      const Primitive& r = ref[ci];
      const double theta_ref = r.HeadingAt(sl);
      const Vec2 normal(-std::sin(theta_ref), std::cos(theta_ref));
      const double d = (x - r.PointAt(sl)).dot(normal);
      const double e = WrapAngle(robot.pose()[2] - theta_ref);
      const double sinc = std::abs(e) < 1e-9 ? 1.0 : std::sin(e) / e;
      const double curvature = r.kappa * std::cos(e) / std::max(1.0 - d * r.kappa, 0.1) -
                               p.lateral_gain_per_m2 * d * sinc - p.heading_gain_per_m * e;
      double v = up.v_max_mps;
      if (std::abs(curvature) * v > up.omega_max_radps) v = up.omega_max_radps / std::abs(curvature);
      const bool last = remaining <= v * up.dt_s;
      if (last) v = remaining / up.dt_s;
      robot.Apply(Control(v, v * curvature));
      if (last) break;
    }
  }

  const Vec2 end = pts.back();
  if ((Position(robot.pose()) - end).norm() > p.end_tolerance_m) {
    robot.ApplyAll(ControlsFromPath(robot.pose(), {Pose(end.x(), end.y(), 0.0)}, up, false));
    out.corrected = true;
  }
  if (align_final_heading && !waypoints.empty()) {
    std::vector<Control> turn;
    AppendTurnInPlace(robot.pose()[2], waypoints.back()[2], up, &turn);
    robot.ApplyAll(turn);
    out.end_heading_error_rad = std::abs(WrapAngle(robot.pose()[2] - waypoints.back()[2]));
  }
  out.end_error_m = (Position(robot.pose()) - end).norm();
  out.ok = true;
  return out;
}

const ParamDecls<PathTrackingParams>& PathTrackingParamDecls() {
  static const ParamDecls<PathTrackingParams> decls = [] {
    ParamDecls<PathTrackingParams> d;
    d.Real("corner_turn_rad", "rad", 0.01, kPi, "vertices turning more are corners: turn in place",
           &PathTrackingParams::corner_turn_rad);
    d.Real("max_fillet_tangent_m", "m", 0, 100, "a fillet starts at most this far before its vertex",
           &PathTrackingParams::max_fillet_tangent_m);
    d.Real("turn_in_place_above_rad", "rad", 0, kPi,
           "heading error at a stretch's start above which the robot turns in place first",
           &PathTrackingParams::turn_in_place_above_rad);
    d.Real("heading_gain_per_m", "1/m", 0, 1e3, "k_theta of the path-following law",
           &PathTrackingParams::heading_gain_per_m);
    d.Real("lateral_gain_per_m2", "1/m^2", 0, 1e3, "k_d of the path-following law",
           &PathTrackingParams::lateral_gain_per_m2);
    d.Real("end_tolerance_m", "m", 1e-6, 10, "noise-free end error above which a straight correction is added",
           &PathTrackingParams::end_tolerance_m).Probe("5");
    return d;
  }();
  return decls;
}

}  // namespace m3p
