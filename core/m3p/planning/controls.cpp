#include "m3p/planning/controls.hpp"

#include <cmath>

namespace m3p {

void AppendTurnInPlace(double from, double to, const UnicycleParams& p, std::vector<Control>* out) {
  const double delta = WrapAngle(to - from);
  if (std::abs(delta) < 1e-9) return;
  const int n = static_cast<int>(std::ceil(std::abs(delta) / (p.omega_max_radps * p.dt_s) - 1e-9));
  const double omega = delta / (n * p.dt_s);
  for (int k = 0; k < n; ++k) out->emplace_back(0.0, omega);
}

namespace {

void AppendTurn(double from, double to, const UnicycleParams& p, std::vector<Control>* out, double* heading) {
  const double delta = WrapAngle(to - from);
  if (std::abs(delta) < 1e-9) return;
  AppendTurnInPlace(from, to, p, out);
  *heading = WrapAngle(from + delta);
}

}  // namespace

std::vector<Control> ControlsFromPath(const Pose& start, const std::vector<Pose>& waypoints, const UnicycleParams& p,
                                      bool align_final_heading) {
  std::vector<Control> out;
  Vec2 pos = Position(start);
  double heading = start[2];
  for (const Pose& w : waypoints) {
    const Vec2 d = Position(w) - pos;
    const double dist = d.norm();
    if (dist < 1e-6) continue;
    AppendTurn(heading, std::atan2(d.y(), d.x()), p, &out, &heading);
    const int n = static_cast<int>(std::ceil(dist / (p.v_max_mps * p.dt_s) - 1e-9));
    const double v = dist / (n * p.dt_s);
    for (int k = 0; k < n; ++k) out.emplace_back(v, 0.0);
    pos = Position(w);
  }
  if (align_final_heading && !waypoints.empty()) AppendTurn(heading, waypoints.back()[2], p, &out, &heading);
  return out;
}

std::vector<Pose> NominalTrajectory(const UnicycleModel& model, const Pose& start,
                                    const std::vector<Control>& controls) {
  std::vector<Pose> traj;
  traj.reserve(controls.size() + 1);
  traj.push_back(start);
  for (const Control& u : controls) traj.push_back(model.Propagate(traj.back(), u));
  return traj;
}

}  // namespace m3p
