#pragma once
// Roadmap nodes: valid poses sampled uniformly over the free space, deterministic from the seed.
// NBM3P's uniqueness graph is built on them, and FIRM reuses them as its belief-node means.

#include <cstdint>
#include <vector>

#include "m3p/common/param_decl.hpp"
#include "m3p/common/types.hpp"
#include "m3p/geometry/collision_map.hpp"

namespace m3p {

struct RoadmapNodeParams {
  int count = 300;            ///< nodes to sample
  double clearance_m = 0.15;  ///< extra clearance beyond the robot radius a node must have
  int max_attempts_per_node = 1000;
};

/// The fields of RoadmapNodeParams as parameters (sim/params.cpp mounts them as "roadmap.*").
const ParamDecls<RoadmapNodeParams>& RoadmapNodeParamDecls();

/// `count` poses whose disks of radius robot_radius + clearance are collision free, drawn from the
/// stream (seed, kRoadmapNodes). Fewer are returned only if the free space is (nearly) empty.
std::vector<Pose> SampleRoadmapNodes(const CollisionMap& map, double robot_radius_m, const RoadmapNodeParams& params,
                                     std::uint64_t seed);

}  // namespace m3p
