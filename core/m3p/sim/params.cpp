#include "m3p/sim/params.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "m3p/common/error.hpp"
#include "m3p/common/format.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/common/tolerant_xml.hpp"
#include "m3p/sim/registry.hpp"

namespace m3p {

namespace {

using C = PlannerConfig;

std::vector<ParamInfo> MakeParams() {
  ParamDecls<C> all;
  // --- The planner and its swappable steps ---
  all.Choice("planner", RegisteredPlannerNames(),
             "the planner (a registered one: m3p params lists them with their docs)",
             [](C& c) -> std::string& { return c.planner; });
  all.Choice("belief", RegisteredBeliefNames(),
             "the robot's belief (a registered one: gmm, the mixture of Algorithms 1-2, or particles, the "
             "particle filter's clusters as the modes)",
             [](C& c) -> std::string& { return c.belief; });
  all.Choice("post_process", PathPostProcessorNames(),
             "path post-processing between RRT* and the controls (ceres: planning/ceres_smoother.hpp)",
             [](C& c) -> std::string& { return c.path_post_processor; });
  all.Mount(
      "ceres.", +[](C& c) -> CeresSmootherParams& { return c.ceres; }, CeresSmootherParamDecls());
  all.Mount(
      "gmm.", +[](C& c) -> GmmParams& { return c.gmm; }, GmmParamDecls());
  all.Mount(
      "measurement.", +[](C& c) -> MeasurementUpdateParams& { return c.gmm.measurement; },
      MeasurementUpdateParamDecls());
  all.Mount(
      "initial_belief.", +[](C& c) -> InitialBeliefParams& { return c.initial_belief; }, InitialBeliefParamDecls());
  all.Mount(
      "roadmap.", +[](C& c) -> RoadmapNodeParams& { return c.roadmap; }, RoadmapNodeParamDecls());
  all.Mount(
      "uniqueness.", +[](C& c) -> UniquenessGraphParams& { return c.uniqueness; }, UniquenessGraphParamDecls());
  all.Mount(
      "targets.", +[](C& c) -> TargetSelectionParams& { return c.nbm3p.targets; }, TargetSelectionParamDecls());
  all.Mount(
      "rrt.", +[](C& c) -> RrtStarParams& { return c.nbm3p.rrt; }, RrtStarParamDecls());
  all.Mount(
      "nbm3p.", +[](C& c) -> Nbm3pParams& { return c.nbm3p; }, Nbm3pParamDecls());
  all.Mount(
      "distinguish.", +[](C& c) -> DistinguishParams& { return c.nbm3p.distinguish; }, DistinguishParamDecls());
  // --- Controls from a path (planning/controls.hpp, planning/path_tracking.hpp) ---
  all.Choice("controls", ControlsKindNames(),
             "turn_and_drive, track (continuous controls), or auto: track when post_process is ceres",
             [](C& c) -> std::string& { return c.nbm3p.controls; }).Probe("track");
  all.Mount(
      "tracking.", +[](C& c) -> PathTrackingParams& { return c.nbm3p.tracking; }, PathTrackingParamDecls());
  all.Mount(
      "rollout.", +[](C& c) -> RolloutParams& { return c.nbm3p.rollout; }, RolloutParamDecls());
  all.Mount(
      "exploration.", +[](C& c) -> ExplorationParams& { return c.exploration; }, ExplorationParamDecls());
  all.Mount(
      "local_search.", +[](C& c) -> LocalSearchParams& { return c.local_search; }, LocalSearchParamDecls());
  all.Mount(
      "entropy_greedy.", +[](C& c) -> EntropyGreedyParams& { return c.entropy_greedy; }, EntropyGreedyParamDecls());
  all.Mount(
      "pomcp.", +[](C& c) -> PomcpParams& { return c.pomcp; }, PomcpParamDecls());
  all.Mount(
      "oracle.", +[](C& c) -> OracleParams& { return c.oracle; }, OracleParamDecls());
  all.Mount(
      "execution.", +[](C& c) -> ExecutionParams& { return c.execution; }, ExecutionParamDecls());
  all.Mount(
      "lost_detector.", +[](C& c) -> LostDetectorParams& { return c.lost_detector; }, LostDetectorParamDecls());
  all.Mount(
      "shadow_pf.", +[](C& c) -> ShadowFilterParams& { return c.shadow_pf; }, ShadowFilterParamDecls());
  all.Mount(
      "pf.", +[](C& c) -> ParticleFilterParams& { return c.particle_filter; }, ParticleFilterParamDecls());
  all.Mount(
      "firm.", +[](C& c) -> FirmParams& { return c.firm; }, FirmParamDecls());
  all.Mount(
      "mission.", +[](C& c) -> MissionParams& { return c.mission; }, MissionParamDecls());
  return all.items();
}

std::vector<PlannerPreset> MakePresets() {
  return {
      {"nbm3p", "NBM3P with m3p's defaults (profiles/ALGORITHMS.md)", {}},
      {"random",
       "the paper's Remark 1 baseline: NBM3P's targets and candidates, the policy drawn at random",
       {{"planner", "random"}}},
      {"pf",
       "NBM3P on the particle filter: its clusters are the modes (issue 7's baseline belief)",
       {{"belief", "particles"}}},
      {"pf-random", "the random policy on the particle filter", {{"planner", "random"}, {"belief", "particles"}}},
      {"nbm3p_ceres",
       "NBM3P with every candidate path refined by Ceres and followed with continuous (tracking) controls",
       {{"post_process", "ceres"}}},
      {"nbm3p_paper",
       "NBM3P with the paper's rules as printed (documented fixes only): Algorithm 1's and 2's delta_w prune, "
       "Algorithm 4's targets, Algorithm 5's score with Algorithm 6's c_fail / k, every mode under the "
       "look-ahead, no exploration, no fallbacks, no budget",
       {{"execution.bumper", "false"},
        {"gmm.prune_rule", "paper"},
        {"gmm.impossible_rule", "mean_in_obstacle"},
        {"nbm3p.target_rule", "uniqueness_graph"},
        {"nbm3p.selection", "paper"},
        {"nbm3p.information", "modes"},
        {"rollout.collision_model", "paper"},
        {"nbm3p.skip_visited_targets", "false"},
        {"nbm3p.max_candidate_modes", "0"},
        {"exploration.max_planning_modes", "1000000000"},
        {"execution.lookahead_skips_accepted_modes", "false"},
        {"execution.fallback_targets_per_mode", "0"},
        {"execution.replan_every_change_up_to_modes", "1000000000"},
        {"execution.max_replans", "0"}}},
  };
}

// Levenshtein distance, for "did you mean" suggestions.
std::size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string Suggest(std::string_view name) {
  std::vector<std::pair<std::size_t, std::string>> scored;
  for (const ParamInfo& p : PlannerParams()) {
    std::size_t d = EditDistance(name, p.name);
    // A known suffix ("c_fail" for "rollout.c_fail") is as good as a near miss.
    const std::size_t dot = p.name.rfind('.');
    if (dot != std::string::npos && p.name.substr(dot + 1) == name) d = 0;
    scored.emplace_back(d, p.name);
  }
  std::stable_sort(scored.begin(), scored.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::string out;
  for (std::size_t i = 0; i < scored.size() && i < 3 && scored[i].first <= std::max<std::size_t>(3, name.size() / 3);
       ++i)
    out += (out.empty() ? "" : ", ") + scored[i].second;
  return out.empty() ? std::string() : " (did you mean " + out + "?)";
}

}  // namespace

const std::vector<ParamInfo>& PlannerParams() {
  static const std::vector<ParamInfo> params = MakeParams();
  return params;
}

const ParamInfo* FindPlannerParam(std::string_view name) {
  for (const ParamInfo& p : PlannerParams())
    if (p.name == name) return &p;
  return nullptr;
}

void SetPlannerParam(PlannerConfig* config, const std::string& name, const std::string& value,
                     const std::string& source, const std::string& field) {
  const std::string where = field.empty() ? name : field;
  const ParamInfo* p = FindPlannerParam(name);
  if (!p)
    throw InputError(source, where,
                     "unknown planner parameter '" + name + "'" + Suggest(name) + " (m3p params lists them all)");
  if (!p->set(config, value)) throw InputError(source, where, "expected " + p->Expected() + ", got '" + value + "'");
}

std::vector<std::pair<std::string, std::string>> DescribeConfig(const PlannerConfig& config) {
  std::vector<std::pair<std::string, std::string>> out;
  out.reserve(PlannerParams().size());
  for (const ParamInfo& p : PlannerParams()) out.emplace_back(p.name, p.get(config));
  return out;
}

std::string ConfigFingerprint(const PlannerConfig& config) {
  std::uint64_t h = 0x6d3370c0ffeeull;
  for (const auto& [name, value] : DescribeConfig(config)) {
    for (char ch : name) h = Mix64(h ^ static_cast<unsigned char>(ch));
    h = Mix64(h ^ 0x3d);
    for (char ch : value) h = Mix64(h ^ static_cast<unsigned char>(ch));
    h = Mix64(h ^ 0x0a);
  }
  return Format("%016llx", static_cast<unsigned long long>(h));
}

const std::vector<PlannerPreset>& PlannerPresets() {
  static const std::vector<PlannerPreset> presets = MakePresets();
  return presets;
}

const PlannerPreset* FindPlannerPreset(std::string_view name) {
  for (const PlannerPreset& p : PlannerPresets())
    if (p.name == name) return &p;
  return nullptr;
}

namespace {

bool Reads(const std::vector<std::string>& reads, std::string_view name) {
  for (const std::string& r : reads)
    if (r == name || (!r.empty() && r.back() == '.' && name.substr(0, r.size()) == r)) return true;
  return false;
}


// The shadow particle filter reads the particle filter's parameters whatever the belief.
const std::vector<std::string>& ShadowReads() {
  static const std::vector<std::string> reads{"pf."};
  return reads;
}

// The conditions under which a parameter that some part reads can matter at all.
struct ParamCondition {
  std::vector<std::string> names;  ///< names or prefixes ("ceres.")
  bool (*holds)(const PlannerConfig&);
  const char* needs;
  std::vector<std::pair<std::string, std::string>> enable;  ///< overrides under which it holds
};
const std::vector<ParamCondition>& Conditions() {
  static const std::vector<ParamCondition> conditions = {
      {{"ceres."},
       [](const C& c) { return c.path_post_processor == "ceres"; },
       "post_process = ceres",
       {{"post_process", "ceres"}}},
      {{"tracking."},
       [](const C& c) {
         return c.nbm3p.controls == "track" || (c.nbm3p.controls == "auto" && c.path_post_processor == "ceres");
       },
       "tracked controls (controls = track, or auto with post_process = ceres)",
       {{"controls", "track"}}},
      {{"execution.bump_tolerance_sigmas", "execution.bump_tolerance_min_m", "execution.bump_contact_update",
        "exploration.bump_max_drive_m", "exploration.bump_max_uninformative_motions"},
       [](const C& c) { return c.execution.bumper; },
       "the robot's bumper in use (execution.bumper = true, and a scenario robot with robot.bumper)",
       {{"execution.bumper", "true"}}},
      {{"gmm.prune_relative", "gmm.prune_mass_budget"},
       [](const C& c) { return c.gmm.prune_rule != PruneRule::kPaper; },
       "gmm.prune_rule = negligible or unexplained",
       {{"gmm.prune_rule", "negligible"}}},
      {{"gmm.prune_strong_relative"},
       [](const C& c) { return c.gmm.prune_rule == PruneRule::kUnexplained; },
       "gmm.prune_rule = unexplained",
       {{"gmm.prune_rule", "unexplained"}}},
            {{"gmm.impossible_margin_sigmas", "gmm.impossible_min_margin_m"},
       [](const C& c) { return c.gmm.impossible_rule == ImpossibleRule::kRobotDisk; },
       "gmm.impossible_rule = robot_disk (and a robot without a bumper: a bumper's free-space rule is its own)",
       {{"gmm.impossible_rule", "robot_disk"}, {"execution.bumper", "false"}}},
      // Documented, not refused (the configuration cannot see the scenario's robot): these rules are a
      // robot's without a bumper; with one, its own (execution.bump_* and exploration.bump_*) apply.
      {{"gmm.impossible_rule", "exploration.max_drive_m", "exploration.constraint_margin_m",
        "exploration.max_uninformative_motions"},
       [](const C&) { return true; }, "a robot without a bumper (robot.bumper false, or execution.bumper = false)",
       {{"execution.bumper", "false"}}},
      // RRT*'s retries matter only when a run fails to reach its target.
      {{"rrt.attempts"}, [](const C&) { return true; }, "an RRT* run that fails (small rrt.iterations)",
       {{"rrt.iterations", "10"}}},
      {{"pf.kld_epsilon", "pf.kld_confidence"},
       [](const C& c) { return c.particle_filter.kld_sampling; },
       "pf.kld_sampling = true",
       {{"pf.kld_sampling", "true"}}},
      {{"pf.alpha_slow", "pf.alpha_fast", "pf.min_injection_fraction"},
       [](const C& c) { return c.particle_filter.augmented; }, "pf.augmented = true",
       {{"pf.augmented", "true"}, {"pf.min_injection_fraction", "0"}}},
      // Augmented MCL injects only when w_fast falls below w_slow by more than min_injection_fraction.
      {{"pf.augmented"}, [](const C&) { return true; }, "injections (pf.min_injection_fraction low enough)",
       {{"pf.min_injection_fraction", "0"}}},
      {{"firm.stabilizer_timeout"}, [](const C&) { return true; }, "a stabilizer that times out",
       {{"firm.stabilizer_step_limit", "5"}}},
      {{"mission.default_kidnap_step"}, [](const C&) { return true; }, "a scenario without a kidnap_trigger", {}},
      // The heading spacing separates source modes that the distance spacing would merge.
      {{"nbm3p.candidate_spacing_rad"}, [](const C&) { return true; }, "source modes close in position",
       {{"nbm3p.candidate_spacing_m", "50"}}},
      {{"pf.roughening_scale"},
       [](const C& c) { return c.particle_filter.roughen; },
       "pf.roughen = true",
       {{"pf.roughen", "true"}}},
      // With a bumper a collision is an outcome the robot senses, not a risk: the bound on it matters for a
      // robot without one (a scenario whose robot has none, or execution.bumper = false). The
      // configuration cannot see the scenario, so this is documented, not refused.
      {{"exploration.max_collision_risk"}, [](const C&) { return true; },
       "a robot without a bumper (robot.bumper false, or execution.bumper = false)", {{"execution.bumper", "false"}}},
      {{"rollout.agreement_sigmas"},
       [](const C& c) { return c.nbm3p.rollout.model == "fast"; },
       "rollout.model = fast",
       {{"rollout.model", "fast"}}},
      {{"nbm3p.max_collision_risk"},
       [](const C& c) { return c.nbm3p.selection == PolicySelection::kChanceConstrained; },
       "nbm3p.selection = chance_constrained",
       {{"nbm3p.selection", "chance_constrained"}}},
      // Algorithm 6's collision charge enters only the paper's score (the chance-constrained rule
      // bounds the collision risk instead).
      {{"rollout.c_fail"},
       [](const C& c) { return c.nbm3p.selection == PolicySelection::kPaper; },
       "nbm3p.selection = paper",
       {{"nbm3p.selection", "paper"}}},
  };
  return conditions;
}

const ParamCondition* ConditionOf(std::string_view name) {
  for (const ParamCondition& c : Conditions())
    if (Reads(c.names, name)) return &c;
  return nullptr;
}

}  // namespace

std::string ParamInapplicability(const ParamInfo& param, const PlannerConfig& config) {
  const PlannerRegistration* planner = FindRegisteredPlanner(config.planner);
  const BeliefRegistration* belief = FindRegisteredBelief(config.belief);
  const bool read = Reads(LoopReads(), param.name) || (planner && Reads(planner->reads, param.name)) ||
                    (belief && Reads(belief->reads, param.name)) ||
                    (config.shadow_pf.enabled && Reads(ShadowReads(), param.name));
  if (!read)
    return "neither planner " + config.planner + " nor belief " + config.belief +
           " (nor the recovery loop) reads it (m3p params says which parameters apply to what)";
  const ParamCondition* cond = ConditionOf(param.name);
  if (cond && !cond->holds(config)) return std::string("it has no effect here: it needs ") + cond->needs;
  return {};
}

PlannerConfig MakePlannerConfig(const std::string& preset,
                                const std::vector<std::pair<std::string, std::string>>& overrides,
                                const std::string& source, const std::string& field,
                                const std::string& overrides_field) {
  const PlannerPreset* p = FindPlannerPreset(preset);
  // A registered planner without a preset of its own is the defaults with planner = its name.
  PlannerPreset registered;
  if (!p && FindRegisteredPlanner(preset)) {
    registered = {preset, "", {{"planner", preset}}};
    p = &registered;
  }
  if (!p) {
    std::string names;
    for (const PlannerPreset& q : PlannerPresets()) names += (names.empty() ? "" : ", ") + q.name;
    for (const std::string& q : RegisteredPlannerNames())
      if (!FindPlannerPreset(q)) names += ", " + q;
    throw InputError(source, field, "unknown planner '" + preset + "' (expected one of " + names + ")");
  }
  PlannerConfig config;
  for (const auto& [name, value] : p->overrides) SetPlannerParam(&config, name, value, "planner preset " + p->name);
  const std::string prefix = overrides_field.empty() ? field + ".set" : overrides_field;
  const std::string join = prefix.rfind("--", 0) == 0 ? " " : ".";
  for (const auto& [name, value] : overrides) SetPlannerParam(&config, name, value, source, prefix + join + name);
  // Every parameter set must matter to this configuration (the preset's own overrides too).
  auto check = [&](const std::string& name, const std::string& src, const std::string& where) {
    const std::string why = ParamInapplicability(*FindPlannerParam(name), config);
    if (!why.empty())
      throw InputError(src, where,
                       "does not apply to planner " + config.planner + " with belief " + config.belief + ": " + why);
  };
  for (const auto& [name, value] : p->overrides) check(name, "planner preset " + p->name, name);
  for (const auto& [name, value] : overrides) check(name, source, prefix + join + name);
  // Combinations no single parameter's range can refuse (planning/rollout.hpp).
  if (config.nbm3p.rollout.model == "fast" && config.nbm3p.rollout.collision_model == CollisionModel::kHypothesis)
    throw InputError(source, prefix + join + "rollout.collision_model",
                     "paper or avoidable with rollout.model = fast (hypothesis needs the exact model)");
  return config;
}

std::vector<std::pair<std::string, std::string>> ParamEnablers(const ParamInfo& param) {
  const ParamCondition* c = ConditionOf(param.name);
  return c ? c->enable : std::vector<std::pair<std::string, std::string>>{};
}

std::string ParamReaders(const ParamInfo& param) {
  std::string out;
  if (Reads(LoopReads(), param.name)) {
    out = "all";
  } else {
    std::string planners, beliefs;
    for (const PlannerRegistration& p : RegisteredPlanners())
      if (Reads(p.reads, param.name)) planners += (planners.empty() ? "" : ", ") + p.name;
    for (const BeliefRegistration& b : RegisteredBeliefs())
      if (Reads(b.reads, param.name)) beliefs += (beliefs.empty() ? "" : ", ") + b.name;
    if (!planners.empty()) out = "planners " + planners;
    if (!beliefs.empty()) out += (out.empty() ? "" : "; ") + std::string("beliefs ") + beliefs;
    if (Reads(ShadowReads(), param.name)) out += (out.empty() ? "" : "; ") + std::string("the shadow filter");
  }
  if (const ParamCondition* c = ConditionOf(param.name)) out += std::string(", with ") + c->needs;
  return out;
}

std::string ParamsMarkdownTable() {
  const PlannerConfig defaults;
  std::ostringstream out;
  out << "| parameter | default | unit | valid | applies to | meaning |\n|---|---|---|---|---|---|\n";
  for (const ParamInfo& p : PlannerParams()) {
    std::string valid;
    switch (p.kind) {
      case ParamKind::kReal:
        valid = Format("[%g, %g]", p.min, p.max);
        break;
      case ParamKind::kInt:
        valid = Format("[%.0f, %.0f]", p.min, p.max);
        break;
      case ParamKind::kBool:
        valid = "true, false";
        break;
      case ParamKind::kChoice:
        for (std::size_t i = 0; i < p.choices.size(); ++i) valid += (i ? ", " : "") + p.choices[i];
        break;
    }
    std::string def = p.get(defaults);
    if (p.kind == ParamKind::kReal) def = Format("%g", std::stod(def));
    out << "| `" << p.name << "` | " << def << " | " << p.unit << " | " << valid << " | " << ParamReaders(p) << " | "
        << p.doc << " |\n";
  }
  return out.str();
}

}  // namespace m3p
