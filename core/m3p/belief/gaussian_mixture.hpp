#pragma once
// Gaussian-mixture belief (eq. 1): b_k = sum_i w_i N(mu_i, Sigma_i), one EKF per mode.
//
// Update (eq. 2, eq. 3 and Algorithm 2 of the paper), per observation:
//   1. every mode runs its own association and EKF update (measurement_update.hpp), giving D_i^2;
//   2. w'_i = w_i exp(-D_i^2 / 2), normalised (computed in the log domain);
//   3. Algorithm 2's duration factor: if n_h != n_z or n_h != n_{z and h}, then
//        alpha = max(1 + n_z - n_zh, 1 + n_h - n_zh), beta += dt, gamma = exp(-c alpha beta),
//      else beta = max(beta - 1, 0) and gamma = 1 (the paper leaves gamma unassigned on that branch;
//      a mode that agrees with the observation is not penalised);
//   4. w_i = w'_i gamma, normalised again (the paper multiplies after normalising);
//   5. modes with w_i < delta_w are removed and the weights renormalised;
//   6. near-identical modes (position within merge_distance_m and wrapped heading within
//      merge_angle_rad of a heavier mode) are merged by moment matching.
// Invariants after every public mutation: weights positive and summing to 1, covariances
// symmetric positive definite, headings wrapped.

#include <vector>

#include "m3p/belief/gaussian.hpp"
#include "m3p/belief/measurement_update.hpp"
#include "m3p/common/executor.hpp"
#include "m3p/models/landmark_sensor.hpp"
#include "m3p/models/unicycle.hpp"

namespace m3p {

struct GmmParams {
  double delta_w = 0.01;                  ///< modes below this normalised weight are removed
  double gamma_rate = 1e-4;               ///< c of gamma = exp(-c alpha beta) in Algorithm 2
  double merge_distance_m = 0.05;         ///< merge modes closer than this ...
  double merge_angle_rad = 0.0523598776;  ///< ... and within this heading difference (3 degrees)
  MeasurementUpdateParams measurement;
  std::size_t parallel_grain = 64;  ///< modes per task when updating in parallel
};

struct Mode {
  Gaussian g;
  double weight = 0.0;
  double beta = 0.0;  ///< Algorithm 2's mismatch duration
  int label = 0;      ///< stable identity for reporting (survives merges as the heavier mode's)
};

/// What one update did, for observers and the lost detector.
struct GmmUpdateStats {
  int modes_before = 0;
  int modes_after = 0;
  int pruned = 0;
  int merged = 0;
};

class GaussianMixture {
 public:
  GaussianMixture() = default;
  explicit GaussianMixture(std::vector<Mode> modes) : modes_(std::move(modes)) { Normalize(); }

  const std::vector<Mode>& modes() const { return modes_; }
  std::vector<Mode>& mutable_modes() { return modes_; }
  std::size_t size() const { return modes_.size(); }
  bool empty() const { return modes_.empty(); }
  const Mode& operator[](std::size_t i) const { return modes_[i]; }

  /// Index of the heaviest mode (lowest index among equals).
  std::size_t MostLikely() const;

  /// EKF prediction of every mode.
  void Predict(const UnicycleModel& model, const Control& u, const Executor& ex = Serial());

  /// Steps 1-6 above. `dt_s` is Algorithm 2's beta increment.
  GmmUpdateStats Update(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                        const GmmParams& params, double dt_s, const Executor& ex = Serial());

  /// Same as Update but prunes modes lighter than `relative_delta_w` times the heaviest (used while
  /// Algorithm 1 still holds thousands of sample modes, where no mode can reach delta_w).
  GmmUpdateStats UpdateRelative(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                                const GmmParams& params, double dt_s, double relative_delta_w,
                                const Executor& ex = Serial());

  void Normalize();
  /// Removes modes with weight < threshold (never the heaviest); renormalises. Returns the count.
  int Prune(double threshold);
  /// Removes modes whose mean's position is blocked (inside an obstacle): the robot cannot be there.
  int RemoveImpossible(const CollisionMap& map);
  /// Merges near-identical modes (step 6). Returns the number of modes absorbed.
  int Merge(double distance_m, double angle_rad);

 private:
  GmmUpdateStats UpdateImpl(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                            const GmmParams& params, double dt_s, double threshold, bool relative, const Executor& ex);
  std::vector<Mode> modes_;
};

/// Moment-matched merge of a set of modes (wrapped headings), weights summed.
Mode MergeModes(const std::vector<const Mode*>& parts);

}  // namespace m3p
