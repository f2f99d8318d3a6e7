// m3p_recovery_sweep: recoveries from many kidnap poses, one line each and a summary, for measuring
// the robustness rules (profiles/ALGORITHMS.md, "Recovering from anywhere"). An interim tool until
// the study command (issue "Studies") lands; it runs the same Recover() that `m3p run --mission
// recover` runs.
//
//   m3p_recovery_sweep [--scenario S] [--poses N] [--first I] [--kidnap-seed K] [--seed-base B]
//                      [--paper-pose] [--seeds N] [--threads T] [--set key=value]... [--quiet]
//
// Trial i (i = first .. first+N-1) kidnaps the robot to RandomKidnapPose(map, radius, K, i) and runs
// with seed B + i; --paper-pose keeps the scenario's kidnap pose and runs seeds B .. B+N-1 instead.
// --set overrides a planner parameter (the keys are listed by --help-keys).

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "m3p/common/error.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/kidnap_poses.hpp"
#include "m3p/sim/record_json.hpp"
#include "m3p/sim/recovery.hpp"

namespace {

using Setter = std::function<void(m3p::PlannerConfig*, const std::string&)>;

double Num(const std::string& key, const std::string& v) {
  try {
    std::size_t used = 0;
    const double x = std::stod(v, &used);
    if (used == v.size()) return x;
  } catch (const std::exception&) {
  }
  throw m3p::InputError("--set", key, "a number, got '" + v + "'");
}
bool Flag(const std::string& key, const std::string& v) {
  if (v == "true" || v == "1") return true;
  if (v == "false" || v == "0") return false;
  throw m3p::InputError("--set", key, "true or false, got '" + v + "'");
}
template <typename E>
E Enum(const std::string& key, const std::string& v, const std::map<std::string, E>& names) {
  const auto it = names.find(v);
  if (it != names.end()) return it->second;
  std::string all;
  for (const auto& [n, e] : names) all += (all.empty() ? "" : ", ") + n;
  throw m3p::InputError("--set", key, "one of " + all + ", got '" + v + "'");
}

const std::map<std::string, Setter>& Setters() {
  using C = m3p::PlannerConfig;
  using S = const std::string&;
  static const std::map<std::string, Setter> setters = {
      {"planner", [](C* c, S v) { c->planner = v; }},
      {"gmm.prune_rule",
       [](C* c, S v) {
         c->gmm.prune_rule = Enum<m3p::PruneRule>(
             "gmm.prune_rule", v, {{"paper", m3p::PruneRule::kPaper}, {"negligible", m3p::PruneRule::kNegligible}});
       }},
      {"gmm.delta_w", [](C* c, S v) { c->gmm.delta_w = Num("gmm.delta_w", v); }},
      {"gmm.prune_relative", [](C* c, S v) { c->gmm.prune_relative = Num("gmm.prune_relative", v); }},
      {"gmm.prune_mass_budget", [](C* c, S v) { c->gmm.prune_mass_budget = Num("gmm.prune_mass_budget", v); }},
      {"gmm.unmatched_mahalanobis_sq",
       [](C* c, S v) { c->gmm.measurement.unmatched_mahalanobis_sq = Num("gmm.unmatched_mahalanobis_sq", v); }},
      {"nbm3p.selection",
       [](C* c, S v) {
         c->nbm3p.selection = Enum<m3p::PolicySelection>(
             "nbm3p.selection", v,
             {{"paper", m3p::PolicySelection::kPaper}, {"chance", m3p::PolicySelection::kChanceConstrained}});
       }},
      {"nbm3p.information",
       [](C* c, S v) {
         c->nbm3p.information = Enum<m3p::InformationMeasure>(
             "nbm3p.information", v,
             {{"modes", m3p::InformationMeasure::kModeCount},
              {"entropy", m3p::InformationMeasure::kWeightEntropy},
              {"modes_then_entropy", m3p::InformationMeasure::kModeCountThenEntropy}});
       }},
      {"nbm3p.target_rule",
       [](C* c, S v) {
         c->nbm3p.target_rule = Enum<m3p::TargetRule>(
             "nbm3p.target_rule", v,
             {{"uniqueness_graph", m3p::TargetRule::kUniquenessGraph},
              {"distinguishing", m3p::TargetRule::kDistinguishing}});
       }},
      {"nbm3p.max_collision_risk",
       [](C* c, S v) { c->nbm3p.max_collision_risk = Num("nbm3p.max_collision_risk", v); }},
      {"nbm3p.targets_per_mode",
       [](C* c, S v) { c->nbm3p.targets_per_mode = static_cast<int>(Num("nbm3p.targets_per_mode", v)); }},
      {"nbm3p.skip_visited_targets",
       [](C* c, S v) { c->nbm3p.skip_visited_targets = Flag("nbm3p.skip_visited_targets", v); }},
      {"nbm3p.max_candidate_modes",
       [](C* c, S v) { c->nbm3p.max_candidate_modes = static_cast<int>(Num("nbm3p.max_candidate_modes", v)); }},
      {"nbm3p.rollout.collision_model",
       [](C* c, S v) {
         c->nbm3p.rollout.collision_model = Enum<m3p::CollisionModel>(
             "nbm3p.rollout.collision_model", v,
             {{"paper", m3p::CollisionModel::kPaper}, {"hypothesis", m3p::CollisionModel::kHypothesis}});
       }},
      {"nbm3p.rollout.c_fail", [](C* c, S v) { c->nbm3p.rollout.c_fail = Num("nbm3p.rollout.c_fail", v); }},
      {"nbm3p.rollout.max_steps",
       [](C* c, S v) { c->nbm3p.rollout.max_steps = static_cast<int>(Num("nbm3p.rollout.max_steps", v)); }},
      {"exploration.max_collision_risk",
       [](C* c, S v) { c->exploration.max_collision_risk = Num("exploration.max_collision_risk", v); }},
      {"exploration.max_planning_modes",
       [](C* c, S v) {
         c->exploration.max_planning_modes = static_cast<int>(Num("exploration.max_planning_modes", v));
       }},
      {"execution.max_steps",
       [](C* c, S v) { c->execution.max_steps = static_cast<int>(Num("execution.max_steps", v)); }},
      {"execution.max_replans",
       [](C* c, S v) { c->execution.max_replans = static_cast<int>(Num("execution.max_replans", v)); }},
      {"execution.lookahead_skips_accepted_modes",
       [](C* c, S v) {
         c->execution.lookahead_skips_accepted_modes = Flag("execution.lookahead_skips_accepted_modes", v);
       }},
      {"execution.fallback_targets_per_mode",
       [](C* c, S v) {
         c->execution.fallback_targets_per_mode = static_cast<int>(Num("execution.fallback_targets_per_mode", v));
       }},
  };
  return setters;
}

// The paper's configuration: Algorithms 1-6 as printed (with the documented fixes), for comparison.
void ApplyPaper(m3p::PlannerConfig* c) {
  c->gmm.prune_rule = m3p::PruneRule::kPaper;
  c->nbm3p.selection = m3p::PolicySelection::kPaper;
  c->nbm3p.information = m3p::InformationMeasure::kModeCount;
  c->nbm3p.target_rule = m3p::TargetRule::kUniquenessGraph;
  c->nbm3p.rollout.collision_model = m3p::CollisionModel::kPaper;
  c->nbm3p.skip_visited_targets = false;
  c->nbm3p.max_candidate_modes = 0;
  c->exploration.max_planning_modes = 1 << 30;
  c->execution.lookahead_skips_accepted_modes = false;
  c->execution.fallback_targets_per_mode = 0;
  c->execution.max_replans = 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"m3p_recovery_sweep: NBM3P recoveries from many kidnap poses"};
  std::string scenario_name = "six_corridor";
  int poses = 20, first = 0, seeds = 0, threads = 1;
  std::uint64_t kidnap_seed = 1, seed_base = 1;
  bool paper_pose = false, quiet = false, help_keys = false, paper = false;
  std::vector<std::string> sets;
  std::string json_dir;
  app.add_option("--scenario", scenario_name, "Built-in scenario name or path")->capture_default_str();
  app.add_option("--poses", poses, "Number of random kidnap poses (trials)")->capture_default_str();
  app.add_option("--first", first, "Index of the first pose")->capture_default_str();
  app.add_option("--kidnap-seed", kidnap_seed, "Seed of the kidnap-pose stream")->capture_default_str();
  app.add_option("--seed-base", seed_base, "Trial i runs with seed seed-base + i")->capture_default_str();
  app.add_flag("--paper-pose", paper_pose, "Use the scenario's kidnap pose (trials differ by seed only)");
  app.add_option("--threads", threads, "Threads per trial")->capture_default_str();
  app.add_option("--set", sets, "key=value planner parameter override (repeatable)");
  app.add_flag("--paper", paper, "Start from the paper's configuration (Algorithms 1-6 as printed)");
  app.add_flag("--help-keys", help_keys, "List the keys --set accepts");
  app.add_flag("--quiet", quiet, "Print only the summary");
  app.add_option("--json-dir", json_dir, "Write each trial's record to DIR/trial_<i>.json");
  (void)seeds;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    if (help_keys) {
      for (const auto& [k, s] : Setters()) std::cout << k << '\n';
      return 0;
    }
    m3p::PlannerConfig config;
    if (paper) ApplyPaper(&config);
    for (const std::string& kv : sets) {
      const auto eq = kv.find('=');
      if (eq == std::string::npos) throw m3p::InputError("--set", kv, "key=value");
      const std::string key = kv.substr(0, eq);
      const auto it = Setters().find(key);
      if (it == Setters().end()) throw m3p::InputError("--set", key, "a known key (see --help-keys)");
      it->second(&config, kv.substr(eq + 1));
    }
    config.nbm3p.rollout.remove_impossible_modes = config.execution.remove_impossible_modes;
    (void)m3p::MakeMultiModalPlanner(config);
    const m3p::Scenario base = m3p::LoadScenario(scenario_name);
    const std::unique_ptr<m3p::Executor> executor = m3p::MakeExecutor(threads);
    const m3p::CollisionMap map(base.world);
    int correct = 0, wrong = 0, collided = 0, unsolvable = 0, other = 0, true_lost = 0, true_lost_unexplained = 0;
    std::vector<int> steps;
    double compute = 0.0, max_compute = 0.0;
    std::map<std::string, int> terminations;
    for (int t = 0; t < poses; ++t) {
      const int i = first + t;
      m3p::Scenario sc = base;
      if (!paper_pose) sc.kidnap = m3p::RandomKidnapPose(map, sc.robot_radius_m, kidnap_seed, i);
      const std::uint64_t seed = seed_base + i;
      const m3p::RecoveryWorld world(sc, config, seed);
      const m3p::RecoveryRecord r = m3p::RunRecovery(world, config, seed, *executor);
      if (!json_dir.empty()) {
        std::ofstream out(json_dir + "/trial_" + std::to_string(i) + ".json");
        out << m3p::RecoveryRecordToJson(r) << '\n';
      }
      correct += r.correct;
      wrong += r.wrong_localization;
      collided += r.collided;
      unsolvable += r.termination == "unsolvable";
      other += !r.correct && !r.wrong_localization && !r.collided && r.termination != "unsolvable";
      true_lost += r.true_mode_lost_step >= 0;
      true_lost_unexplained += r.true_mode_lost_cause == "pruned_unexplained";
      ++terminations[r.termination + (r.wrong_localization ? "(wrong)" : "")];
      if (r.correct) steps.push_back(r.steps);
      compute += r.planning_compute_s;
      max_compute = std::max(max_compute, r.planning_compute_s);
      if (!quiet)
        std::printf(
            "%4d seed %3llu kidnap (%6.2f %6.2f %6.2f) modes %4d -> %-22s %s steps %5d replans %3zu expl %3d risk "
            "%.3f true_lost %5d %-18s compute %7.3f s\n",
            i, static_cast<unsigned long long>(seed), (*sc.kidnap)[0], (*sc.kidnap)[1], (*sc.kidnap)[2],
            r.initial_modes, (r.termination + (r.unsolvable_reason.empty() ? "" : ":" + r.unsolvable_reason)).c_str(),
            r.correct ? "correct" : (r.wrong_localization ? "WRONG  " : "-      "), r.steps, r.replans.size(),
            r.exploration_motions, r.accepted_risk, r.true_mode_lost_step, r.true_mode_lost_cause.c_str(),
            r.planning_compute_s);
      std::fflush(stdout);
    }
    std::sort(steps.begin(), steps.end());
    std::printf(
        "summary: %d trials: correct %d (%.1f%%), wrong localization %d, collision %d, unsolvable %d, other %d; true "
        "mode lost %d (pruned after an unexplained measurement %d); median steps (correct) %d; planning compute mean "
        "%.3f s, max %.3f s\n",
        poses, correct, 100.0 * correct / std::max(1, poses), wrong, collided, unsolvable, other, true_lost,
        true_lost_unexplained, steps.empty() ? -1 : steps[steps.size() / 2], compute / std::max(1, poses),
        max_compute);
    std::printf("terminations:");
    for (const auto& [k, n] : terminations) std::printf(" %s %d", k.c_str(), n);
    std::printf("\n");
    return 0;
  } catch (const m3p::InputError& e) {
    std::cerr << "m3p_recovery_sweep: " << e.what() << '\n';
    return 2;
  }
}
