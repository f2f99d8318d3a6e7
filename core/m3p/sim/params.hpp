#pragma once
// The one declaration of every parameter of an episode's configuration (PlannerConfig): its dotted
// name, kind, unit, valid range (or choices) and one line of documentation, bound to the field it
// sets. Everything that names parameters reads this list and nothing repeats it by hand: study
// profiles (`planners: [{name: ..., set: {rollout.c_fail: 1e3}}]`), `m3p run --set NAME=VALUE`,
// the error messages for bad names and values, the results database's configurations table
// (DescribeConfig) and the report. The defaults are the structs' own initialisers (one source of
// truth); `m3p params` prints the table.
//
// Planner presets are named override sets on top of the defaults ("nbm3p" = the defaults, "random" =
// the paper's Remark 1 baseline, ...). A planner variant in a study is a preset plus overrides:
// configuration, never a code fork.

#include <functional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "m3p/common/param_decl.hpp"
#include "m3p/sim/planner_config.hpp"

namespace m3p {

/// One parameter of an episode's configuration: a field of a module's parameter struct as the module
/// declared it (common/param_decl.hpp), mounted under its prefix.
using ParamInfo = FieldParam<PlannerConfig>;

/// Every parameter, in a stable documented order.
const std::vector<ParamInfo>& PlannerParams();
/// nullptr when there is no parameter of that name.
const ParamInfo* FindPlannerParam(std::string_view name);

/// Sets one parameter from text. Throws InputError(source, field, ...) naming an unknown parameter
/// (with the closest known names) or a bad value (with what was expected). `field` is how the
/// caller's input names the entry (e.g. "planners[2].set.rollout.c_fail"); empty: the name.
void SetPlannerParam(PlannerConfig* config, const std::string& name, const std::string& value,
                     const std::string& source, const std::string& field = {});

/// Why `param` cannot matter to `config` ("" when it can): neither the configuration's planner, nor
/// its belief, nor the recovery loop reads it (sim/registry.hpp), or a condition of its own does not
/// hold (ceres.* needs post_process = ceres, ...). MakePlannerConfig refuses every parameter it sets
/// for which this is not empty.
std::string ParamInapplicability(const ParamInfo& param, const PlannerConfig& config);

/// What reads `param`, in words: "all" (the recovery loop and the mission), or the planners and beliefs
/// that do, with the condition under which it matters ("planners nbm3p, random, with post_process = ceres").
std::string ParamReaders(const ParamInfo& param);

/// The overrides under which the condition of `param` holds (none when it has none): the registry
/// test sets them before probing a parameter such as ceres.w_smooth.
std::vector<std::pair<std::string, std::string>> ParamEnablers(const ParamInfo& param);

/// Every parameter as (name, canonical value), in PlannerParams() order.
std::vector<std::pair<std::string, std::string>> DescribeConfig(const PlannerConfig& config);

/// A stable 64-bit fingerprint of a configuration (of DescribeConfig), as 16 hex digits.
std::string ConfigFingerprint(const PlannerConfig& config);

struct PlannerPreset {
  std::string name;
  std::string doc;
  std::vector<std::pair<std::string, std::string>> overrides;  ///< applied to the defaults, in order
};

/// The named planners m3p has ("nbm3p", "random", ...).
const std::vector<PlannerPreset>& PlannerPresets();
const PlannerPreset* FindPlannerPreset(std::string_view name);

/// The configuration of preset `preset` with `overrides` applied on top. Throws InputError naming
/// `source` and the field: `field` for an unknown preset, `overrides_field` + the parameter's name
/// for a bad override (default field + ".set"; a command-line option such as "--set" is joined with
/// a space: "--set rollout.c_fail").
PlannerConfig MakePlannerConfig(const std::string& preset,
                                const std::vector<std::pair<std::string, std::string>>& overrides,
                                const std::string& source, const std::string& field = "planner",
                                const std::string& overrides_field = {});

/// The Markdown table of every parameter (name, default, unit, range, doc), for `m3p params`.
std::string ParamsMarkdownTable();

}  // namespace m3p
