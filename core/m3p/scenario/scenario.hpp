#pragma once
// A scenario: the world, the robot and its models, and the mission's poses. Everything an episode
// needs that is a fact of the world rather than a choice of the planner (planner choices live in
// sim/planner_config.hpp). The YAML format is documented in profiles/SCENARIOS.md.

#include <optional>
#include <string>
#include <vector>

#include "m3p/common/types.hpp"
#include "m3p/geometry/world.hpp"
#include "m3p/models/landmark_sensor.hpp"
#include "m3p/models/unicycle.hpp"

namespace m3p {

/// When the mission kidnaps the true robot (once): when it first enters the disk around `center`,
/// or after `after_step` executed steps, whichever comes first (at least one must be set).
struct KidnapTrigger {
  std::optional<Vec2> center;  ///< [m]
  double radius_m = 1.0;
  std::optional<int> after_step;
};

struct Scenario {
  std::string name;    ///< e.g. "six_corridor"
  std::string source;  ///< where it came from (file path or "builtin:<name>"), for messages
  std::string description;

  World world;
  double robot_radius_m = 0.46;
  UnicycleParams motion;
  SensorParams sensor;
  std::vector<Landmark> landmarks;

  std::optional<Pose> start;
  std::optional<Pose> goal;
  std::optional<Pose> kidnap;                   ///< where the robot is put when kidnapped (required for recovery)
  std::optional<KidnapTrigger> kidnap_trigger;  ///< when the mission kidnaps it

  int min_roadmap_nodes = 80;  ///< FIRM: at least this many sampled nodes (the authors' minNodes)
};

/// Built-in scenario names (shipped with m3p, embedded in the binary).
std::vector<std::string> BuiltinScenarioNames();

/// Loads a scenario by built-in name, or from a path: *.yaml / *.yml (m3p format) or *.xml (the
/// authors' FIRM setup file, with the OBJ world it names). Throws InputError naming the file, the
/// field and what was expected.
Scenario LoadScenario(const std::string& name_or_path);

/// Parses m3p's YAML scenario format; `source` names it in errors.
Scenario ParseScenarioYaml(const std::string& text, const std::string& source);
Scenario LoadScenarioYamlFile(const std::string& path);

/// Imports the authors' FIRM-OMPL setup XML (not well-formed XML: unquoted attribute values,
/// several top-level elements, comments that nest). The environment OBJ it names is resolved as
/// written (relative to the working directory), then beside the XML, then by file name beside it.
Scenario ImportFirmSetupXml(const std::string& path);

/// Obstacle footprints of an OBJ mesh: the faces whose vertices all lie at the mesh's top height.
std::vector<Polygon> ReadObjTopFaces(const std::string& path);
/// Robot disk radius from an OBJ mesh: half the larger extent of its x-y footprint.
double ReadObjFootprintRadius(const std::string& path);

/// Checks a scenario for values no episode can run with (NaN, negative noise, empty bounds,
/// start/goal/kidnap poses outside the bounds or in collision). Throws InputError.
/// `require_kidnap`: a recovery run needs the kidnap pose; the goal is then optional.
void ValidateScenario(const Scenario& scenario, bool require_kidnap);

}  // namespace m3p
