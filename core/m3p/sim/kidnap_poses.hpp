#pragma once
// Random kidnap poses: where a study, a test or a soak run puts the robot when it kidnaps it "anywhere".
//
// Pose `index` of run seed `seed` is drawn from the stream (seed, kKidnap, index) alone: position
// uniform over the bounds, rejected until the robot disk of radius robot_radius_m + clearance_m is
// collision free, heading uniform in [-pi, pi). Nothing requires the pose to see a landmark: a blind
// kidnap pose is part of "anywhere" (the recovery explores first, planning/exploration.hpp).

#include <cstdint>
#include <vector>

#include "m3p/common/types.hpp"
#include "m3p/geometry/collision_map.hpp"

namespace m3p {

struct KidnapPoseParams {
  double clearance_m = 0.0;        ///< extra clearance beyond the robot radius
  int max_attempts = 100000;       ///< rejection-sampling draws before giving up (InputError)
};

/// Kidnap pose `index` of seed `seed` (see the header comment). Throws InputError when no free pose
/// is found in max_attempts draws (a world with (almost) no free space).
Pose RandomKidnapPose(const CollisionMap& map, double robot_radius_m, std::uint64_t seed, std::uint64_t index,
                      const KidnapPoseParams& params = {});

/// Poses 0 .. count-1 of seed `seed`.
std::vector<Pose> RandomKidnapPoses(const CollisionMap& map, double robot_radius_m, std::uint64_t seed, int count,
                                    const KidnapPoseParams& params = {});

}  // namespace m3p
