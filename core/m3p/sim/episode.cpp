#include "m3p/sim/episode.hpp"
#include "m3p/common/trace.hpp"

#include <cmath>
#include <sstream>

#include "m3p/common/error.hpp"
#include "m3p/common/format.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/common/tolerant_xml.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/models/landmark_sensor.hpp"
#include "m3p/sim/record_json.hpp"

namespace m3p {

MissionKind ParseMissionKind(const std::string& text, const std::string& source, const std::string& field) {
  if (text == "recover") return MissionKind::kRecover;
  if (text == "full") return MissionKind::kFull;
  throw InputError(source, field, "expected recover or full, got '" + text + "'");
}

const char* MissionKindName(MissionKind kind) { return kind == MissionKind::kFull ? "full" : "recover"; }

KidnapSpec KidnapSpec::Parse(const std::string& text, const std::string& source, const std::string& field) {
  KidnapSpec s;
  if (text == "paper" || text == "scenario") return s;
  if (text == "random") {
    s.kind = Kind::kRandom;
    return s;
  }
  if (text == "random_seeing") {
    s.kind = Kind::kRandomSeeing;
    return s;
  }
  // "x,y,theta", optionally as "pose(x,y,theta)" or "[x, y, theta]".
  std::string body = text;
  if (body.rfind("pose(", 0) == 0 && body.size() > 6 && body.back() == ')') body = body.substr(5, body.size() - 6);
  if (body.size() > 2 && body.front() == '[' && body.back() == ']') body = body.substr(1, body.size() - 2);
  std::vector<double> v;
  std::stringstream ss(body);
  std::string part;
  while (std::getline(ss, part, ',')) {
    std::size_t a = 0, b = part.size();
    while (a < b && IsXmlSpace(part[a])) ++a;
    while (b > a && IsXmlSpace(part[b - 1])) --b;
    const std::optional<double> d = ParseDouble(std::string_view(part).substr(a, b - a));
    if (!d || !std::isfinite(*d)) {
      v.clear();
      break;
    }
    v.push_back(*d);
  }
  if (v.size() != 3)
    throw InputError(source, field,
                     "expected paper, random, random_seeing or a pose x,y,theta [m, m, rad], got '" + text + "'");
  s.kind = Kind::kPose;
  s.pose = Pose(v[0], v[1], WrapAngle(v[2]));
  return s;
}

std::string KidnapSpec::Label() const {
  switch (kind) {
    case Kind::kScenario:
      return "paper";
    case Kind::kRandom:
      return "random";
    case Kind::kRandomSeeing:
      return "random_seeing";
    case Kind::kPose:
      return Format("pose(%g,%g,%g)", pose[0], pose[1], pose[2]);
  }
  return "?";
}

Pose DrawKidnapPose(const Scenario& scenario, std::uint64_t seed, bool must_see_landmark, double clearance_m) {
  const double radius = scenario.robot_radius_m + clearance_m;
  const CollisionMap map(scenario.world, CollisionMap::Options{0.5, std::max(1.5, radius + 0.5)});
  const LandmarkSensor sensor(scenario.landmarks, scenario.sensor, map);
  const Bounds& b = scenario.world.bounds;
  Rng rng(seed, StreamPurpose::kKidnap, {1});
  std::vector<int> visible;
  for (int attempt = 0; attempt < 100000; ++attempt) {
    const Pose p(rng.Uniform(b.x_min, b.x_max), rng.Uniform(b.y_min, b.y_max), rng.Uniform(-kPi, kPi));
    if (!map.IsDiskFree(Position(p), radius)) continue;
    if (must_see_landmark) {
      sensor.VisibleLandmarks(p, &visible);
      if (visible.empty()) continue;
    }
    return p;
  }
  throw InputError(scenario.source, "kidnap",
                   must_see_landmark ? "no collision-free pose that sees a landmark was found in 100,000 draws"
                                     : "no collision-free pose was found in 100,000 draws");
}

Scenario WithKidnap(const Scenario& scenario, const KidnapSpec& spec, std::uint64_t seed) {
  Scenario s = scenario;
  switch (spec.kind) {
    case KidnapSpec::Kind::kScenario:
      break;
    case KidnapSpec::Kind::kPose: {
      const CollisionMap map(scenario.world);
      if (!map.IsDiskFree(Position(spec.pose), scenario.robot_radius_m))
        throw InputError(scenario.source, "kidnap",
                         "the kidnap pose " + spec.Label() + " is in collision (or outside the bounds)");
      s.kidnap = spec.pose;
      break;
    }
    case KidnapSpec::Kind::kRandom:
    case KidnapSpec::Kind::kRandomSeeing:
      s.kidnap = DrawKidnapPose(scenario, seed, spec.kind == KidnapSpec::Kind::kRandomSeeing);
      break;
  }
  return s;
}

EpisodeResult RunEpisode(const RecoveryWorld& world, const PlannerConfig& config, MissionKind mission,
                         std::uint64_t seed, const Executor& executor, const EpisodeOptions& options) {
  trace::Span span("episode");
  span.Arg("seed", static_cast<long long>(seed)).Arg("threads", executor.NumThreads());
  EpisodeResult result;
  result.mission = mission;
  const Scenario& sc = world.scenario();
  if (!sc.kidnap) throw InputError(sc.source, "kidnap", "a kidnap pose is required (both missions kidnap the robot)");
  if (mission == MissionKind::kFull) {
    result.full = RunMission(world, config, config.firm, config.mission, seed, executor, options.observer,
                             options.roadmap, options.offline_roadmap, options.planner);
    result.recovery = result.full.recovery;
  } else {
    RobotState robot{*sc.kidnap, 0};
    result.recovery = Recover(world, config, seed, executor, options.observer, &robot, config.execution.max_steps,
                              options.final_belief, nullptr, options.planner);
  }
  return result;
}

std::string EpisodeResultToJson(const EpisodeResult& result, int indent) {
  return result.mission == MissionKind::kFull ? MissionRecordToJson(result.full, indent)
                                              : RecoveryRecordToJson(result.recovery, indent);
}

}  // namespace m3p
