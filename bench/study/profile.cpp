#include "study/profile.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <set>
#include <string_view>

#include "m3p/common/error.hpp"
#include "m3p/common/format.hpp"
#include "m3p/common/limits.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/common/tolerant_xml.hpp"
#include "m3p/common/yaml_paths.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/params.hpp"

namespace m3p::detail {
// Generated from profiles/studies/*.yaml by core/embed_scenarios.cmake.
const std::vector<std::pair<std::string_view, std::string_view>>& BuiltinStudyTexts();
}  // namespace m3p::detail

namespace m3p::study {

namespace {

using yaml_paths::Child;
using yaml_paths::Describe;
using yaml_paths::Index;

class ProfileReader {
 public:
  ProfileReader(std::string source, std::string base_dir) : source_(std::move(source)), base_(std::move(base_dir)) {}

  StudyProfile Read(const YAML::Node& root, const std::string& text) const {
    StudyProfile p;
    p.source = source_;
    p.text = text;
    ExpectMap(root, "",
              {"name", "description", "scenarios", "missions", "kidnaps", "planners", "set", "seeds", "trials",
               "threads", "limits", "pictures", "trace"});
    p.name = Scalar(Required(root, "name"), "name");
    if (p.name.empty() || p.name.find_first_of(" /\\|") != std::string::npos)
      throw InputError(source_, "name", "expected a non-empty name without spaces, '/', '\\' or '|'");
    if (const YAML::Node d = root["description"]) p.description = Scalar(d, "description");

    const YAML::Node scenarios = Sequence(Required(root, "scenarios"), "scenarios");
    std::set<std::string> seen;
    for (std::size_t i = 0; i < scenarios.size(); ++i) {
      const std::string field = Index("scenarios", i);
      ScenarioEntry e;
      if (scenarios[i].IsMap()) {
        // {name: rooms:8, kidnaps: [paper]}: the scenario's own kidnap settings.
        ExpectMap(scenarios[i], field, {"name", "kidnaps"});
        e.name = Scalar(Required(scenarios[i], "name", field), Child(field, "name"));
        if (const YAML::Node k = scenarios[i]["kidnaps"]) e.kidnaps = Kidnaps(k, field + ".kidnaps");
      } else {
        e.name = Scalar(scenarios[i], field);
      }
      e.where = ResolveScenario(e.name);
      if (!seen.insert(e.name).second) throw InputError(source_, field, "scenario '" + e.name + "' is listed twice");
      p.scenarios.push_back(e);
    }

    if (const YAML::Node m = root["missions"]) {
      const YAML::Node ms = Sequence(m, "missions");
      for (std::size_t i = 0; i < ms.size(); ++i)
        p.missions.push_back(ParseMissionKind(Scalar(ms[i], Index("missions", i)), source_, Index("missions", i)));
    } else {
      p.missions = {MissionKind::kRecover};
    }

    if (const YAML::Node k = root["kidnaps"]) {
      p.kidnaps = Kidnaps(k, "kidnaps");
    } else {
      p.kidnaps = {KidnapSpec{}};
    }

    // Overrides for every planner, applied before each planner's own.
    std::vector<std::pair<std::string, std::string>> common;
    if (const YAML::Node s = root["set"]) common = Overrides(s, "set");
    StudyLimits limits;
    if (const YAML::Node l = root["limits"]) {
      ExpectMap(l, "limits", {"recovery_steps", "mission_steps", "trial_timeout_s", "trial_memory_mb"});
      if (const YAML::Node v = l["recovery_steps"]) limits.recovery_steps = Integer(v, "limits.recovery_steps", 1, 1e8);
      if (const YAML::Node v = l["mission_steps"]) limits.mission_steps = Integer(v, "limits.mission_steps", 1, 1e8);
      if (const YAML::Node v = l["trial_timeout_s"])
        limits.trial_timeout_s = Number(v, "limits.trial_timeout_s", 0.01, 1e7);
      if (const YAML::Node v = l["trial_memory_mb"])
        limits.trial_memory_mb = Integer(v, "limits.trial_memory_mb", 1, 1 << 24);
    }
    p.limits = limits;
    if (limits.recovery_steps) common.emplace_back("execution.max_steps", std::to_string(*limits.recovery_steps));
    if (limits.mission_steps) common.emplace_back("mission.max_steps", std::to_string(*limits.mission_steps));

    const YAML::Node planners = Sequence(Required(root, "planners"), "planners");
    std::set<std::string> names;
    for (std::size_t i = 0; i < planners.size(); ++i) {
      const std::string field = Index("planners", i);
      PlannerEntry e;
      std::vector<std::pair<std::string, std::string>> own;
      if (planners[i].IsMap()) {
        ExpectMap(planners[i], field, {"name", "preset", "set"});
        e.name = Scalar(Required(planners[i], "name", field), Child(field, "name"));
        e.preset = planners[i]["preset"] ? Scalar(planners[i]["preset"], Child(field, "preset")) : e.name;
        if (const YAML::Node s = planners[i]["set"]) own = Overrides(s, Child(field, "set"));
      } else {
        e.name = e.preset = Scalar(planners[i], field);
      }
      if (e.name.empty() || e.name.find_first_of(" |@") != std::string::npos)
        throw InputError(source_, field, "expected a planner name without spaces, '|' or '@'");
      if (!names.insert(e.name).second) throw InputError(source_, field, "planner '" + e.name + "' is listed twice");
      e.overrides = common;
      e.overrides.insert(e.overrides.end(), own.begin(), own.end());
      // Checks the preset, every parameter name and every value now, before any trial runs.
      e.config = MakePlannerConfig(e.preset, e.overrides, source_, field);
      e.fingerprint = ConfigFingerprint(e.config);
      p.planners.push_back(std::move(e));
    }

    if (root["seeds"] && root["trials"]) throw InputError(source_, "trials", "give either seeds or trials, not both");
    if (const YAML::Node s = root["seeds"]) {
      if (s.IsMap()) {
        ExpectMap(s, "seeds", {"first", "count"});
        const long long first = Integer(Required(s, "first", "seeds"), "seeds.first", 0, 9.0e15);
        const long long count = Integer(Required(s, "count", "seeds"), "seeds.count", 1, 1e7);
        for (long long k = 0; k < count; ++k) p.seeds.push_back(static_cast<std::uint64_t>(first + k));
      } else {
        const YAML::Node ss = Sequence(s, "seeds");
        std::set<std::uint64_t> unique;
        for (std::size_t i = 0; i < ss.size(); ++i) {
          const auto seed = static_cast<std::uint64_t>(Integer(ss[i], Index("seeds", i), 0, 9.0e15));
          if (!unique.insert(seed).second)
            throw InputError(source_, Index("seeds", i), "seed " + std::to_string(seed) + " is listed twice");
          p.seeds.push_back(seed);
        }
      }
    } else {
      const int n = root["trials"] ? static_cast<int>(Integer(root["trials"], "trials", 1, 1e7)) : 10;
      for (int k = 1; k <= n; ++k) p.seeds.push_back(static_cast<std::uint64_t>(k));
    }

    if (const YAML::Node t = root["threads"]) {
      if (t.IsSequence()) {
        for (std::size_t i = 0; i < t.size(); ++i)
          p.threads.push_back(static_cast<int>(Integer(t[i], Index("threads", i), 1, 1024)));
      } else {
        p.threads.push_back(static_cast<int>(Integer(t, "threads", 1, 1024)));
      }
    } else {
      p.threads = {1};
    }
    if (const YAML::Node pic = root["pictures"]) {
      const std::string v = Scalar(pic, "pictures");
      if (v != "true" && v != "false") throw InputError(source_, "pictures", "expected true or false, got '" + v + "'");
      p.pictures = v == "true";
    }
    if (const YAML::Node tr = root["trace"]) {
      const std::string v = Scalar(tr, "trace");
      if (v != "true" && v != "false") throw InputError(source_, "trace", "expected true or false, got '" + v + "'");
      p.trace = v == "true";
    }
    CheckScenarios(p);
    return p;
  }

