#include "m3p/planning/roadmap_nodes.hpp"

#include "m3p/common/rng.hpp"

namespace m3p {

std::vector<Pose> SampleRoadmapNodes(const CollisionMap& map, double robot_radius_m, const RoadmapNodeParams& params,
                                     std::uint64_t seed) {
  Rng rng(seed, StreamPurpose::kRoadmapNodes);
  const Bounds& b = map.bounds();
  const double r = robot_radius_m + params.clearance_m;
  std::vector<Pose> nodes;
  nodes.reserve(params.count);
  const long long max_attempts = static_cast<long long>(params.count) * params.max_attempts_per_node;
  for (long long attempt = 0; attempt < max_attempts && static_cast<int>(nodes.size()) < params.count; ++attempt) {
    // One draw per statement: argument evaluation order is unspecified.
    const double x = rng.Uniform(b.x_min, b.x_max);
    const double y = rng.Uniform(b.y_min, b.y_max);
    const double theta = rng.Uniform(-kPi, kPi);
    const Vec2 p(x, y);
    if (map.IsDiskFree(p, r)) nodes.emplace_back(p.x(), p.y(), theta);
  }
  return nodes;
}

const ParamDecls<RoadmapNodeParams>& RoadmapNodeParamDecls() {
  static const ParamDecls<RoadmapNodeParams> decls = [] {
    ParamDecls<RoadmapNodeParams> d;
    // --- Roadmap nodes and the uniqueness graph (Algorithm 4) ---
    // Bounded by memory (limits.hpp): the uniqueness graph may join every pair of nodes.
    d.Int("count", "nodes", 1, 5000, "roadmap nodes sampled for the uniqueness graph (and FIRM)",
          &RoadmapNodeParams::count);
    d.Real("clearance_m", "m", 0, 10, "extra clearance of a roadmap node beyond the robot radius",
           &RoadmapNodeParams::clearance_m);
    return d;
  }();
  return decls;
}

}  // namespace m3p
