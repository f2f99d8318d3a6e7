#include "m3p/sim/kidnap_poses.hpp"

#include "m3p/common/error.hpp"
#include "m3p/common/rng.hpp"

namespace m3p {

Pose RandomKidnapPose(const CollisionMap& map, double robot_radius_m, std::uint64_t seed, std::uint64_t index,
                      const KidnapPoseParams& params) {
  Rng rng(seed, StreamPurpose::kKidnap, {index});
  const Bounds& b = map.bounds();
  const double r = robot_radius_m + params.clearance_m;
  for (int attempt = 0; attempt < params.max_attempts; ++attempt) {
    // One draw per statement: argument evaluation order is unspecified.
    const double x = rng.Uniform(b.x_min, b.x_max);
    const double y = rng.Uniform(b.y_min, b.y_max);
    if (!map.IsDiskFree(Vec2(x, y), r)) continue;
    const double theta = rng.Uniform(-kPi, kPi);
    return Pose(x, y, theta);
  }
  throw InputError("kidnap poses", "world", "free space for the robot disk (no free pose found)");
}

std::vector<Pose> RandomKidnapPoses(const CollisionMap& map, double robot_radius_m, std::uint64_t seed, int count,
                                    const KidnapPoseParams& params) {
  std::vector<Pose> out;
  out.reserve(count > 0 ? count : 0);
  for (int i = 0; i < count; ++i) out.push_back(RandomKidnapPose(map, robot_radius_m, seed, i, params));
  return out;
}

}  // namespace m3p