 private:
  // A scenario as LoadScenario() takes it: built-in names and generated worlds ("rooms:64") as they
  // are, file paths relative to the profile's folder.
  std::string ResolveScenario(const std::string& name) const {
    for (const std::string& b : BuiltinScenarioNames())
      if (b == name) return name;
    // The error_code forms: a name the file system cannot take (too long, say) is not a file, and
    // LoadScenario reports it as a bad scenario instead of a filesystem_error escaping.
    std::error_code ec;
    if (name.find(':') != std::string::npos && !std::filesystem::exists(name, ec)) return name;  // generated
    std::filesystem::path path(name);
    if (path.is_relative() && !base_.empty() && !std::filesystem::exists(path, ec))
      path = std::filesystem::path(base_) / path;
    return path.string();
  }

  // A list of kidnap settings: names (paper, random, random_seeing) or poses [x, y, theta].
  std::vector<KidnapSpec> Kidnaps(const YAML::Node& node, const std::string& path) const {
    std::vector<KidnapSpec> out;
    const YAML::Node ks = Sequence(node, path);
    for (std::size_t i = 0; i < ks.size(); ++i) {
      const std::string field = Index(path, i);
      if (ks[i].IsSequence()) {
        if (ks[i].size() != 3) throw InputError(source_, field, "expected a pose [x, y, theta] (m, m, rad)");
        std::string text;
        for (std::size_t j = 0; j < 3; ++j) {
          if (j) text += ',';
          text += Scalar(ks[i][j], Index(field, j));
        }
        out.push_back(KidnapSpec::Parse(text, source_, field));
      } else {
        out.push_back(KidnapSpec::Parse(Scalar(ks[i], field), source_, field));
      }
    }
    return out;
  }

