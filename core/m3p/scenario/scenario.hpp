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
  /// The robot has a bumper (a contact switch around its disk): a step that would put its disk into an
  /// obstacle is not made, and the contact is a measurement (profiles/ALGORITHMS.md, "A robot with a
  /// bumper"). execution.bumper = false ignores it (the paper's reading: a collision ends the recovery).
  bool robot_bumper = false;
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

/// Loads a scenario by built-in name, by generator spec (`rooms:K[,key=value...]`, see
/// GenerateRoomsScenario), or from a path: *.yaml / *.yml (m3p format) or *.xml (the authors' FIRM
/// setup file, with the OBJ world it names). Throws InputError naming the file, the field and what
/// was expected.
Scenario LoadScenario(const std::string& name_or_path);

/// The look-alike rooms world (profiles/SCENARIOS.md, "Generated worlds"): K square rooms with the
/// same landmark layout inside each, doors onto shared corridors, and a few unique landmarks in the
/// corridors. Rooms are placed in rows; each pair of rows faces one corridor (the upper row is the
/// lower row turned by a half turn), and two spine corridors join the corridors at the west and east
/// ends. No randomness: the world is a function of the parameters.
struct RoomsParams {
  int rooms = 8;            ///< K, in [1, 1024]
  int rows = 0;             ///< rows of rooms; 0: about 0.9 sqrt(K), even (a square world)
  double room_m = 6.0;      ///< interior side of a room, in [4, 20]
  double door_m = 1.6;      ///< door width (RRT* needs 2 x (0.46 + 0.15) m to pass)
  double wall_m = 0.2;      ///< wall thickness
  double corridor_m = 3.0;  ///< corridor width (horizontal corridors and spines)
  int unique_every = 2;     ///< a unique landmark at every n-th place along each corridor (see SCENARIOS.md)
  int kidnap_room = -1;     ///< room of the kidnap pose; -1: K / 2
  bool bumper = false;      ///< the robot has a bumper (Scenario::robot_bumper)
};

/// Reads `rooms:K[,key=value...]` (keys: the RoomsParams field names). Throws InputError naming the
/// spec and the key.
RoomsParams ParseRoomsSpec(const std::string& spec);
/// The canonical spec of `params`: `rooms:K` followed by the fields that differ from the defaults.
std::string RoomsSpec(const RoomsParams& params);

/// Where a generated rooms world put things (world frame), for tests and studies.
struct RoomsLayout {
  int rows = 0, cols = 0;
  /// Per room, the room frame: a room-local pose (u, v, phi) (u, v in [0, room_m], the door in the
  /// wall v = room_m) is the world pose (x, y) + Rot(theta) (u, v), heading phi + theta; theta is 0
  /// for rooms whose door faces north and pi for rooms whose door faces south.
  std::vector<Pose> room_frames;
  std::vector<int> unique_landmarks;  ///< indices into Scenario::landmarks of the corridor landmarks
  int room_landmarks = 0;             ///< landmarks per room (IDs 1..room_landmarks)
  int kidnap_room = 0;
  int start_room = 0, goal_room = 0;
  /// Room-local poses of the kidnap, the start and the goal.
  Pose kidnap_local = Pose::Zero(), start_local = Pose::Zero(), goal_local = Pose::Zero();
};

/// Builds and validates the world (ValidateScenario with require_kidnap = true). Throws InputError
/// when the parameters cannot give a look-alike world (a unique landmark within sensor range plus
/// the largest visibility margin of a room's door, a door the planner cannot pass).
Scenario GenerateRoomsScenario(const RoomsParams& params, RoomsLayout* layout = nullptr);

/// World pose of a room-local pose in the room with frame `frame` (RoomsLayout::room_frames).
Pose RoomToWorld(const Pose& frame, const Pose& local);

/// Parses m3p's YAML scenario format; `source` names it in errors.
Scenario ParseScenarioYaml(const std::string& text, const std::string& source);
Scenario LoadScenarioYamlFile(const std::string& path);

