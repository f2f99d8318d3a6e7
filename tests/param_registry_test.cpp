// The parameter registry against the parts that read it (issue 22): every parameter is read by some
// part (the recovery loop and mission, a registered planner, a registered belief, the shadow filter);
// where a configuration does not read it, setting it is refused (exit 2 at the command line); where it
// does, setting it to its probe value changes some record of a small probe corpus, run here for real,
// or, for a parameter declared compute-only (a task grain), changes none.
//
// The probe corpus (six_corridor): the paper's kidnap pose, a blind random kidnap pose (the large belief
// that explores first, cut at 400 steps) and the top-hall pose (where the bumper acts);
// the full mission for the mission's parameters (firm.*, mission.*, lost_detector.*). A parameter is probed under each part that claims it: a
// planner's parameters with that planner (on the mixture), a belief's with NBM3P on that belief, the
// loop's with NBM3P on every belief, the shadow filter's with the shadow on; a parameter with a
// condition of its own (ceres.* needs post_process = ceres) is probed with the condition made true
// (ParamEnablers).
#include <gtest/gtest.h>

#include "sanitized.hpp"

#include <cstdlib>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "m3p/common/error.hpp"
#include "m3p/sim/episode.hpp"
#include "m3p/sim/params.hpp"
#include "m3p/sim/registry.hpp"
#include "record_support.hpp"
#include "test_support.hpp"

