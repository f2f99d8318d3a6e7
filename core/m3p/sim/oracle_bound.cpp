#include "m3p/sim/oracle_bound.hpp"

#include <chrono>
#include <cmath>

#include "m3p/common/format.hpp"

namespace m3p {

OracleRules OracleRulesOf(const PlannerConfig& config) {
  OracleRules r;
  r.measurement = config.gmm.measurement;
  r.bump_sensing = config.execution.bump_sensing;
  r.collisions_contradict = config.execution.remove_impossible_modes || config.execution.bump_sensing;
  r.bump_tolerance_sigmas = config.execution.bump_tolerance_sigmas;
  r.bump_tolerance_m = config.execution.bump_tolerance_min_m;
  return r;
}

void RecordOracle(const Models& models, const PlannerConfig& config, const GaussianMixture& belief, const Pose& truth,
                  RecoveryRecord* rec) {
  const std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  int right = -1;
  const std::vector<int> wrong =
      WrongModes(belief, truth, config.execution.correct_position_m, config.execution.correct_heading_rad, &right);
  std::vector<Gaussian> modes;
  for (int i : wrong) modes.push_back(belief[i].g);
  const OracleResult r = ComputeOracle(models, config.oracle, OracleRulesOf(config), truth, modes,
                                       right >= 0 ? &belief[right].g : nullptr);
  rec->oracle_computed = true;
  rec->oracle_status = r.status;
  rec->oracle_exact = r.exact;
  rec->oracle_distance_m = r.distance_m;
  rec->oracle_wrong_modes = r.wrong_modes;
  rec->oracle_lattice_states = r.lattice_states;
  rec->oracle_compute_s = Seconds(t0, std::chrono::steady_clock::now());
}

void FinishOracle(RecoveryRecord* rec) {
  rec->competitive_ratio.reset();
  rec->competitive_ratio_dudek.reset();
  if (!rec->oracle_computed || !rec->correct || !std::isfinite(rec->oracle_distance_m) ||
      !(rec->oracle_distance_m > 0.0))
    return;
  rec->competitive_ratio = rec->distance_m / rec->oracle_distance_m;
  if (rec->oracle_wrong_modes > 0)
    rec->competitive_ratio_dudek = rec->distance_m / (rec->oracle_wrong_modes * rec->oracle_distance_m);
}

}  // namespace m3p
