// Scenario loading: the built-in six_corridor, the strict YAML reader's errors, and the import of the
// authors' FIRM setup XML (which must give the same world as six_corridor).

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <tuple>
#include <vector>

#include "m3p/common/error.hpp"
#include "m3p/scenario/scenario.hpp"

namespace m3p {
namespace {

namespace fs = std::filesystem;

const std::string kFirmDir = M3P_SOURCE_DIR "/../shared/data/firm-ompl";
const std::string kFirmSetup = kFirmDir + "/Setup6CorridorWorld.xml";

/// A fresh directory under the system temp directory, removed with the object.
class TempDir {
 public:
  TempDir() {
    const auto* info = testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("m3p_scenario_test_" + std::to_string(::getpid()) + "_" + info->test_suite_name() + "_" + info->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

void WriteFile(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

/// Runs `fn`, which must throw InputError; returns it.
template <typename Fn>
InputError ExpectInputError(Fn&& fn) {
  try {
    fn();
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "expected an InputError";
  return InputError("", "", "");
}

std::vector<std::tuple<int, double, double>> SortedLandmarks(const Scenario& s) {
  std::vector<std::tuple<int, double, double>> out;
  for (const Landmark& l : s.landmarks) out.emplace_back(l.id, l.position.x(), l.position.y());
  std::sort(out.begin(), out.end());
  return out;
}

void ExpectPoseEq(const std::optional<Pose>& actual, const Pose& expected, const char* what) {
  ASSERT_TRUE(actual.has_value()) << what;
  EXPECT_NEAR(actual->x(), expected.x(), 1e-12) << what;
  EXPECT_NEAR(actual->y(), expected.y(), 1e-12) << what;
  EXPECT_NEAR(actual->z(), expected.z(), 1e-12) << what;
}

// ---- Built-in scenarios ------------------------------------------------------------------------

TEST(BuiltinScenario, SixCorridorLoads) {
  const std::vector<std::string> names = BuiltinScenarioNames();
  EXPECT_NE(std::find(names.begin(), names.end(), "six_corridor"), names.end());

  const Scenario s = LoadScenario("six_corridor");
  EXPECT_EQ(s.name, "six_corridor");
  EXPECT_EQ(s.source, "builtin:six_corridor");
  EXPECT_FALSE(s.description.empty());
  EXPECT_EQ(s.landmarks.size(), 120u);
  EXPECT_EQ(s.world.obstacles.size(), 15u);
  EXPECT_EQ(s.world.obstacles[0].name, "outer_wall_south");
  for (const Polygon& p : s.world.obstacles) EXPECT_GT(p.SignedArea(), 0.0) << p.name << " is not counter-clockwise";
  EXPECT_DOUBLE_EQ(s.world.bounds.x_min, 0.0);
  EXPECT_DOUBLE_EQ(s.world.bounds.x_max, 30.0);
  EXPECT_DOUBLE_EQ(s.world.bounds.y_min, 0.0);
  EXPECT_DOUBLE_EQ(s.world.bounds.y_max, 38.0);

  EXPECT_DOUBLE_EQ(s.robot_radius_m, 0.46);
  EXPECT_DOUBLE_EQ(s.motion.dt_s, 0.1);
  EXPECT_DOUBLE_EQ(s.motion.v_max_mps, 0.5);
  EXPECT_DOUBLE_EQ(s.motion.omega_max_radps, 0.6);
  EXPECT_DOUBLE_EQ(s.motion.sigma_v_mps, 0.006);
  EXPECT_DOUBLE_EQ(s.motion.eta_v, 0.01);
  EXPECT_DOUBLE_EQ(s.motion.sigma_omega_radps, 0.005);
  EXPECT_DOUBLE_EQ(s.motion.eta_omega, 0.01);
  EXPECT_DOUBLE_EQ(s.sensor.range_m, 2.0);
  EXPECT_DOUBLE_EQ(s.sensor.half_fov_rad, kPi);
  EXPECT_DOUBLE_EQ(s.sensor.sigma_range_m, 0.05);
  EXPECT_DOUBLE_EQ(s.sensor.sigma_bearing_rad, DegToRad(1.0));
  EXPECT_DOUBLE_EQ(s.sensor.eta_range, 0.0);
  EXPECT_DOUBLE_EQ(s.sensor.eta_bearing, 0.0);
  EXPECT_DOUBLE_EQ(s.sensor.min_range_m, SensorParams{}.min_range_m);  // the file has none: m3p's default
  EXPECT_EQ(s.min_roadmap_nodes, 80);

  ExpectPoseEq(s.start, Pose(14.0, 36.0, 0.0), "start");
  ExpectPoseEq(s.goal, Pose(7.0, 5.0, 0.0), "goal");
  ExpectPoseEq(s.kidnap, Pose(14.5, 37.0, 1.57), "kidnap");
  EXPECT_NO_THROW(ValidateScenario(s, /*require_kidnap=*/true));
}

// ---- The YAML format ---------------------------------------------------------------------------

// A small valid scenario; the error tests corrupt one piece of it. The block is clockwise on purpose.
const char* const kTinyYaml = R"(name: tiny
description: A 10 m square with one block in the middle.
world:
  bounds: {x_min: 0, x_max: 10, y_min: 0, y_max: 10}
  obstacles:
    - {name: block, polygon: [[4, 4], [4, 6], [6, 6], [6, 4]]}
robot:
  radius_m: 0.5
motion:
  dt_s: 0.1
  v_max_mps: 0.5
  omega_max_radps: 0.6
  sigma_v_mps: 0.006
  eta_v: 0.01
  sigma_omega_radps: 0.005
  eta_omega: 0.01
sensor:
  range_m: 2.0
  half_fov_deg: 90
  sigma_range_m: 0.05
  sigma_bearing_deg: 1.0
  eta_range: 0.0
  eta_bearing: 0.0
landmarks:
  - {id: 1, x: 1, y: 1}
  - {id: 2, x: 9, y: 9}
start: {x: 1.5, y: 5, theta_rad: 0}
goal: {x: 8.5, y: 5, theta_rad: 0}
kidnap: {x: 5, y: 8, theta_rad: 1.57}
roadmap: {min_nodes: 20}
)";

TEST(ScenarioYaml, ParsesAValidScenario) {
  const Scenario s = ParseScenarioYaml(kTinyYaml, "tiny.yaml");
  EXPECT_EQ(s.name, "tiny");
  EXPECT_EQ(s.source, "tiny.yaml");
  EXPECT_EQ(s.description, "A 10 m square with one block in the middle.");
  ASSERT_EQ(s.world.obstacles.size(), 1u);
  EXPECT_EQ(s.world.obstacles[0].name, "block");
  EXPECT_DOUBLE_EQ(s.world.obstacles[0].SignedArea(), 4.0);  // made counter-clockwise
  EXPECT_DOUBLE_EQ(s.robot_radius_m, 0.5);
  EXPECT_DOUBLE_EQ(s.sensor.half_fov_rad, kPi / 2);
  ASSERT_EQ(s.landmarks.size(), 2u);
  EXPECT_EQ(s.landmarks[1].id, 2);
  EXPECT_DOUBLE_EQ(s.landmarks[1].position.x(), 9.0);
  EXPECT_EQ(s.min_roadmap_nodes, 20);
  ExpectPoseEq(s.kidnap, Pose(5, 8, 1.57), "kidnap");
}

TEST(ScenarioYaml, OptionalFieldsTakeTheirDefaults) {
  std::string text = kTinyYaml;
  for (const char* line : {"description: A 10 m square with one block in the middle.\n",
                           "start: {x: 1.5, y: 5, theta_rad: 0}\n", "goal: {x: 8.5, y: 5, theta_rad: 0}\n",
                           "kidnap: {x: 5, y: 8, theta_rad: 1.57}\n", "roadmap: {min_nodes: 20}\n"}) {
    const std::size_t at = text.find(line);
    ASSERT_NE(at, std::string::npos) << line;
    text.erase(at, std::string(line).size());
  }
  const Scenario s = ParseScenarioYaml(text, "tiny.yaml");
  EXPECT_TRUE(s.description.empty());
  EXPECT_FALSE(s.start || s.goal || s.kidnap);
  EXPECT_EQ(s.min_roadmap_nodes, 80);
  EXPECT_NO_THROW(ValidateScenario(s, /*require_kidnap=*/false));
  const InputError e = ExpectInputError([&] { ValidateScenario(s, /*require_kidnap=*/true); });
  EXPECT_EQ(e.field(), "kidnap");
}

struct Corruption {
  const char* what;
  const char* from;  ///< must occur exactly once in kTinyYaml
  const char* to;
  const char* field;    ///< the InputError's field
  const char* message;  ///< must occur in the message
};

TEST(ScenarioYaml, CorruptedScenariosNameTheField) {
  const Corruption cases[] = {
      {"missing field", "  dt_s: 0.1\n", "", "motion.dt_s", "missing (required)"},
      {"negative noise", "sigma_range_m: 0.05", "sigma_range_m: -0.1", "sensor.sigma_range_m",
       "expected a number > 0, got -0.1"},
      {"negative eta", "eta_omega: 0.01", "eta_omega: -0.5", "motion.eta_omega", "expected a number >= 0, got -0.5"},
      {"NaN", "eta_v: 0.01", "eta_v: .nan", "motion.eta_v", "got nan"},
      {"infinite landmark", "{id: 2, x: 9,", "{id: 2, x: .inf,", "landmarks[1].x", "finite"},
      {"unknown key", "eta_bearing: 0.0", "eta_baering: 0.0", "sensor.eta_baering", "unknown key"},
      {"unknown top-level key", "name: tiny\n", "name: tiny\nnotes: typo\n", "notes", "unknown key"},
      {"duplicate key", "  dt_s: 0.1\n", "  dt_s: 0.1\n  dt_s: 0.2\n", "motion.dt_s", "duplicate key"},
      {"kidnap in collision", "kidnap: {x: 5, y: 8,", "kidnap: {x: 5, y: 5.2,", "kidnap",
       "expected a pose whose robot disk (radius 0.5 m) is collision free; (5, 5.2) is in collision"},
      {"start outside the bounds", "start: {x: 1.5,", "start: {x: -1,", "start", "inside the bounds"},
      {"goal disk crosses the bounds", "goal: {x: 8.5,", "goal: {x: 9.8,", "goal", "crosses"},
      {"pose without heading", "goal: {x: 8.5, y: 5, theta_rad: 0}", "goal: {x: 8.5, y: 5}", "goal.theta_rad",
       "missing (required)"},
      {"malformed syntax", "  - {id: 2, x: 9, y: 9}", "  - {id: 2, x: 9, y: 9", "", "invalid YAML at line"},
      {"not a number", "{id: 2, x: 9,", "{id: 2, x: nine,", "landmarks[1].x", "expected a number, got 'nine'"},
      {"fractional id", "{id: 1,", "{id: 1.5,", "landmarks[0].id", "expected an integer, got '1.5'"},
      {"two-vertex polygon", "[[4, 4], [4, 6], [6, 6], [6, 4]]", "[[4, 4], [4, 6]]", "world.obstacles[0].polygon",
       "expected at least 3 vertices, got 2"},
      {"three-coordinate vertex", "[6, 4]]", "[6, 4, 1]]", "world.obstacles[0].polygon[3]", "expected a vertex [x, y]"},
      {"empty bounds", "x_max: 10,", "x_max: 0,", "world.bounds", "x_min < x_max"},
      {"field of view above 180 degrees", "half_fov_deg: 90", "half_fov_deg: 200", "sensor.half_fov_deg", "got 200"},
      {"zero bearing noise", "sigma_bearing_deg: 1.0", "sigma_bearing_deg: 0", "sensor.sigma_bearing_deg", "> 0"},
      {"near limit beyond the range", "range_m: 2.0", "range_m: 2.0\n  min_range_m: 2.5", "sensor.min_range_m",
       "expected a number in [0, range_m) (metres), got 2.5"},
      {"negative near limit", "range_m: 2.0", "range_m: 2.0\n  min_range_m: -0.1", "sensor.min_range_m", "got -0.1"},
      {"robot too large", "radius_m: 0.5", "radius_m: 2.0", "robot.radius_m", "got 2"},
      {"section not a mapping", "robot:\n  radius_m: 0.5\n", "robot: 0.5\n", "robot", "expected a mapping, got '0.5'"},
      {"no landmarks", "  - {id: 1, x: 1, y: 1}\n  - {id: 2, x: 9, y: 9}\n", "  []\n", "landmarks",
       "at least one landmark"},
      {"zero roadmap nodes", "{min_nodes: 20}", "{min_nodes: 0}", "roadmap.min_nodes",
       "expected an integer in [1, 600]"},
      // Silent changes of meaning: FIRM never samples more than 600 nodes.
      {"absurd roadmap minimum", "{min_nodes: 20}", "{min_nodes: 1000000000}", "roadmap.min_nodes",
       "expected an integer in [1, 600] (FIRM grows its roadmap to at most 600 nodes), got 1000000000"},
      // Geometry: polygons must be simple and have an area.
      {"bow-tie polygon", "[[4, 4], [4, 6], [6, 6], [6, 4]]", "[[4, 4], [6, 6], [4, 6], [6, 4]]",
       "world.obstacles[0].polygon",
       "expected a simple polygon (block); its edges (4, 4)-(6, 6) and (4, 6)-(6, 4) cross"},
      {"zero-area polygon", "[[4, 4], [4, 6], [6, 6], [6, 4]]", "[[4, 4], [5, 5], [6, 6]]",
       "world.obstacles[0].polygon", "expected a polygon with non-zero area (block)"},
      {"repeated vertices only", "[[4, 4], [4, 6], [6, 6], [6, 4]]", "[[4, 4], [4, 4], [6, 6], [6, 6]]",
       "world.obstacles[0].polygon", "non-zero area"},
      {"polygon doubling back", "[[4, 4], [4, 6], [6, 6], [6, 4]]", "[[4, 4], [6, 4], [6, 6], [6, 5]]",
       "world.obstacles[0].polygon", "doubles back on itself at vertex 2 (6, 6)"},
      // Sizes: refused before anything is allocated.
      {"bounds of a billion metres", "x_max: 10,", "x_max: 1.0e9,", "world.bounds.x_max",
       "expected a coordinate within +-1000000 m, got 1000000000"},
      {"collision grid too large", "{x_min: 0, x_max: 10, y_min: 0, y_max: 10}",
       "{x_min: -1.0e6, x_max: 1.0e6, y_min: 0, y_max: 10}", "world.bounds",
       "expected at most 4000000 collision-grid cells of 0.5 m (about 1000000 m^2), got 8e+07"},
      {"lattice too large", "{x_min: 0, x_max: 10, y_min: 0, y_max: 10}",
       "{x_min: 0, x_max: 300, y_min: 0, y_max: 300}", "world.bounds",
       "expected at most 4000000 poses in Algorithm 1's lattice (spacing 0.5 m, 12 headings), got 4334412"},
      {"landmark far away", "{id: 2, x: 9,", "{id: 2, x: 3.0e6,", "landmarks[1].x", "within +-1000000 m"},
      {"vertex far away", "[6, 4]]", "[6.0e7, 4]]", "world.obstacles[0].polygon[3][0]", "within +-1000000 m"},
  };
  for (const Corruption& c : cases) {
    SCOPED_TRACE(c.what);
    std::string text = kTinyYaml;
    const std::size_t at = text.find(c.from);
    ASSERT_NE(at, std::string::npos);
    ASSERT_EQ(text.find(c.from, at + 1), std::string::npos) << "ambiguous corruption";
    text.replace(at, std::string(c.from).size(), c.to);
    const InputError e = ExpectInputError([&] { ParseScenarioYaml(text, "tiny.yaml"); });
    EXPECT_EQ(e.source(), "tiny.yaml");
    EXPECT_EQ(e.field(), c.field);
    const std::string message = e.what();
    EXPECT_NE(message.find(c.field), std::string::npos) << message;
    EXPECT_NE(message.find(c.message), std::string::npos) << message;
  }
}

TEST(ScenarioYaml, SyntaxErrorsGiveTheLine) {
  const InputError e = ExpectInputError([] { ParseScenarioYaml("name: x\nworld: {bounds: [1, 2\n", "bad.yaml"); });
  EXPECT_NE(std::string(e.what()).find("bad.yaml: invalid YAML at line 3"), std::string::npos) << e.what();
}

TEST(LoadScenario, DispatchesOnNameAndExtension) {
  TempDir dir;
  const fs::path yaml = dir.path() / "tiny.yml";
  WriteFile(yaml, kTinyYaml);
  const Scenario s = LoadScenario(yaml.string());
  EXPECT_EQ(s.name, "tiny");
  EXPECT_EQ(s.source, yaml.string());

  const InputError unknown = ExpectInputError([] { LoadScenario("no_such_scenario"); });
  EXPECT_EQ(unknown.source(), "no_such_scenario");
  EXPECT_NE(std::string(unknown.what()).find("six_corridor"), std::string::npos) << unknown.what();

  const fs::path text = dir.path() / "tiny.txt";
  WriteFile(text, kTinyYaml);
  const InputError bad_ext = ExpectInputError([&] { LoadScenario(text.string()); });
  EXPECT_NE(std::string(bad_ext.what()).find(".yaml"), std::string::npos) << bad_ext.what();

  const InputError missing = ExpectInputError([&] { LoadScenarioYamlFile((dir.path() / "absent.yaml").string()); });
  EXPECT_NE(std::string(missing.what()).find("cannot open"), std::string::npos) << missing.what();
}

// ---- The authors' FIRM setup XML ---------------------------------------------------------------

/// Exact occupancy of a world (Polygon::Contains); a bounding box per polygon only skips polygons
/// far from the query point.
class Occupancy {
 public:
  explicit Occupancy(const World& world) : world_(world) {
    for (const Polygon& polygon : world.obstacles) {
      Vec2 lo = polygon.vertices.front(), hi = lo;
      for (const Vec2& v : polygon.vertices) {
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
      }
      boxes_.push_back({lo.x() - 1e-9, lo.y() - 1e-9, hi.x() + 1e-9, hi.y() + 1e-9});
    }
  }
  bool Blocked(const Vec2& p) const {
    for (std::size_t i = 0; i < boxes_.size(); ++i) {
      const auto& [x0, y0, x1, y1] = boxes_[i];
      if (p.x() >= x0 && p.x() <= x1 && p.y() >= y0 && p.y() <= y1 && world_.obstacles[i].Contains(p)) return true;
    }
    return false;
  }

 private:
  const World& world_;
  std::vector<std::array<double, 4>> boxes_;  // x_min, y_min, x_max, y_max
};

double DistanceToEdges(const World& world, const Vec2& p) {
  double d = std::numeric_limits<double>::infinity();
  for (const Polygon& polygon : world.obstacles)
    for (std::size_t i = 0; i < polygon.vertices.size(); ++i)
      d = std::min(d,
                   PointSegmentDistance(p, polygon.vertices[i], polygon.vertices[(i + 1) % polygon.vertices.size()]));
  return d;
}

#define M3P_REQUIRE_FIRM_DATA() \
  if (!fs::is_regular_file(kFirmSetup)) GTEST_SKIP() << "the authors' data is absent: " << kFirmSetup

TEST(FirmSetupXml, MatchesTheBuiltinSixCorridor) {
  M3P_REQUIRE_FIRM_DATA();
  const Scenario xml = ImportFirmSetupXml(kFirmSetup);
  const Scenario yaml = LoadScenario("six_corridor");
  EXPECT_EQ(xml.source, kFirmSetup);
  EXPECT_EQ(xml.name, "Setup6CorridorWorld");

  EXPECT_EQ(SortedLandmarks(xml), SortedLandmarks(yaml));

  EXPECT_DOUBLE_EQ(xml.motion.dt_s, yaml.motion.dt_s);
  EXPECT_DOUBLE_EQ(xml.motion.v_max_mps, yaml.motion.v_max_mps);
  EXPECT_DOUBLE_EQ(xml.motion.omega_max_radps, yaml.motion.omega_max_radps);
  EXPECT_DOUBLE_EQ(xml.motion.sigma_v_mps, yaml.motion.sigma_v_mps);
  EXPECT_DOUBLE_EQ(xml.motion.eta_v, yaml.motion.eta_v);
  EXPECT_DOUBLE_EQ(xml.motion.sigma_omega_radps, yaml.motion.sigma_omega_radps);
  EXPECT_DOUBLE_EQ(xml.motion.eta_omega, yaml.motion.eta_omega);
  EXPECT_DOUBLE_EQ(xml.sensor.range_m, yaml.sensor.range_m);
  EXPECT_DOUBLE_EQ(xml.sensor.half_fov_rad, yaml.sensor.half_fov_rad);
  EXPECT_DOUBLE_EQ(xml.sensor.sigma_range_m, yaml.sensor.sigma_range_m);
  EXPECT_DOUBLE_EQ(xml.sensor.sigma_bearing_rad, yaml.sensor.sigma_bearing_rad);
  EXPECT_DOUBLE_EQ(xml.sensor.eta_range, yaml.sensor.eta_range);
  EXPECT_DOUBLE_EQ(xml.sensor.eta_bearing, yaml.sensor.eta_bearing);
  EXPECT_NEAR(xml.robot_radius_m, yaml.robot_radius_m, 1e-3);
  EXPECT_EQ(xml.min_roadmap_nodes, yaml.min_roadmap_nodes);
  ExpectPoseEq(xml.start, *yaml.start, "start");
  ExpectPoseEq(xml.goal, *yaml.goal, "goal");
  ExpectPoseEq(xml.kidnap, *yaml.kidnap, "kidnap");

  // The mesh includes the outer walls, so its bounding box encloses the YAML's bounds.
  const Bounds& xb = xml.world.bounds;
  const Bounds& yb = yaml.world.bounds;
  EXPECT_TRUE(xb.x_min <= yb.x_min && xb.x_max >= yb.x_max && xb.y_min <= yb.y_min && xb.y_max >= yb.y_max);

  // Same occupancy on a 5 cm grid; points on an obstacle edge (of either world) may differ.
  const Occupancy yaml_occupancy(yaml.world), xml_occupancy(xml.world);
  int blocked = 0, free = 0, on_edge = 0;
  std::vector<std::string> mismatches;
  for (int i = 0; i <= 600; ++i) {
    for (int j = 0; j <= 760; ++j) {
      const Vec2 p(0.05 * i, 0.05 * j);
      const bool a = yaml_occupancy.Blocked(p);
      const bool b = xml_occupancy.Blocked(p);
      if (a == b) {
        (a ? blocked : free)++;
      } else if (std::min(DistanceToEdges(yaml.world, p), DistanceToEdges(xml.world, p)) <= 1e-6) {
        ++on_edge;
      } else if (mismatches.size() < 10) {
        mismatches.push_back(testing::PrintToString(std::make_pair(p.x(), p.y())));
      }
    }
  }
  EXPECT_TRUE(mismatches.empty()) << "occupancy differs at " << ::testing::PrintToString(mismatches);
  EXPECT_GT(blocked, 100000);
  EXPECT_GT(free, 100000);
  EXPECT_LT(on_edge, 2000);
}

TEST(FirmSetupXml, ObjFootprints) {
  M3P_REQUIRE_FIRM_DATA();
  const std::vector<Polygon> faces = ReadObjTopFaces(kFirmDir + "/6CorridorWorld.obj");
  // 49 faces lie at the top height; 6 of them are collinear slivers along y = 0 and are dropped.
  EXPECT_EQ(faces.size(), 43u);
  for (const Polygon& p : faces) {
    EXPECT_EQ(p.name.rfind("obj_face_", 0), 0u) << p.name;
    EXPECT_GT(p.SignedArea(), 0.0) << p.name;
  }
  EXPECT_NEAR(ReadObjFootprintRadius(kFirmDir + "/iRobot.obj"), 0.46, 1e-3);
}

TEST(FirmSetupXml, ResolvesTheMeshesBesideOrUnderTheXml) {
  M3P_REQUIRE_FIRM_DATA();
  TempDir dir;
  // As the authors laid it out: ./Models/ beside the setup file.
  const fs::path under = dir.path() / "under";
  fs::create_directories(under / "Models");
  fs::copy_file(kFirmSetup, under / "Setup6CorridorWorld.xml");
  fs::copy_file(kFirmDir + "/6CorridorWorld.obj", under / "Models" / "6CorridorWorld.obj");
  fs::copy_file(kFirmDir + "/iRobot.obj", under / "Models" / "iRobot.obj");
  testing::internal::CaptureStderr();
  const Scenario a = ImportFirmSetupXml((under / "Setup6CorridorWorld.xml").string());
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
  EXPECT_EQ(a.world.obstacles.size(), 43u);
  EXPECT_NEAR(a.robot_radius_m, 0.46, 1e-3);

  // The world mesh moved beside the XML, the robot mesh missing: the default radius, with a warning.
  const fs::path beside = dir.path() / "beside";
  fs::create_directories(beside);
  fs::copy_file(kFirmSetup, beside / "Setup6CorridorWorld.xml");
  fs::copy_file(kFirmDir + "/6CorridorWorld.obj", beside / "6CorridorWorld.obj");
  testing::internal::CaptureStderr();
  const Scenario b = LoadScenario((beside / "Setup6CorridorWorld.xml").string());
  const std::string warning = testing::internal::GetCapturedStderr();
  EXPECT_NE(warning.find("warning"), std::string::npos) << warning;
  EXPECT_NE(warning.find("iRobot.obj"), std::string::npos) << warning;
  EXPECT_EQ(b.world.obstacles.size(), 43u);
  EXPECT_DOUBLE_EQ(b.robot_radius_m, 0.46);
  EXPECT_EQ(SortedLandmarks(a), SortedLandmarks(b));

  // No world mesh at all.
  fs::remove(beside / "6CorridorWorld.obj");
  testing::internal::CaptureStderr();
  const InputError e = ExpectInputError([&] { ImportFirmSetupXml((beside / "Setup6CorridorWorld.xml").string()); });
  testing::internal::GetCapturedStderr();
  EXPECT_EQ(e.field(), "Environment.environmentFile");
  EXPECT_NE(std::string(e.what()).find("none exists"), std::string::npos) << e.what();
}

// A hand-written setup in the authors' dialect: unquoted values, spaces around '=', a value ending
// right at "/>", a commented-out motion model whose comment holds another "<!--", several top-level
// elements.
const char* const kTinySetupXml = R"(<?xml version='1.0' encoding='UTF-8'?>
<LandmarkList>
<landmark id = 7 x = 1.5   y = 2.5  theta = -0.5 />
<landmark id=8 x='3' y="4"/>
<landmark id = 9 x = 5 y = 8.5/>
</LandmarkList>
<ObservationModels>
  <CamAruco2DObservationModel
    camera_range = "3.0" camera_half_fov = 90
    sigma_range="0.1" sigma_angle="2.0"
    eta_rd="0.01" eta_rphi = "0.1" eta_thetad="0.02" eta_thetaphi = "0.0"
  >
  </CamAruco2DObservationModel>
</ObservationModels>
<MotionModels>
  <!--UnicycleMotionModel
    sigmaV="9" etaV="9" sigmaOmega="9" etaOmega="9"
    max_linear_velocity= 9
    max_angular_velocity= 9
    dt= 9
    /> <!--No Noise-->
  <UnicycleMotionModel
    sigmaV="0.01" etaV="0.02" sigmaOmega="0.03" etaOmega="0.04"
    max_linear_velocity= 0.4
    max_angular_velocity= 0.5
    dt= 0.2
    /> <!--omega is in radians-->
    <!--wind_noise_pos="1.000"
    wind_noise_ang="7.0"-->
</MotionModels>
<PlanningProblem>
  <Environment environmentFile = ./Models/box.obj />
  <StartPose x = 1 y = 1 theta = 0 />
  <FIRMNodes minNodes = "12"/>
  <KidnappedState
      x = 8 y = 8 theta = 7.0
  />
</PlanningProblem>
<GoalList>
  <GoalPose x = "9" y = "1" theta = "0" />
  <GoalPose x = "5" y = "5" theta = "0" />
</GoalList>)";

// Four walls and a block at the top height 2; the block's bottom and side, and a collinear sliver on
// top, are not footprints. Indices: absolute, negative (relative) and with texture/normal parts.
const char* const kBoxObj = R"(# walls and a block
mtllib box.mtl
g walls
usemtl FrontColor
v 0 0 2
v 10 0 2
v 10 0.2 2
v 0 0.2 2
vt 0 0
vn 0 0 1
f 1/1/1 2/1/1 3/1/1 4/1/1
v 0 9.8 2
v 10 9.8 2
v 10 10 2
v 0 10 2
f -4//1 -3//1 -2//1 -1//1
v 0 0.2 2
v 0.2 0.2 2
v 0.2 9.8 2
v 0 9.8 2
f 12 11 10 9
v 9.8 0.2 2
v 10 0.2 2
v 10 9.8 2
v 9.8 9.8 2
f 13 14 15 16
g block
v 4 4 2
v 6 4 2
v 6 6 2
v 4 6 2
v 4 4 0
v 6 4 0
v 6 6 0
f 17 18 19 20
f 21 22 23
f 17 18 22 21
v 1 5 2
v 2 5 2
v 3 5 2
f 24 25 26
)";

TEST(FirmSetupXml, TolerantScannerReadsTheAuthorsDialect) {
  TempDir dir;
  const fs::path xml = dir.path() / "TinySetup.xml";
  WriteFile(xml, kTinySetupXml);
  WriteFile(dir.path() / "Models" / "box.obj", kBoxObj);

  testing::internal::CaptureStderr();
  const Scenario s = ImportFirmSetupXml(xml.string());
  const std::string warnings = testing::internal::GetCapturedStderr();
  EXPECT_NE(warnings.find("eta_rphi"), std::string::npos) << warnings;
  EXPECT_EQ(warnings.find("eta_thetaphi"), std::string::npos) << warnings;
  EXPECT_NE(warnings.find("Robot"), std::string::npos) << warnings;

  EXPECT_EQ(s.name, "TinySetup");
  ASSERT_EQ(s.landmarks.size(), 3u);
  EXPECT_EQ(s.landmarks[0].id, 7);
  EXPECT_DOUBLE_EQ(s.landmarks[0].position.x(), 1.5);
  EXPECT_DOUBLE_EQ(s.landmarks[0].position.y(), 2.5);
  EXPECT_EQ(s.landmarks[1].id, 8);
  EXPECT_DOUBLE_EQ(s.landmarks[1].position.y(), 4.0);
  EXPECT_EQ(s.landmarks[2].id, 9);
  EXPECT_DOUBLE_EQ(s.landmarks[2].position.y(), 8.5);

  EXPECT_DOUBLE_EQ(s.sensor.range_m, 3.0);
  EXPECT_DOUBLE_EQ(s.sensor.half_fov_rad, kPi / 2);
  EXPECT_DOUBLE_EQ(s.sensor.sigma_range_m, 0.1);
  EXPECT_DOUBLE_EQ(s.sensor.sigma_bearing_rad, DegToRad(2.0));
  EXPECT_DOUBLE_EQ(s.sensor.eta_range, 0.01);
  EXPECT_DOUBLE_EQ(s.sensor.eta_bearing, 0.02);

  // The commented-out model (all 9s) is skipped.
  EXPECT_DOUBLE_EQ(s.motion.sigma_v_mps, 0.01);
  EXPECT_DOUBLE_EQ(s.motion.eta_v, 0.02);
  EXPECT_DOUBLE_EQ(s.motion.sigma_omega_radps, 0.03);
  EXPECT_DOUBLE_EQ(s.motion.eta_omega, 0.04);
  EXPECT_DOUBLE_EQ(s.motion.v_max_mps, 0.4);
  EXPECT_DOUBLE_EQ(s.motion.omega_max_radps, 0.5);
  EXPECT_DOUBLE_EQ(s.motion.dt_s, 0.2);

  EXPECT_DOUBLE_EQ(s.robot_radius_m, 0.46);
  EXPECT_EQ(s.min_roadmap_nodes, 12);
  ExpectPoseEq(s.start, Pose(1, 1, 0), "start");
  ExpectPoseEq(s.goal, Pose(9, 1, 0), "goal");  // the first GoalPose
  ExpectPoseEq(s.kidnap, Pose(8, 8, WrapAngle(7.0)), "kidnap");

  ASSERT_EQ(s.world.obstacles.size(), 5u);
  for (int k = 0; k < 5; ++k) EXPECT_EQ(s.world.obstacles[k].name, "obj_face_" + std::to_string(k + 1));
  EXPECT_DOUBLE_EQ(s.world.obstacles[1].SignedArea(), 2.0);  // the relative-index wall, made CCW
  EXPECT_DOUBLE_EQ(s.world.obstacles[4].SignedArea(), 4.0);
  EXPECT_DOUBLE_EQ(s.world.bounds.x_min, 0.0);
  EXPECT_DOUBLE_EQ(s.world.bounds.x_max, 10.0);
  EXPECT_DOUBLE_EQ(s.world.bounds.y_min, 0.0);
  EXPECT_DOUBLE_EQ(s.world.bounds.y_max, 10.0);
}

TEST(FirmSetupXml, ErrorsNameTheFileAndTheAttribute) {
  TempDir dir;
  const fs::path xml = dir.path() / "Bad.xml";
  WriteFile(dir.path() / "Models" / "box.obj", kBoxObj);
  auto import_with = [&](const std::string& from, const std::string& to) {
    std::string text = kTinySetupXml;
    const std::size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    WriteFile(xml, text);
    testing::internal::CaptureStderr();
    const InputError e = ExpectInputError([&] { ImportFirmSetupXml(xml.string()); });
    testing::internal::GetCapturedStderr();
    return e;
  };

  InputError e = import_with("x = 1.5", "x = one");
  EXPECT_EQ(e.source(), xml.string());
  EXPECT_EQ(e.field(), "landmark.x");
  EXPECT_NE(std::string(e.what()).find("'one' (line 3)"), std::string::npos) << e.what();

  e = import_with("  <UnicycleMotionModel\n    sigmaV=\"0.01\"", "  <Unicycle\n    sigmaV=\"0.01\"");
  EXPECT_EQ(e.field(), "UnicycleMotionModel");

  e = import_with("dt= 0.2", "");
  EXPECT_EQ(e.field(), "UnicycleMotionModel.dt");
  EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();

  e = import_with("wind_noise_ang=\"7.0\"-->", "wind_noise_ang=\"7.0\"");
  EXPECT_EQ(e.field(), "line 28");
  EXPECT_NE(std::string(e.what()).find("'-->'"), std::string::npos) << e.what();

  e = import_with("<GoalPose x = \"5\" y = \"5\" theta = \"0\" />", "<GoalPose x = \"5\" y = \"5\" theta = \"0 />");
  EXPECT_NE(std::string(e.what()).find("closing quote"), std::string::npos) << e.what();

  e = import_with("./Models/box.obj", "./Models/absent.obj");
  EXPECT_EQ(e.field(), "Environment.environmentFile");

  WriteFile(dir.path() / "Models" / "broken.obj", "v 0 0 2\nv 1 0 2\nf 1 2 3\n");
  e = import_with("./Models/box.obj", "./Models/broken.obj");
  EXPECT_EQ(e.source(), (dir.path() / "Models" / "broken.obj").string());
  EXPECT_EQ(e.field(), "line 3");
}

}  // namespace
}  // namespace m3p