namespace m3p {
namespace {

using Json = nlohmann::json;
using Overrides = std::vector<std::pair<std::string, std::string>>;

using test::StripTimings;

struct Episode {
  const char* name;
  MissionKind mission;
  KidnapSpec kidnap;
  std::uint64_t seed;
  Overrides limits;  // cut the episode short
  bool drop_trigger = false;  // the scenario without its kidnap trigger (the mission kidnaps by step)
  Overrides particle_limits = {};  // cut shorter on the particle belief (its replans cost more)
};

KidnapSpec Random() {
  KidnapSpec k;
  k.kind = KidnapSpec::Kind::kRandom;
  return k;
}

KidnapSpec At(const Pose& p) {
  KidnapSpec k;
  k.kind = KidnapSpec::Kind::kPose;
  k.pose = p;
  return k;
}

// The paper's pose (the whole recovery: the correctness tolerances act on its end); seed 4's random
// kidnap pose, which is blind (Algorithm 1 leaves 164 modes: exploration first); issue 8's top-hall pose
// (10, 29, 0), seed 3, where the robot with six_corridor's bumper bumps 4 times on the way (the bump
// rules act there; 1002 steps, 22 decisions).
const std::vector<Episode>& RecoverProbes() {
  static const std::vector<Episode> probes = {
      {"paper pose", MissionKind::kRecover, KidnapSpec{}, 7, {}},
      {"blind pose", MissionKind::kRecover, Random(), 4, {{"execution.max_steps", "400"}}},
      // A decision among several candidates on a belief of more than 32 modes (nbm3p.max_candidate_modes),
      // which the blind pose no longer reaches with Algorithm 1's rules of issue 23.
      {"random pose", MissionKind::kRecover, Random(), 36, {{"execution.max_steps", "400"}}},
      // On particles this pose replans at every step until the compute budget (71 s): cut at 250 steps.
      {"top hall", MissionKind::kRecover, At(Pose(10.0, 29.0, 0.0)), 3, {}, false, {{"execution.max_steps", "250"}}},
  };
  return probes;
}
const std::vector<Episode>& MissionProbes() {
  static const std::vector<Episode> probes = {
      {"full mission", MissionKind::kFull, KidnapSpec{}, 1, {}},
      {"full mission, kidnapped by step", MissionKind::kFull, KidnapSpec{}, 1, {{"mission.max_steps", "700"}}, true},
  };
  return probes;
}

bool MissionParam(const std::string& name) {
  return name.rfind("firm.", 0) == 0 || name.rfind("mission.", 0) == 0 || name.rfind("lost_detector.", 0) == 0;
}

// Runs the episode under (preset nbm3p + overrides); the timing-free record, or the error it threw.
std::string RunProbe(const Overrides& overrides, const Episode& e) {
  Overrides all = e.limits;
  for (const auto& [k, v] : overrides)
    if (k == "belief" && v == "particles") all.insert(all.end(), e.particle_limits.begin(), e.particle_limits.end());
  all.insert(all.end(), overrides.begin(), overrides.end());
  try {
    const PlannerConfig config = MakePlannerConfig("nbm3p", all, "param_registry_test");
    Scenario scenario = WithKidnap(test::SixCorridor(), e.kidnap, e.seed);
    if (e.drop_trigger) scenario.kidnap_trigger.reset();
    const RecoveryWorld world(scenario, config, e.seed);
    Json j = Json::parse(EpisodeResultToJson(RunEpisode(world, config, e.mission, e.seed, Serial()), -1));
    StripTimings(&j);
    return j.dump();
  } catch (const std::exception& ex) {
    return std::string("error: ") + ex.what();
  }
}

// A value other than the default that should change what the parameter governs.
std::string ProbeValue(const ParamInfo& p, const PlannerConfig& base) {
  if (!p.probe.empty()) return p.probe;
  const std::string now = p.get(base);
  switch (p.kind) {
    case ParamKind::kBool:
      return now == "true" ? "false" : "true";
    case ParamKind::kChoice:
      for (const std::string& c : p.choices)
        if (c != now) return c;
      return now;
    case ParamKind::kReal: {
      const double d = std::stod(now);
      if (d == 0.0) return std::to_string(std::min(p.max, 1.0));
      return ParamRealText(d * 4.0 <= p.max ? d * 4.0 : std::max(p.min, d / 4.0));
    }
    case ParamKind::kInt: {
      const long long d = std::stoll(now);
      if (d == 0) return "1";
      return std::to_string(static_cast<double>(d) * 2 <= p.max ? d * 2 : std::max<long long>(1, d / 2));
    }
  }
  return now;
}

struct Combo {
  std::string planner, belief;
  bool shadow = false;
  std::string Name() const { return planner + "/" + belief + (shadow ? "+shadow" : ""); }
  Overrides Base() const {
    Overrides o{{"planner", planner}, {"belief", belief}};
    if (shadow) o.push_back({"shadow_pf.enabled", "true"});
    return o;
  }
};

bool Claims(const std::vector<std::string>& reads, const std::string& name) {
  for (const std::string& r : reads)
    if (r == name || (!r.empty() && r.back() == '.' && name.rfind(r, 0) == 0)) return true;
  return false;
}

// The parts that claim `p`, as the combinations it is probed under.
std::vector<Combo> CombosFor(const ParamInfo& p) {
  std::vector<Combo> out;
  auto add = [&](Combo c) {
    for (const Combo& o : out)
      if (o.Name() == c.Name()) return;
    out.push_back(std::move(c));
  };
  if (Claims(LoopReads(), p.name))
    for (const std::string& b : RegisteredBeliefNames()) add({"nbm3p", b});
  for (const PlannerRegistration& r : RegisteredPlanners())
    if (Claims(r.reads, p.name)) add({r.name, "gmm"});
  for (const BeliefRegistration& r : RegisteredBeliefs())
    if (Claims(r.reads, p.name)) add({"nbm3p", r.name});
  if (out.empty() && p.name.rfind("pf.", 0) == 0) add({"nbm3p", "gmm", true});  // the shadow filter's
  return out;
}

TEST(ParamRegistry, EveryParameterIsReadBySomePart) {
  for (const ParamInfo& p : PlannerParams()) EXPECT_FALSE(ParamReaders(p).empty()) << p.name << " is read by nothing";
}

// Where a registered (planner, belief) does not read a parameter, setting it is an InputError that
// names it.
TEST(ParamRegistry, ParametersNothingReadsAreRefused) {
  int refused = 0;
  for (const std::string& planner : RegisteredPlannerNames())
    for (const std::string& belief : RegisteredBeliefNames()) {
      const Overrides base{{"planner", planner}, {"belief", belief}};
      const PlannerConfig config = MakePlannerConfig("nbm3p", base, "test");
      for (const ParamInfo& p : PlannerParams()) {
        if (ParamInapplicability(p, config).empty()) continue;
        Overrides o = base;
        o.push_back({p.name, ProbeValue(p, config)});
        try {
          (void)MakePlannerConfig("nbm3p", o, "cmd", "--planner", "--set");
          // A parameter whose own condition this very value makes true is applicable after all.
          const PlannerConfig set = MakePlannerConfig("nbm3p", o, "cmd");
          EXPECT_TRUE(ParamInapplicability(p, set).empty()) << p.name << " accepted for " << planner << "/" << belief;
        } catch (const InputError& e) {
          ++refused;
          EXPECT_NE(std::string(e.what()).find("--set " + p.name), std::string::npos) << e.what();
        }
      }
    }
  EXPECT_GT(refused, 20);
  // The example: the compute budget applies to the particle belief too.
  EXPECT_NO_THROW((void)MakePlannerConfig("pf", {{"execution.max_replans", "1"}}, "test"));
}

TEST(ParamRegistry, PresetsSetOnlyWhatTheirPartsRead) {
  for (const PlannerPreset& preset : PlannerPresets())
    EXPECT_NO_THROW((void)MakePlannerConfig(preset.name, {}, "test")) << preset.name;
}

// Parameters that act only in situations no probe episode reaches, per (planner/belief) combination
// (each found by probing: every value tried left the corpus's records unchanged), with where they act. The test still probes them: one
// that starts to change a record must leave this list (it fails), so the list never hides a parameter
// the corpus exercises. Each is a follow-up for a probe episode of its own.
struct Beyond {
  std::string param;
  std::set<std::string> combos;  // the (planner/belief) combinations it is beyond the corpus for
  std::string where;             // where it acts
};
const std::vector<Beyond>& BeyondTheCorpus() {
  static const std::vector<Beyond> beyond = {
      {"gmm.impossible_margin_sigmas", {"nbm3p/gmm"}, "robot_disk removals of modes grazing a wall (no probe mode grazes one)"},
      {"gmm.impossible_min_margin_m", {"nbm3p/gmm"}, "robot_disk removals of modes grazing a wall (no probe mode grazes one)"},
      {"measurement.margin_min_rad", {"nbm3p/gmm", "nbm3p/particles"}, "association of a bearing within the smallest heading margin"},
      {"nbm3p.skip_visited_targets", {"nbm3p/gmm", "random/gmm", "nbm3p/particles"}, "a mode that reaches its target with no mode removed"},
      {"exploration.max_drive_m", {"nbm3p/gmm"}, "an exploratory motion longer than the default bound (since the batch refit became the default, eighth session, nbm3p/gmm's probe explorations are shorter; the other combinations still reach it)"},
      {"distinguish.max_replay_error_m", {"nbm3p/gmm", "mlh/gmm", "random/gmm", "nbm3p/particles"}, "the indistinguishable verdict (twin rooms: robust_recovery_test)"},
      {"tracking.end_tolerance_m", {"nbm3p/gmm", "mlh/gmm", "random/gmm", "nbm3p/particles"}, "a tracked path whose noise-free end misses its target (1e-6 to 10 m: no change)"},
      {"exploration.max_uninformative_motions", {"nbm3p/particles", "nbm3p/gmm"}, "that many exploratory motions in a row expected to learn nothing without a bumper (the corpus's robot has one; the blind pose's mixture reached it before Algorithm 1's near-wall samples, issue 23)"},
      {"exploration.constraint_margin_m", {"nbm3p/gmm"}, "a mode removed while exploring because its disk shrunk by the margin collides (since Algorithm 1's near-wall samples, the blind pose's two exploratory motions remove the same modes at 0 and 0.3 m)"},
      {"exploration.bump_max_uninformative_motions", {"nbm3p/gmm", "mlh/gmm", "random/gmm", "nbm3p/particles"}, "... with the bumper's rules"},
      {"execution.lookahead_skips_accepted_modes", {"nbm3p/gmm"}, "a look-ahead collision of a mode whose risk the policy accepted"},
      {"execution.replan_every_change_up_to_modes", {"nbm3p/gmm"}, "replan trigger rule (recovery_loop_test, rule by rule)"},
      {"execution.replan_drop_fraction", {"nbm3p/gmm", "nbm3p/particles"}, "replan trigger rule (recovery_loop_test, rule by rule)"},
      {"execution.fallback_targets_per_mode", {"random/gmm", "nbm3p/particles"}, "a decision where no candidate of the primary targets is informative"},
      {"pomcp.collision_penalty", {"pomcp/gmm"}, "a simulated collision of the truth without a bumper (six_corridor's robot has one)"},
      {"exploration.plan_large_when_stuck", {"nbm3p/gmm", "mlh/gmm", "random/gmm"}, "a belief of more than max_planning_modes that cannot explore (rooms_test: rooms:256); the blind probe explores"},
      {"exploration.plan_large_max_modes", {"nbm3p/gmm", "mlh/gmm", "random/gmm"}, "the largest belief plan_large_when_stuck plans for (rooms_test: rooms:256); the blind probe explores"},
      {"firm.stabilizer_timeout", {"nbm3p/gmm", "nbm3p/particles"}, "a FIRM stabilizer that times out (none does on six_corridor)"},
      {"pf.min_injection_fraction", {"nbm3p/particles"}, "an augmented-MCL injection below the smallest fraction; the probe episode that reached it no longer does with the sensor's near limit (issue 23)"},
  };
  return beyond;
}

const Beyond* FindBeyond(const std::string& param, const std::string& combo) {
  for (const Beyond& b : BeyondTheCorpus())
    if (b.param == param && b.combos.count(combo)) return &b;
  return nullptr;
}

TEST(ParamRegistry, TheListBeyondTheCorpusNamesParameters) {
  for (const Beyond& b : BeyondTheCorpus()) {
    bool found = false;
    for (const ParamInfo& p : PlannerParams()) found = found || p.name == b.param;
    EXPECT_TRUE(found) << b.param << " (" << b.where << ") is not a parameter";
    EXPECT_FALSE(b.combos.empty()) << b.param;
  }
}

// One test per (part combination): every parameter claimed there, probed.
class ParamEffect : public ::testing::TestWithParam<std::string> {};

TEST_P(ParamEffect, EveryClaimedParameterChangesTheProbeCorpus) {
  // The sanitizer build (M3P_SANITIZED=1) checks memory and undefined behaviour on the end-to-end
  // tests; this one is the release suite's (its hundreds of full episodes would take an hour there).
  if (SanitizedBuild()) GTEST_SKIP() << "the release suite probes the registry";
  std::map<std::string, std::string> baseline;  // (enablers + probe episode) -> record
  std::vector<std::string> failures;
  int probed = 0;
  for (const ParamInfo& p : PlannerParams()) {
    for (const Combo& combo : CombosFor(p)) {
      if (combo.Name() != GetParam()) continue;
      Overrides base = combo.Base();
      for (const auto& e : ParamEnablers(p)) base.push_back(e);
      const PlannerConfig config = MakePlannerConfig("nbm3p", base, "test");
      if (!ParamInapplicability(p, config).empty()) {
        failures.push_back(p.name + ": claimed by " + combo.Name() + " but refused: " + ParamInapplicability(p, config));
        continue;
      }
      const std::string value = ProbeValue(p, config);
      Overrides probe = base;
      probe.push_back({p.name, value});
      bool changed = false;
      std::string first_error;
      for (const Episode& e : MissionParam(p.name) ? MissionProbes() : RecoverProbes()) {
        std::string key;
        for (const auto& [k, v] : base) key += k + "=" + v + ";";
        key += e.name;
        if (!baseline.count(key)) baseline[key] = RunProbe(base, e);
        const std::string with = RunProbe(probe, e);
        if (with.rfind("error: ", 0) == 0 && first_error.empty()) first_error = with;
        if (with != baseline[key]) {
          changed = true;
          if (p.changes_results) break;  // one changed record is enough
        }
      }
      ++probed;
      if (const Beyond* beyond = FindBeyond(p.name, combo.Name()); beyond && p.changes_results) {
        if (changed)
          failures.push_back(p.name + " changed a record: remove " + combo.Name() + " from its BeyondTheCorpus entry");
        else
          std::cout << "  not reached by the corpus: " << p.name << " (acts on " << beyond->where << ")\n";
        continue;
      }
      if (p.changes_results && !changed)
        failures.push_back(p.name + " = " + value + " changed no record" + (first_error.empty() ? "" : " (" + first_error + ")"));
      if (!p.changes_results && changed) failures.push_back(p.name + " = " + value + " is compute-only but changed a record");
    }
  }
  std::ostringstream all;
  for (const std::string& f : failures) all << "\n  " << f;
  EXPECT_TRUE(failures.empty()) << GetParam() << ", " << failures.size() << " of " << probed << ":" << all.str();
  EXPECT_GT(probed, 0);
}

std::vector<std::string> AllCombos() {
  std::set<std::string> names;
  for (const ParamInfo& p : PlannerParams())
    for (const Combo& c : CombosFor(p)) names.insert(c.Name());
  return {names.begin(), names.end()};
}

INSTANTIATE_TEST_SUITE_P(Registered, ParamEffect, ::testing::ValuesIn(AllCombos()), [](const auto& info) {
  std::string n = info.param;
  for (char& c : n)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return n;
});

}  // namespace
}  // namespace m3p