/// Imports the authors' FIRM-OMPL setup XML (not well-formed XML: unquoted attribute values,
/// several top-level elements, comments that nest). The environment OBJ it names is resolved as
/// written (relative to the working directory), then beside the XML, then by file name beside it.
Scenario ImportFirmSetupXml(const std::string& path);

/// The same from the setup's text, as if read from `path` (the OBJ it names is resolved from `path`).
Scenario ImportFirmSetupXmlText(const std::string& text, const std::string& path);

/// Obstacle footprints of an OBJ mesh: the faces whose vertices all lie at the mesh's top height (faces
/// whose vertices are all collinear are dropped; a top-face vertex beyond limits::kMaxCoordinateM is an
/// error naming its line).
std::vector<Polygon> ReadObjTopFaces(const std::string& path);
/// The same from an OBJ text; `source` names it in errors.
std::vector<Polygon> ParseObjTopFaces(const std::string& text, const std::string& source);
/// The bounding box of the polygons' vertices (the world bounds of an imported mesh).
Bounds BoundsOfPolygons(const std::vector<Polygon>& polygons);
/// Robot disk radius from an OBJ mesh: half the larger extent of its x-y footprint.
double ReadObjFootprintRadius(const std::string& path);

/// Checks a scenario for values no episode can run with (NaN, negative noise, empty bounds, polygons
/// that are not simple or have no area, sizes past common/limits.hpp, start/goal/kidnap poses outside the
/// bounds or in collision). Throws InputError. The setup footprint is checked with the default planner
/// parameters (DefaultFootprintParams) before the collision map is built for the pose checks.
/// `require_kidnap`: a recovery run needs the kidnap pose; the goal is then optional.
void ValidateScenario(const Scenario& scenario, bool require_kidnap);

/// The planner parameters that size the setup of an episode (collision grid, landmark hash, Algorithm 1
/// lattice).
struct FootprintParams {
  double collision_cell_m = 0.5;                   ///< CollisionMap::Options::cell_m
  double collision_max_radius_m = 1.5;             ///< CollisionMap::Options::max_radius_m
  double landmark_margin_m = 0.5;                  ///< LandmarkSensor max_margin_m (the measurement's margin_max_m)
  double lattice_spacing_m = 0.5;                  ///< InitialBeliefParams::spacing_m
  double lattice_heading_step_rad = 0.5235987756;  ///< InitialBeliefParams::heading_step_rad
};
/// The defaults of the structures above (CollisionMap::Options, MeasurementUpdateParams, InitialBeliefParams).
FootprintParams DefaultFootprintParams();

/// What setting up an episode on a scenario costs, estimated from the scenario alone, before anything is
/// allocated; every figure is an upper bound of the loops it counts (doubles: they may be astronomical).
struct SetupFootprint {
  double collision_cells = 0;  ///< cells of the collision grid
  double collision_tests = 0;  ///< grid construction: edge x cell distance tests + cell centre x vertex tests
  double collision_list_entries = 0;  ///< entries of the grid's per-cell edge and obstacle lists
  double landmark_cells = 0;   ///< cells of the landmark hash (cell = sensor range + margin)
  double occluder_tests = 0;   ///< landmark x obstacle edge tests for the landmarks' occluder lists
  double lattice_poses = 0;    ///< Algorithm 1's lattice (cells x headings) before the collision test
};
SetupFootprint EstimateSetupFootprint(const Scenario& scenario, const FootprintParams& params);
/// Refuses (InputError naming the field that drives it: world.bounds, world.obstacles, sensor.range_m,
/// landmarks) a scenario whose footprint exceeds common/limits.hpp. Needs finite bounds and coordinates
/// (ValidateScenario checks them first).
void CheckSetupFootprint(const Scenario& scenario, const FootprintParams& params);

/// A fingerprint of the scenario's geometry (bounds, obstacle polygons, robot radius, landmarks with their
/// IDs) as 16 hex digits: FNV-1a over the exact bit patterns. Saved roadmaps carry it, so that a roadmap
/// is only ever loaded into the world it was built in.
std::string ScenarioGeometryFingerprint(const Scenario& scenario);

}  // namespace m3p
