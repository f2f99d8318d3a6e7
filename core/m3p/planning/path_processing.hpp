#pragma once
// Path post-processing: the swappable step between a geometric planner (RRT*) and the conversion of
// its path into unicycle controls. m3p ships a deterministic greedy shortcut; a Ceres smoother can
// take its place behind the same interface.

#include <memory>
#include <string>
#include <vector>

#include "m3p/common/types.hpp"
#include "m3p/planning/rrt_star.hpp"

namespace m3p {

class PathPostProcessor {
 public:
  virtual ~PathPostProcessor() = default;
  virtual std::string name() const = 0;
  /// Returns a path from the same start to the same goal whose motions are all valid under
  /// `validity`. Must be deterministic and thread safe (const, no shared mutable state).
  virtual std::vector<Pose> Process(const std::vector<Pose>& path, const PlanValidity& validity) const = 0;
};

/// Leaves the path as it is.
class IdentityPostProcessor final : public PathPostProcessor {
 public:
  std::string name() const override { return "none"; }
  std::vector<Pose> Process(const std::vector<Pose>& path, const PlanValidity&) const override { return path; }
};

/// Greedy shortcut: from each kept waypoint, jump to the farthest later waypoint reachable by a
/// valid straight motion. No randomness; O(n^2) motion checks in the worst case.
class ShortcutPostProcessor final : public PathPostProcessor {
 public:
  std::string name() const override { return "shortcut"; }
  std::vector<Pose> Process(const std::vector<Pose>& path, const PlanValidity& validity) const override;
};

/// Post-processors by name ("none", "shortcut"); throws std::invalid_argument for others.
std::unique_ptr<PathPostProcessor> MakePathPostProcessor(const std::string& name);

}  // namespace m3p
