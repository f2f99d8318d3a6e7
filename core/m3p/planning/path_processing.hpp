#pragma once
// Path post-processing: the swappable step between a geometric planner (RRT*) and the conversion of
// its path into unicycle controls. m3p ships "none", a deterministic greedy "shortcut", and "ceres",
// a Ceres refinement into a smooth, dense path (planning/ceres_smoother.hpp); all sit behind the same
// interface and are chosen by name (PlannerConfig::path_post_processor).

#include <memory>
#include <string>
#include <vector>

#include "m3p/common/types.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/planning/rrt_star.hpp"

namespace m3p {

struct CeresSmootherParams;  // planning/ceres_smoother.hpp

/// What one post-processing call did to one candidate's path. Lengths are of the polylines (2-D),
/// clearances the smallest CollisionMap::Clearance along them (sampled every 5 cm, capped at the
/// map's max_radius_m). "Before" is the path the post-processor received (the RRT* path), "after"
/// the path it returned.
struct PathRefinementStats {
  bool attempted = false;  ///< an optimiser ran on this path (ceres)
  bool rejected = false;   ///< its result failed the validity check (or the solver failed): the input was kept
  double length_before_m = 0.0;
  double length_after_m = 0.0;
  double min_clearance_before_m = 0.0;
  double min_clearance_after_m = 0.0;
  double solve_s = 0.0;  ///< wall-clock time of the optimisation (problem set-up, solve, check)
  int iterations = 0;    ///< optimiser iterations
  int points = 0;        ///< points of the optimised (densified) path
};

/// A post-processed path.
struct ProcessedPath {
  std::vector<Pose> waypoints;  ///< start ... goal, every motion valid
  /// The polyline the refinement started from (the shortcut path when shortcut_first), kept for the
  /// turn-and-drive fallback; equal to `waypoints` when nothing was refined or the refinement was
  /// rejected.
  std::vector<Pose> coarse_waypoints;
  bool smooth = false;  ///< `waypoints` is an accepted smooth refinement, meant to be tracked
  PathRefinementStats stats;
};

class PathPostProcessor {
 public:
  virtual ~PathPostProcessor() = default;
  virtual std::string name() const = 0;
  /// Returns a path from the same start to the same goal whose states and motions are all valid under
  /// `validity`, with its statistics. Must be deterministic and thread safe (const, no shared mutable
  /// state): candidates are post-processed concurrently.
  virtual ProcessedPath Process(const std::vector<Pose>& path, const PlanValidity& validity) const = 0;
};

/// Leaves the path as it is.
class IdentityPostProcessor final : public PathPostProcessor {
 public:
  std::string name() const override { return "none"; }
  ProcessedPath Process(const std::vector<Pose>& path, const PlanValidity& validity) const override;
};

/// Greedy shortcut: from each kept waypoint, jump to the farthest later waypoint reachable by a
/// valid straight motion. No randomness; O(n^2) motion checks in the worst case.
std::vector<Pose> ShortcutPath(const std::vector<Pose>& path, const PlanValidity& validity);

class ShortcutPostProcessor final : public PathPostProcessor {
 public:
  std::string name() const override { return "shortcut"; }
  ProcessedPath Process(const std::vector<Pose>& path, const PlanValidity& validity) const override;
};

/// Length of the polyline through the waypoints' positions.
double PathLength(const std::vector<Pose>& path);

/// Smallest clearance (CollisionMap::Clearance) along the polyline, sampled at most `step_m` apart
/// (every vertex included); the map's max_radius_m for an empty path.
double PathMinClearance(const CollisionMap& map, const std::vector<Pose>& path, double step_m = 0.05);

/// The names MakePathPostProcessor accepts.
inline const std::vector<std::string>& PathPostProcessorNames() {
  static const std::vector<std::string> names{"none", "shortcut", "ceres"};
  return names;
}

/// Post-processors by name ("none", "shortcut", "ceres"); `map` is the collision map every later
/// PlanValidity refers to (the Ceres smoother samples its clearance field once, here). Throws
/// InputError for an unknown name or invalid Ceres parameters.
std::unique_ptr<PathPostProcessor> MakePathPostProcessor(const std::string& name, const CollisionMap& map,
                                                         const CeresSmootherParams& ceres);
/// The same with the default CeresSmootherParams.
std::unique_ptr<PathPostProcessor> MakePathPostProcessor(const std::string& name, const CollisionMap& map);

}  // namespace m3p
