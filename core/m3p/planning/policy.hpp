#pragma once
// A candidate policy of NBM3P: open-loop controls that take one mode to its target node.

#include <vector>

#include "m3p/common/types.hpp"

namespace m3p {

struct CandidatePolicy {
  int source_mode = -1;       ///< index of the mode (in the belief it was planned for) it came from
  int source_label = -1;      ///< that mode's stable label
  int target_node = -1;       ///< uniqueness-graph node it drives the mode to
  Pose start = Pose::Zero();  ///< the mode's mean when planned
  Pose target = Pose::Zero();
  std::vector<Pose> waypoints;  ///< the post-processed geometric path (start ... target)
  std::vector<Control> controls;
  double path_length_m = 0.0;
};

}  // namespace m3p
