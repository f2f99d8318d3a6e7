#include "m3p/planning/path_processing.hpp"

#include <algorithm>
#include <cmath>

#include "m3p/common/error.hpp"
#include "m3p/planning/ceres_smoother.hpp"

namespace m3p {

double PathLength(const std::vector<Pose>& path) {
  double len = 0.0;
  for (std::size_t i = 1; i < path.size(); ++i) len += (Position(path[i]) - Position(path[i - 1])).norm();
  return len;
}

double PathMinClearance(const CollisionMap& map, const std::vector<Pose>& path, double step_m) {
  double best = map.options().max_radius_m;
  if (path.empty()) return best;
  best = std::min(best, map.Clearance(Position(path.front())));
  for (std::size_t i = 1; i < path.size(); ++i) {
    const Vec2 a = Position(path[i - 1]), b = Position(path[i]);
    const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step_m)));
    for (int k = 1; k <= steps; ++k)
      best = std::min(best, map.Clearance(a + (b - a) * (static_cast<double>(k) / steps)));
  }
  return best;
}

namespace {

// Statistics of a post-processor that runs no optimiser.
ProcessedPath Unrefined(const std::vector<Pose>& input, std::vector<Pose> output, const CollisionMap& map) {
  ProcessedPath out;
  out.stats.length_before_m = PathLength(input);
  out.stats.min_clearance_before_m = PathMinClearance(map, input);
  out.stats.length_after_m = PathLength(output);
  out.stats.min_clearance_after_m = PathMinClearance(map, output);
  out.coarse_waypoints = output;
  out.waypoints = std::move(output);
  return out;
}

}  // namespace

ProcessedPath IdentityPostProcessor::Process(const std::vector<Pose>& path, const PlanValidity& validity) const {
  return Unrefined(path, path, *validity.map);
}

std::vector<Pose> ShortcutPath(const std::vector<Pose>& path, const PlanValidity& validity) {
  if (path.size() <= 2) return path;
  std::vector<Pose> out{path.front()};
  std::size_t i = 0;
  while (i + 1 < path.size()) {
    std::size_t next = i + 1;
    for (std::size_t j = path.size() - 1; j > i + 1; --j) {
      if (validity.MotionValid(Position(path[i]), Position(path[j]))) {
        next = j;
        break;
      }
    }
    out.push_back(path[next]);
    i = next;
  }
  return out;
}

ProcessedPath ShortcutPostProcessor::Process(const std::vector<Pose>& path, const PlanValidity& validity) const {
  return Unrefined(path, ShortcutPath(path, validity), *validity.map);
}

std::unique_ptr<PathPostProcessor> MakePathPostProcessor(const std::string& name, const CollisionMap& map,
                                                         const CeresSmootherParams& ceres) {
  if (name == "none") return std::make_unique<IdentityPostProcessor>();
  if (name == "shortcut") return std::make_unique<ShortcutPostProcessor>();
  if (name == "ceres") return std::make_unique<CeresPathSmoother>(map, ceres);
  throw InputError("planner configuration", "path_post_processor",
                   "expected none, shortcut or ceres, got '" + name + "'");
}

std::unique_ptr<PathPostProcessor> MakePathPostProcessor(const std::string& name, const CollisionMap& map) {
  return MakePathPostProcessor(name, map, CeresSmootherParams{});
}

}  // namespace m3p
