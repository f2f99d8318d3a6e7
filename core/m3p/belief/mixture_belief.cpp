#include "m3p/belief/mixture_belief.hpp"

#include <algorithm>

namespace m3p {

MixtureBelief::MixtureBelief(const CollisionMap& map, const UnicycleModel& motion, const LandmarkSensor& sensor,
                             double robot_radius_m, const GmmParams& gmm, const InitialBeliefParams& initial,
                             int large_above_modes, std::uint64_t seed)
    : map_(&map),
      motion_(&motion),
      sensor_(&sensor),
      robot_radius_m_(robot_radius_m),
      gmm_(gmm),
      large_gmm_(gmm),
      initial_(initial),
      large_above_modes_(large_above_modes),
      seed_(seed) {
  large_gmm_.measurement.iterations = std::max(1, initial.iekf_iterations);
}

BeliefGenerationStats MixtureBelief::Generate(const SenseFn& sense, const Executor& ex) {
  InitialBeliefResult initial =
      GenerateInitialBelief(*map_, robot_radius_m_, *sensor_, *motion_, gmm_, initial_, seed_, sense, ex);
  mixture_ = std::move(initial.belief);
  return {initial.samples, initial.prefilter_survivors, initial.iterations};
}

void MixtureBelief::Move(const Control& u, const Executor& ex) {
  large_step_ = static_cast<int>(mixture_.size()) > large_above_modes_;
  mixture_.Predict(*motion_, u, ex);
}

void MixtureBelief::Bump(const Control& u, const BumpEvidence& e, const Executor& /*ex*/) {
  large_step_ = static_cast<int>(mixture_.size()) > large_above_modes_;
  mixture_.ApplyBump(*map_, *motion_, u, e.robot_radius_m, e.tolerance_sigmas, e.min_tolerance_m, e.max_tolerance_m,
                     e.contact_update);
}

void MixtureBelief::Observe(const std::vector<LandmarkObservation>& z, const Executor& ex) {
  mixture_.Update(*sensor_, z, large_step_ ? large_gmm_ : gmm_, motion_->params().dt_s, ex);
}

void MixtureBelief::ApplyFreeSpace(const FreeSpaceEvidence& e) {
  if (e.rule == FreeSpaceEvidence::Rule::kConfigured) {
    mixture_.RemoveImpossibleWith(*map_, e.radius_m, gmm_);
  } else {
    mixture_.RemoveColliding(*map_, e.radius_m, e.margin_sigmas, e.min_margin_m);
  }
}

}  // namespace m3p
