#include "m3p/scenario/generated_world.hpp"

#include <utility>

namespace m3p::generated {

std::vector<std::string> SplitSpec(const std::string& rest) {
  std::vector<std::string> parts;
  std::size_t pos = 0;
  for (;;) {
    const std::size_t comma = rest.find(',', pos);
    parts.push_back(rest.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos));
    if (comma == std::string::npos) return parts;
    pos = comma + 1;
  }
}

Polygon Rect(std::string name, double x0, double y0, double x1, double y1) {
  Polygon p;
  p.name = std::move(name);
  p.vertices = {Vec2(x0, y0), Vec2(x1, y0), Vec2(x1, y1), Vec2(x0, y1)};
  return p;
}

void UseSixCorridorModels(Scenario* s, bool bumper, double range_m) {
  s->robot_radius_m = kRobotRadiusM;
  s->robot_bumper = bumper;
  s->motion = UnicycleParams{};
  s->motion.dt_s = 0.1;
  s->motion.v_max_mps = 0.5;
  s->motion.omega_max_radps = 0.6;
  s->motion.sigma_v_mps = 0.006;
  s->motion.eta_v = 0.01;
  s->motion.sigma_omega_radps = 0.005;
  s->motion.eta_omega = 0.01;
  s->sensor = SensorParams{};
  s->sensor.range_m = range_m;
  s->sensor.half_fov_rad = kPi;
  s->sensor.sigma_range_m = 0.05;
  s->sensor.sigma_bearing_rad = DegToRad(1.0);
  s->sensor.eta_range = 0.0;
  s->sensor.eta_bearing = 0.0;
}

}  // namespace m3p::generated
