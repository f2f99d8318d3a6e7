#pragma once
// A candidate policy of NBM3P: open-loop controls that take one mode to its target node.

#include <string>
#include <vector>

#include "m3p/common/types.hpp"
#include "m3p/planning/path_processing.hpp"

namespace m3p {

struct CandidatePolicy {
  int source_mode = -1;       ///< index of the mode (in the belief it was planned for) it came from
  int source_label = -1;      ///< that mode's stable label
  int target_node = -1;       ///< uniqueness-graph node it drives the mode to
  Pose start = Pose::Zero();  ///< the mode's mean when planned
  Pose target = Pose::Zero();
  std::vector<Pose> waypoints;  ///< the path the controls follow (start ... target)
  std::vector<Control> controls;
  double path_length_m = 0.0;      ///< length of `waypoints`
  PathRefinementStats refinement;  ///< what the path post-processor did
  std::string controls_kind;       ///< "turn_and_drive" or "track": how `controls` were made
  bool tracking_fallback = false;  ///< tracking was asked for but its nominal trajectory was not valid
};

}  // namespace m3p