  // Every scenario loads and has what the study asks of it, before any trial runs.
  void CheckScenarios(const StudyProfile& p) const {
    const bool full = std::find(p.missions.begin(), p.missions.end(), MissionKind::kFull) != p.missions.end();
    for (std::size_t i = 0; i < p.scenarios.size(); ++i) {
      const std::string field = Index("scenarios", i);
      const std::vector<KidnapSpec>& kidnaps = p.scenarios[i].kidnaps ? *p.scenarios[i].kidnaps : p.kidnaps;
      const std::string kidnaps_field = p.scenarios[i].kidnaps ? field + ".kidnaps" : std::string("kidnaps");
      const bool own_kidnap = std::any_of(kidnaps.begin(), kidnaps.end(),
                                          [](const KidnapSpec& k) { return k.kind == KidnapSpec::Kind::kScenario; });
      Scenario s;
      try {
        s = LoadScenario(p.scenarios[i].where);
      } catch (const InputError& e) {
        throw InputError(source_, field, std::string(e.what()));
      }
      if (full && (!s.start || !s.goal))
        throw InputError(source_, field,
                         "scenario '" + p.scenarios[i].name + "' has no " + (s.start ? "goal" : "start") +
                             ", which the full mission needs");
      if (own_kidnap && !s.kidnap)
        throw InputError(source_, field,
                         "scenario '" + p.scenarios[i].name + "' has no kidnap pose, which kidnaps: [paper] needs");
      for (std::size_t k = 0; k < kidnaps.size(); ++k) {
        if (kidnaps[k].kind != KidnapSpec::Kind::kPose) continue;
        try {
          (void)WithKidnap(s, kidnaps[k], 0);
        } catch (const InputError& e) {
          throw InputError(source_, Index(kidnaps_field, k), "in scenario '" + p.scenarios[i].name + "': " + e.what());
        }
      }
    }
  }

  std::vector<std::pair<std::string, std::string>> Overrides(const YAML::Node& node, const std::string& path) const {
    if (!node.IsMap()) throw InputError(source_, path, "expected a mapping of parameter: value, got " + Describe(node));
    std::vector<std::pair<std::string, std::string>> out;
    std::set<std::string> seen;
    for (const auto& kv : node) {
      const std::string key = kv.first.Scalar();
      if (!seen.insert(key).second) throw InputError(source_, Child(path, key), "parameter set twice");
      out.emplace_back(key, Scalar(kv.second, Child(path, key)));
    }
    return out;
  }

  YAML::Node Required(const YAML::Node& map, const char* key, const std::string& path = {}) const {
    const YAML::Node n = map[key];
    if (!n) throw InputError(source_, Child(path, key), "missing (required)");
    return n;
  }

  void ExpectMap(const YAML::Node& node, const std::string& path, std::initializer_list<const char*> keys) const {
    if (!node.IsMap())
      throw InputError(
          source_, path.empty() ? "" : path,
          "expected a mapping" + std::string(path.empty() ? " at the top level" : "") + ", got " + Describe(node));
    std::set<std::string> seen;
    for (const auto& kv : node) {
      const std::string key = kv.first.Scalar();
      if (std::find_if(keys.begin(), keys.end(), [&](const char* k) { return key == k; }) == keys.end()) {
        std::string list;
        for (const char* k : keys) {
          if (!list.empty()) list += ", ";
          list += k;
        }
        throw InputError(source_, Child(path, key), "unknown key (expected one of " + list + ")");
      }
      if (!seen.insert(key).second) throw InputError(source_, Child(path, key), "key appears twice");
    }
  }

  YAML::Node Sequence(const YAML::Node& node, const std::string& path) const {
    if (!node.IsSequence() || node.size() == 0)
      throw InputError(source_, path, "expected a non-empty list, got " + Describe(node));
    return node;
  }

  std::string Scalar(const YAML::Node& node, const std::string& path) const {
    if (!node.IsScalar()) throw InputError(source_, path, "expected a value, got " + Describe(node));
    return node.Scalar();
  }

  double Number(const YAML::Node& node, const std::string& path, double lo, double hi) const {
    const std::string s = Scalar(node, path);
    const std::optional<double> v = ParseDouble(s);
    if (!v || !std::isfinite(*v) || *v < lo || *v > hi)
      throw InputError(source_, path, Format("expected a number in [%g, %g], got '", lo, hi) + s + "'");
    return *v;
  }

