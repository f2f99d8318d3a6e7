// m3p._m3p: the extension under the Python package m3p (python/m3p/__init__.py checks the arguments'
// types and turns the JSON record into Python data; profiles/PYTHON.md). An episode here is the one
// `m3p run` runs (bench/cli/run_command.cpp): the same configuration, kidnap pose, world, executor and
// RunEpisode, and the same JSON (EpisodeResultToJson), so a record equals `m3p run --json`'s.
//
// The GIL is released for the episode; only a planner written in Python takes it back, for its call
// (python_planner.hpp). InputError (bad input) becomes ValueError, naming the argument.

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "m3p/common/error.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/episode.hpp"
#include "m3p/sim/params.hpp"
#include "m3p/sim/registry.hpp"
#include "python_planner.hpp"

namespace py = pybind11;

namespace m3p::python {

namespace {

using Overrides = std::vector<std::pair<std::string, std::string>>;

// The record of one episode as `m3p run --json` writes it (without its trailing newline).
std::string RunJson(const std::string& scenario_name, const std::string& preset, const Overrides& overrides,
                    std::uint64_t seed, const std::string& mission_text, const std::string& kidnap_text, int threads,
                    const py::object& planner_fn) {
  const MissionKind mission = ParseMissionKind(mission_text, "m3p.run", "mission");
  const PlannerConfig config = MakePlannerConfig(preset, overrides, "m3p.run", "planner", "set");
  const KidnapSpec kidnap = KidnapSpec::Parse(kidnap_text, "m3p.run", "kidnap");
  const Scenario loaded = LoadScenario(scenario_name);
  if (kidnap.kind == KidnapSpec::Kind::kScenario && !loaded.kidnap)
    throw InputError(loaded.source, "kidnap", "missing (required to run a recovery; or pass kidnap='random')");
  const Scenario scenario = WithKidnap(loaded, kidnap, seed);
  if (mission == MissionKind::kFull && (!scenario.start || !scenario.goal))
    throw InputError(scenario.source, scenario.start ? "goal" : "start",
                     "the full mission needs a start and a goal (or pass mission='recover')");
  const std::unique_ptr<Executor> executor = MakeExecutor(threads);
  const RecoveryWorld world(scenario, config, seed);

  // A planner written in Python chooses among the candidates of the configuration's own planner.
  std::unique_ptr<PythonPlanner> python;
  if (!planner_fn.is_none()) {
    const PlannerRegistration* reg = FindRegisteredPlanner(config.planner);
    if (!reg) throw InputError("m3p.run", "base", "expected a registered planner, got '" + config.planner + "'");
    // Made as Recover makes its own planner: from the configuration in effect for this scenario (the
    // robot's bumper), so that a function returning None at every decision is the base planner itself.
    python = std::make_unique<PythonPlanner>(reg->make(EffectiveConfig(scenario, config)),
                                             py::reinterpret_borrow<py::function>(planner_fn), WorldDict(world));
  }
  EpisodeOptions options;
  options.planner = python.get();
  EpisodeResult result;
  try {
    py::gil_scoped_release release;
    result = RunEpisode(world, config, mission, seed, *executor, options);
  } catch (const PythonPlannerError&) {
    python->RaiseError();
  }
  if (python) {
    const std::string name = "python:" + py::str(planner_fn.attr("__name__")).cast<std::string>();
    result.recovery.planner = name;
    result.full.recovery.planner = name;
  }
  return EpisodeResultToJson(result);
}

py::list Planners() {
  py::list out;
  for (const PlannerPreset& p : PlannerPresets()) {
    py::dict d;
    d["name"] = p.name;
    d["doc"] = p.doc;
    py::dict set;
    for (const auto& [k, v] : p.overrides) set[py::str(k)] = v;
    d["set"] = set;
    d["preset"] = true;
    out.append(d);
  }
  for (const PlannerRegistration& r : RegisteredPlanners()) {
    if (FindPlannerPreset(r.name)) continue;
    py::dict d;
    d["name"] = r.name;
    d["doc"] = r.doc;
    py::dict set;
    set["planner"] = r.name;
    d["set"] = set;
    d["preset"] = false;
    out.append(d);
  }
  return out;
}

py::list Registered() {
  py::list out;
  for (const PlannerRegistration& r : RegisteredPlanners()) {
    py::dict d;
    d["kind"] = "planner";
    d["name"] = r.name;
    d["doc"] = r.doc;
    d["reference"] = r.reference;
    d["reads"] = r.reads;
    out.append(d);
  }
  for (const BeliefRegistration& b : RegisteredBeliefs()) {
    py::dict d;
    d["kind"] = "belief";
    d["name"] = b.name;
    d["doc"] = b.doc;
    d["reference"] = "";
    d["reads"] = b.reads;
    out.append(d);
  }
  return out;
}

py::list Params() {
  const PlannerConfig defaults;
  py::list out;
  for (const ParamInfo& p : PlannerParams()) {
    py::dict d;
    d["name"] = p.name;
    switch (p.kind) {
      case ParamKind::kReal:
        d["kind"] = "real";
        break;
      case ParamKind::kInt:
        d["kind"] = "int";
        break;
      case ParamKind::kBool:
        d["kind"] = "bool";
        break;
      case ParamKind::kChoice:
        d["kind"] = "choice";
        break;
    }
    d["default"] = p.get(defaults);
    d["unit"] = p.unit;
    if (p.kind == ParamKind::kReal || p.kind == ParamKind::kInt) {
      d["min"] = p.min;
      d["max"] = p.max;
    } else {
      d["min"] = py::none();
      d["max"] = py::none();
    }
    d["choices"] = p.choices;
    d["readers"] = ParamReaders(p);
    d["doc"] = p.doc;
    out.append(d);
  }
  return out;
}

}  // namespace

}  // namespace m3p::python

PYBIND11_MODULE(_m3p, m) {
  using namespace m3p::python;
  m.doc() = "m3p's C++ core (use the package m3p: profiles/PYTHON.md)";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const m3p::InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  m.def("run_json", &RunJson, py::arg("scenario"), py::arg("preset"), py::arg("overrides"), py::arg("seed"),
        py::arg("mission"), py::arg("kidnap"), py::arg("threads"), py::arg("planner_fn"),
        "One episode; its record as `m3p run --json` writes it");
  m.def("scenarios", &m3p::BuiltinScenarioNames, "The built-in scenarios");
  m.def("planners", &Planners, "The planner presets and the registered planners without one");
  m.def("registered", &Registered, "The registered planners and beliefs");
  m.def("params", &Params, "Every parameter of an episode's configuration");
  m.attr("version") = M3P_VERSION;
}
