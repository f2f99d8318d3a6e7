#pragma once
// The optimal bound as the recovery records it (issue 21; planning/oracle.hpp): an evaluation after
// Algorithm 1, like the truth monitor (sim/truth_monitor.hpp), that no planner reads. From the generated
// belief's modes and the true pose it computes the least travel after which every wrong mode has been
// contradicted (oracle_distance_m: exact, or a lower bound, and which), and once the recovery has ended,
// for a correct localization, the competitive ratio distance_m / oracle_distance_m and the ratio against
// Dudek, Romanik and Whitesides' (k - 1) x tour for k hypotheses, distance_m / ((k - 1) oracle_distance_m).

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/planning/models.hpp"
#include "m3p/planning/oracle.hpp"
#include "m3p/sim/planner_config.hpp"
#include "m3p/sim/recovery.hpp"

namespace m3p {

/// What contradicts a mode under this configuration: the belief's measurement rules, the bumper
/// (execution.bump_sensing), the free-space rule (execution.remove_impossible_modes, or the bumper's
/// no-bump evidence) at the smallest bump tolerance.
OracleRules OracleRulesOf(const PlannerConfig& config);

/// Computes the bound for the generated belief at the truth into rec->oracle_* (config.oracle.enabled).
void RecordOracle(const Models& models, const PlannerConfig& config, const GaussianMixture& belief, const Pose& truth,
                  RecoveryRecord* rec);

/// The competitive ratios of a finished recovery (rec->correct, rec->distance_m): unset unless the
/// localization is correct and the bound is finite and positive.
void FinishOracle(RecoveryRecord* rec);

}  // namespace m3p