  long long Integer(const YAML::Node& node, const std::string& path, double lo, double hi) const {
    const std::string s = Scalar(node, path);
    const std::optional<double> v = ParseDouble(s);
    if (!v || !std::isfinite(*v) || std::floor(*v) != *v || *v < lo || *v > hi)
      throw InputError(source_, path, Format("expected an integer in [%.0f, %.0f], got '", lo, hi) + s + "'");
    return static_cast<long long>(*v);
  }

  std::string source_;
  std::string base_;
};

}  // namespace

std::vector<std::string> BuiltinStudyNames() {
  std::vector<std::string> names;
  for (const auto& [name, text] : detail::BuiltinStudyTexts()) names.emplace_back(name);
  return names;
}

std::string BuiltinStudyDescription(const std::string& name) {
  for (const auto& [n, text] : detail::BuiltinStudyTexts()) {
    if (n != name) continue;
    try {
      const YAML::Node root = YAML::Load(std::string(text));
      if (root["description"]) return root["description"].Scalar();
    } catch (const YAML::Exception&) {
    }
  }
  return {};
}

StudyProfile ParseStudyProfile(const std::string& text, const std::string& source, const std::string& base_dir) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw InputError(source, "",
                     "invalid YAML at line " + std::to_string(e.mark.line + 1) + ", column " +
                         std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
  try {
    return ProfileReader(source, base_dir).Read(root, text);
  } catch (const YAML::Exception& e) {
    throw InputError(source, "", std::string("invalid profile: ") + e.what());
  }
}

StudyProfile LoadStudyProfile(const std::string& name_or_path) {
  for (const auto& [name, text] : detail::BuiltinStudyTexts())
    if (name == name_or_path) return ParseStudyProfile(std::string(text), "builtin:" + std::string(name), "");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(name_or_path, ec)) {
    std::string list;
    for (const std::string& n : BuiltinStudyNames()) list += (list.empty() ? "" : ", ") + n;
    throw InputError(name_or_path, "", "expected a built-in study (" + list + ") or an existing profile file");
  }
  const std::filesystem::path path(name_or_path);
  return ParseStudyProfile(ReadTextFile(name_or_path, limits::kMaxScenarioFileBytes), name_or_path,
                           path.parent_path().string());
}

void SetTrialCount(StudyProfile* profile, int n) {
  // From the profile's first seed on: a built-in study's seeds are evaluation seeds, never the ones
  // the defaults were tuned on (profiles/ALGORITHMS.md, "Tuning and evaluation seeds").
  const std::uint64_t first =
      profile->seeds.empty() ? 1 : *std::min_element(profile->seeds.begin(), profile->seeds.end());
  profile->seeds.clear();
  for (int k = 0; k < n; ++k) profile->seeds.push_back(first + static_cast<std::uint64_t>(k));
}

std::vector<TrialSpec> ExpandTrials(const StudyProfile& p) {
  std::vector<TrialSpec> out;
  for (std::uint64_t seed : p.seeds)
    for (std::size_t s = 0; s < p.scenarios.size(); ++s)
      for (const KidnapSpec& kidnap : p.scenarios[s].kidnaps ? *p.scenarios[s].kidnaps : p.kidnaps)
        for (MissionKind mission : p.missions)
          for (std::size_t pl = 0; pl < p.planners.size(); ++pl)
            for (int threads : p.threads) {
              TrialSpec t;
              t.index = static_cast<int>(out.size());
              t.scenario = static_cast<int>(s);
              t.mission = mission;
              t.kidnap = kidnap;
              t.planner = static_cast<int>(pl);
              t.seed = seed;
              t.threads = threads;
              t.key = p.scenarios[s].name + "|" + MissionKindName(mission) + "|" + kidnap.Label() + "|" +
                      p.planners[pl].name + "@" + p.planners[pl].fingerprint + "|" + std::to_string(seed) + "|t" +
                      std::to_string(threads);
              out.push_back(std::move(t));
            }
  return out;
}

std::vector<TrialSpec> ShardOf(const std::vector<TrialSpec>& trials, int index, int count) {
  std::vector<TrialSpec> out;
  for (const TrialSpec& t : trials)
    if (t.index % count == index) out.push_back(t);
  return out;
}

std::string ProfileHash(const std::string& text) {
  std::uint64_t h = 0x51ad7e5ull;
  for (char c : text) h = Mix64(h ^ static_cast<unsigned char>(c));
  return Format("%016llx", static_cast<unsigned long long>(h));
}

}  // namespace m3p::study
