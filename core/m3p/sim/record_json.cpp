#include "m3p/sim/record_json.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

namespace m3p {

namespace {

nlohmann::json PoseJson(const Pose& p) { return nlohmann::json::array({p[0], p[1], p[2]}); }

nlohmann::json RecoveryJson(const RecoveryRecord& r) {
  nlohmann::json j;
  j["scenario"] = r.scenario;
  j["planner"] = r.planner;
  j["belief"] = r.belief;
  j["seed"] = r.seed;
  j["threads"] = r.threads;
  j["localized"] = r.localized;
  j["correct"] = r.correct;
  j["wrong_localization"] = r.wrong_localization;
  j["collided"] = r.collided;
  j["termination"] = r.termination;
  j["unsolvable_reason"] = r.unsolvable_reason;
  j["steps"] = r.steps;
  j["distance_m"] = r.distance_m;
  j["belief_generation_s"] = r.belief_generation_s;
  j["belief_update_s"] = r.belief_update_s;
  j["belief_update_per_step_s"] = r.steps > 0 ? r.belief_update_s / r.steps : 0.0;
  j["planning_compute_s"] = r.planning_compute_s;
  j["wall_s"] = r.wall_s;
  j["initial_belief"] = {{"samples", r.initial_samples},
                         {"prefilter_survivors", r.initial_prefilter_survivors},
                         {"iterations", r.initial_iterations},
                         {"modes", r.initial_modes}};
  nlohmann::json means = nlohmann::json::array();
  for (const Pose& p : r.initial_mode_means) means.push_back(PoseJson(p));
  j["initial_belief"]["mode_means"] = means;
  nlohmann::json replans = nlohmann::json::array();
  for (const ReplanRecord& p : r.replans) {
    nlohmann::json paths = nlohmann::json::array();
    for (std::size_t c = 0; c < p.candidate_paths.size(); ++c) {
      const PathRefinementStats& s = p.candidate_paths[c];
      paths.push_back({{"controls", c < p.candidate_controls.size() ? p.candidate_controls[c] : std::string()},
                       {"refined", s.attempted},
                       {"rejected", s.rejected},
                       {"length_before_m", s.length_before_m},
                       {"length_after_m", s.length_after_m},
                       {"min_clearance_before_m", s.min_clearance_before_m},
                       {"min_clearance_after_m", s.min_clearance_after_m},
                       {"solve_s", s.solve_s},
                       {"iterations", s.iterations},
                       {"points", s.points}});
    }
    replans.push_back({{"step", p.step},
                       {"reason", p.reason},
                       {"kind", p.kind},
                       {"modes_before", p.modes_before},
                       {"mode_labels", p.mode_labels},
                       {"targets", p.targets},
                       {"candidate_labels", p.candidate_labels},
                       {"candidates", p.candidates},
                       {"chosen", p.chosen},
                       {"chosen_source_label", p.chosen_source_label},
                       {"chosen_steps", p.chosen_steps},
                       {"best_score", p.best_score},
                       {"scores", p.scores},
                       {"risks", p.risks},
                       {"chosen_risk", p.chosen_risk},
                       {"chosen_information", p.chosen_information},
                       {"informative", p.informative},
                       {"targets_per_mode", p.targets_per_mode},
                       {"targets_s", p.targets_s},
                       {"candidates_s", p.candidates_s},
                       {"rollouts_s", p.rollouts_s},
                       {"pipeline_s", p.pipeline_s},
                       {"span_s", p.span_s},
                       {"compute_s", p.compute_s},
                       {"refinements", p.refinements},
                       {"refinements_rejected", p.refinements_rejected},
                       {"tracking_fallbacks", p.tracking_fallbacks},
                       {"refine_s", p.refine_s},
                       {"candidate_paths", paths}});
  }
  j["replans"] = replans;
  j["refinements"] = r.refinements;
  j["refinements_rejected"] = r.refinements_rejected;
  j["tracking_fallbacks"] = r.tracking_fallbacks;
  j["refine_s"] = r.refine_s;
  j["mode_history"] = r.mode_history;
  if (r.belief == "particles") {
    j["particle_history"] = r.particle_history;
    j["kld_bound_history"] = r.kld_bound_history;
  }
  if (r.shadow_enabled) {
    const ShadowFilterRecord& s = r.shadow_pf;
    const int executed = s.updates - r.initial_iterations;
    j["shadow_pf"] = {{"initial_particles", s.initial_particles},
                      {"localized", s.localized},
                      {"localized_step", s.localized_step},
                      {"correct", s.correct},
                      {"wrong", s.localized && !s.correct},
                      {"converged_at_end", s.converged_at_end},
                      {"correct_at_end", s.correct_at_end},
                      {"final_estimate", PoseJson(s.final_estimate)},
                      {"final_error_m", s.final_error_m},
                      {"final_error_rad", s.final_error_rad},
                      {"clusters_at_end", s.clusters_at_end},
                      {"updates", s.updates},
                      {"initial_compute_s", s.initial_compute_s},
                      {"step_compute_s", s.step_compute_s},
                      {"step_compute_per_step_s", executed > 0 ? s.step_compute_s / executed : 0.0},
                      {"particle_history", s.particle_history},
                      {"cluster_history", s.cluster_history},
                      {"kld_bound_history", s.kld_bound_history}};
  }
  j["kidnap_pose"] = PoseJson(r.kidnap_pose);
  j["final_true_pose"] = PoseJson(r.final_true_pose);
  j["final_estimate"] = PoseJson(r.final_estimate);
  j["final_error_m"] = r.final_error_m;
  j["final_error_rad"] = r.final_error_rad;
  j["uniqueness_graph"] = {{"nodes", r.uniqueness_nodes}, {"edges", r.uniqueness_edges}};
  j["exploration"] = {{"motions", r.exploration_motions}, {"steps", r.exploration_steps}};
  j["bumper"] = r.bumper;
  j["bumps"] = r.bumps;
  j["accepted_risk"] = r.accepted_risk;
  j["required_risk"] = r.required_risk;
  j["true_mode_lost_step"] = r.true_mode_lost_step;
  j["true_mode_lost_cause"] = r.true_mode_lost_cause;
  // The optimal bound (sim/oracle_bound.hpp): null where it was not computed or is not finite.
  auto number = [](bool have, double v) { return have && std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  j["oracle_status"] = r.oracle_computed ? r.oracle_status : std::string("disabled");
  j["oracle_distance_m"] = number(r.oracle_computed, r.oracle_distance_m);
  j["oracle_exact"] = r.oracle_computed ? nlohmann::json(r.oracle_exact) : nlohmann::json();
  j["oracle_wrong_modes"] = r.oracle_computed ? nlohmann::json(r.oracle_wrong_modes) : nlohmann::json();
  j["oracle_lattice_states"] = r.oracle_computed ? nlohmann::json(r.oracle_lattice_states) : nlohmann::json();
  j["oracle_compute_s"] = r.oracle_compute_s;
  j["competitive_ratio"] = number(r.competitive_ratio.has_value(), r.competitive_ratio.value_or(0.0));
  j["competitive_ratio_dudek"] = number(r.competitive_ratio_dudek.has_value(), r.competitive_ratio_dudek.value_or(0.0));
  return j;
}

}  // namespace

std::string RecoveryRecordToJson(const RecoveryRecord& r, int indent) { return RecoveryJson(r).dump(indent); }

std::string MissionRecordToJson(const MissionRecord& m, int indent) {
  nlohmann::json j;
  j["mission"] = "full";
  j["scenario"] = m.scenario;
  j["planner"] = m.recovery.planner;
  j["seed"] = m.seed;
  j["threads"] = m.threads;
  j["reached_goal"] = m.reached_goal;
  j["collided"] = m.collided;
  j["termination"] = m.termination;
  j["steps"] = m.steps;
  j["distance_m"] = m.distance_m;
  j["kidnapped_at_step"] = m.kidnapped_at_step;
  j["lost_detected_at_step"] = m.lost_detected_at_step;
  j["detection_delay_steps"] =
      (m.kidnapped_at_step >= 0 && m.lost_detected_at_step >= 0) ? m.lost_detected_at_step - m.kidnapped_at_step : -1;
  j["roadmap_loaded"] = m.roadmap_loaded;
  j["roadmap_build_s"] = m.roadmap_build_s;
  j["roadmap"] = {
      {"nodes", m.roadmap_nodes}, {"edges", m.roadmap_edges}, {"unobservable_nodes", m.roadmap_unobservable_nodes},
      {"mean_edge_success", m.roadmap_mean_edge_success}};
  j["policy_solve_s"] = m.policy_solve_s;
  j["stabilizer_timeouts"] = m.stabilizer_timeouts;
  j["rejoin_s"] = m.rejoin_s;
  nlohmann::json timeline = nlohmann::json::array();
  for (const MissionPhase& p : m.timeline)
    timeline.push_back({{"phase", p.name},
                        {"start_step", p.start_step},
                        {"end_step", p.end_step},
                        {"steps", p.end_step - p.start_step},
                        {"compute_s", p.compute_s}});
  j["timeline"] = timeline;
  j["initial_policy_nodes"] = m.initial_policy_nodes;
  j["final_policy_nodes"] = m.final_policy_nodes;
  j["final_true_pose"] = PoseJson(m.final_true_pose);
  j["goal_error_m"] = m.goal_error_m;
  j["wall_s"] = m.wall_s;
  // The recovery's own record, and its headline keys at the top level as for `--mission recover`.
  const nlohmann::json rec = RecoveryJson(m.recovery);
  j["recovery"] = rec;
  j["localized"] = m.recovered;
  j["correct"] = m.recovery_correct;
  for (const char* key : {"belief_generation_s", "planning_compute_s", "replans", "mode_history"}) j[key] = rec[key];
  return j.dump(indent);
}

}  // namespace m3p
