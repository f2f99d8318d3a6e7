// Hardening of the loaders (issue "every bad input a clear error"): each class of bad input found by
// trying m3p as a hostile user would, reproduced by a small fixture under tests/data/ or built here, gets
// the promised behaviour: an InputError naming the file, the field and what was expected, before anything
// large is allocated; or, for the authors' own typos, the tolerant reading their code had, with a warning
// naming the line.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "fuzz_entries.hpp"
#include "m3p/common/error.hpp"
#include "m3p/common/limits.hpp"
#include "m3p/common/output_file.hpp"
#include "m3p/common/tolerant_xml.hpp"
#include "m3p/firm/firm.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/mission.hpp"
#include "m3p/sim/params.hpp"
#include "m3p/sim/recovery.hpp"
#include "test_support.hpp"

namespace m3p {
namespace {

namespace fs = std::filesystem;

const std::string kData = M3P_SOURCE_DIR "/tests/data";
const std::string kFirm = kData + "/firm";
const std::string kAuthorsRoadmap = M3P_SOURCE_DIR "/../shared/data/firm-ompl/FIRMRoadMap_6CorridorWorld.xml";

/// Collects the warnings of the loaders while alive (instead of stderr).
class Warnings {
 public:
  Warnings() {
    messages().clear();
    SetInputWarningSink(
        [](const std::string& source, const std::string& message) { messages().push_back(source + ": " + message); });
  }
  ~Warnings() { SetInputWarningSink(nullptr); }
  static std::vector<std::string>& messages() {
    static std::vector<std::string> m;
    return m;
  }
  /// The one warning that mentions `needle` (fails unless there is exactly one).
  std::string One(const std::string& needle) const {
    std::vector<std::string> hits;
    for (const std::string& m : messages())
      if (m.find(needle) != std::string::npos) hits.push_back(m);
    EXPECT_EQ(hits.size(), 1u) << needle << " in " << testing::PrintToString(messages());
    return hits.empty() ? std::string() : hits.front();
  }
};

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

void ExpectContains(const std::string& text, const std::string& part) {
  EXPECT_NE(text.find(part), std::string::npos) << "'" << part << "' not in: " << text;
}

fs::path TempDir() {
  const auto* info = testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::temp_directory_path() / ("m3p_hardening_" + std::to_string(::getpid()) + "_" + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// ---- The tolerant scanner and the authors' numbers ----------------------------------------------

TEST(TolerantXml, AttributeWithoutAValueIsKeptAsSuch) {
  const std::vector<XmlTag> tags = ScanXmlTags("<a>\n<landmark id =  x = 7.0\n y = 2 flag/>\n", "t.xml");
  ASSERT_EQ(tags.size(), 2u);
  const XmlTag& l = tags[1];
  ASSERT_EQ(l.attributes.size(), 4u);
  EXPECT_EQ(l.attributes[0].name, "id");
  EXPECT_FALSE(l.attributes[0].has_value);
  EXPECT_EQ(l.attributes[0].value, "");
  EXPECT_EQ(l.attributes[1].name, "x");
  EXPECT_EQ(l.attributes[1].value, "7.0");
  EXPECT_EQ(l.attributes[1].line, 2);
  EXPECT_EQ(l.attributes[2].name, "y");
  EXPECT_EQ(l.attributes[2].line, 3);
  EXPECT_EQ(l.attributes[3].name, "flag");
  EXPECT_FALSE(l.attributes[3].has_value);
}

TEST(TolerantXml, NumbersAreReadAsAtofReadThem) {
  struct Case {
    const char* text;
    double value;
    bool exact;
  };
  for (const Case& c :
       {Case{"18.0.0", 18.0, false}, Case{"3..0", 3.0, false}, Case{" 7.5 ", 7.5, true}, Case{"+2", 2.0, true},
        Case{"-0.5", -0.5, true}, Case{"1e3x", 1000.0, false}, Case{"12abc", 12.0, false}}) {
    const std::optional<AtofNumber> n = ParseDoubleAsAtof(c.text);
    ASSERT_TRUE(n.has_value()) << c.text;
    EXPECT_EQ(n->value, c.value) << c.text;
    EXPECT_EQ(n->exact, c.exact) << c.text;
  }
  for (const char* text : {"", "abc", "+-1", ".", "-"}) EXPECT_FALSE(ParseDoubleAsAtof(text).has_value()) << text;
  const std::optional<AtofNumber> huge = ParseDoubleAsAtof("1e999");
  ASSERT_TRUE(huge.has_value());
  EXPECT_TRUE(std::isinf(huge->value));
}

// ---- The authors' setup files: their typos, their defaults, the models m3p does not implement --------

TEST(AuthorsSetups, TheCleanFixtureLoadsWithoutWarnings) {
  Warnings warnings;
  const Scenario s = ImportFirmSetupXml(kFirm + "/SetupBoxWorld.xml");
  EXPECT_TRUE(Warnings::messages().empty()) << testing::PrintToString(Warnings::messages());
  EXPECT_EQ(s.landmarks.size(), 8u);
  EXPECT_EQ(s.world.obstacles.size(), 5u);
  EXPECT_DOUBLE_EQ(s.robot_radius_m, 0.3);
  EXPECT_DOUBLE_EQ(s.sensor.range_m, 3.0);
  EXPECT_EQ(s.min_roadmap_nodes, 20);
}

TEST(AuthorsSetups, LandmarkWithoutIdValueIsIdZeroWithAWarning) {
  Warnings warnings;
  const Scenario s = ImportFirmSetupXml(kFirm + "/SetupTypoLandmarkId.xml");
  ASSERT_EQ(s.landmarks.size(), 8u);
  EXPECT_EQ(s.landmarks[5].id, 0);  // `<landmark id =  x = 10.0  y = 12.5 .../>` on line 10
  EXPECT_EQ(s.landmarks[5].position, Vec2(10.0, 12.5));
  ExpectContains(warnings.One("landmark.id"), "SetupTypoLandmarkId.xml: line 10: landmark.id has no value; read as 0");
}

TEST(AuthorsSetups, NumbersWithTrailingJunkAreTheirPrefixWithAWarning) {
  Warnings warnings;
  const Scenario s = ImportFirmSetupXml(kFirm + "/SetupTypoNumbers.xml");
  EXPECT_EQ(s.landmarks[2].position, Vec2(18.0, 19.5));  // x = 18.0.0
  EXPECT_DOUBLE_EQ(s.sensor.range_m, 3.0);               // camera_range = "3..0"
  ExpectContains(warnings.One("18.0.0"), "line 7: landmark.x = '18.0.0' read as 18, its numeric prefix");
  ExpectContains(warnings.One("3..0"), "line 16: CamAruco2DObservationModel.camera_range = '3..0' read as 3");
}

TEST(AuthorsSetups, MissingCameraRangeTakesTheAuthorsConstants) {
  Warnings warnings;
  const Scenario s = ImportFirmSetupXml(kFirm + "/SetupNoCameraRange.xml");
  EXPECT_DOUBLE_EQ(s.sensor.range_m, 2.5);
  EXPECT_DOUBLE_EQ(s.sensor.half_fov_rad, DegToRad(10.0));
  ExpectContains(warnings.One("camera_range"), "line 15: CamAruco2DObservationModel.camera_range missing; using 2.5 m");
  ExpectContains(warnings.One("camera_half_fov missing"), "using 10 degrees");
  ExpectContains(warnings.One("camera_horizontal_fov"), "ignored, as the authors' reader ignored it");
}

TEST(AuthorsSetups, OtherObservationModelsAreNamedInTheRefusal) {
  const std::string path = kFirm + "/SetupHeadingBeacon.xml";
  const InputError e = ExpectInputError([&] { ImportFirmSetupXml(path); });
  EXPECT_EQ(e.source(), path);
  EXPECT_EQ(e.field(), "HeadingBeaconObservationModel");
  ExpectContains(e.what(), "unsupported observation model (line 15): m3p implements only CamAruco2DObservationModel");
}

TEST(AuthorsSetups, AMeshVertexFarAwayIsRefusedAtItsLine) {
  const InputError e = ExpectInputError([&] { ImportFirmSetupXml(kFirm + "/SetupFarVertex.xml"); });
  EXPECT_EQ(fs::path(e.source()).filename(), "far_vertex.obj");
  EXPECT_EQ(e.field(), "line 5");
  ExpectContains(e.what(), "expected a top-face vertex (of the face at line 6) with finite x and y within +-1000000 m");
}

TEST(AuthorsSetups, ASelfIntersectingMeshFaceIsRefusedNamingTheMesh) {
  const InputError e = ExpectInputError([&] { ImportFirmSetupXml(kFirm + "/SetupBowTie.xml"); });
  EXPECT_EQ(fs::path(e.source()).filename(), "bowtie.obj");
  EXPECT_EQ(e.field(), "world.obstacles[1].polygon");
  ExpectContains(e.what(), "expected a simple polygon (obj_face_2)");
}

// ---- Sizes: estimated before anything is allocated ---------------------------------------------------

TEST(SetupFootprint, SixCorridorFiguresReplayTheConstructors) {
  const Scenario& s = test::SixCorridor();
  const SetupFootprint f = EstimateSetupFootprint(s, DefaultFootprintParams());
  EXPECT_EQ(f.collision_cells, 60.0 * 76.0);                  // 30 m x 38 m in 0.5 m cells
  EXPECT_EQ(f.lattice_poses, 61.0 * 77.0 * 12.0);             // x, y from the bounds, 12 headings
  EXPECT_EQ(f.landmark_cells, (14.0 + 1.0) * (18.0 + 1.0));   // cells of 2.5 m over 35 m x 43 m, +1
  EXPECT_EQ(f.occluder_tests, 120.0 * 4.0 * 14 + 120.0 * 6);  // 120 landmarks x (14 rectangles + a hexagon)
  EXPECT_LT(f.collision_tests, 1e6);
  // Far inside the limits: six_corridor uses under 3% of each.
  EXPECT_LT(f.lattice_poses, 0.03 * limits::kMaxLatticePoses);
  EXPECT_LT(f.collision_tests + f.occluder_tests, 0.03 * limits::kMaxSetupTests);
}

// The limits must admit every world m3p itself generates: the largest rooms world (rooms:1024,room_m=7).
TEST(SetupFootprint, TheLargestGeneratedWorldFitsTheLimits) {
  const Scenario s = LoadScenario("rooms:1024,room_m=7");
  const SetupFootprint f = EstimateSetupFootprint(s, DefaultFootprintParams());
  EXPECT_GT(f.lattice_poses, 3e6);
  EXPECT_LT(f.lattice_poses, limits::kMaxLatticePoses);
  EXPECT_LT(f.collision_tests + f.occluder_tests, 0.1 * limits::kMaxSetupTests);
  EXPECT_LT(f.collision_list_entries, 0.1 * limits::kMaxGridListEntries);
}

Scenario Room(double size_m) {
  Scenario s;
  s.name = "room";
  s.source = "room.yaml";
  s.world.bounds = Bounds{0.0, size_m, 0.0, size_m};
  s.landmarks.push_back(Landmark{1, Vec2(1.0, 1.0)});
  return s;
}

Polygon Square(double x, double y, double side) {
  return Polygon{"square", {Vec2(x, y), Vec2(x + side, y), Vec2(x + side, y + side), Vec2(x, y + side)}};
}

TEST(SetupFootprint, LargeOverlappingPolygonsAreRefusedByTheirSetupWork) {
  Scenario s = Room(200.0);  // 160,000 cells: within the grid and lattice limits
  // Many small obstacles are cheap: each is tested only in the cells of its bounding box.
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) s.world.obstacles.push_back(Square(2.0 + 3.2 * i, 2.0 + 3.2 * j, 1.0));
  EXPECT_NO_THROW(CheckSetupFootprint(s, DefaultFootprintParams()));
  // 25 circles of 4,000 vertices over the whole world: every cell centre against 100,000 vertices.
  s.world.obstacles.clear();
  Polygon circle{"circle", {}};
  for (int k = 0; k < 4000; ++k)
    circle.vertices.emplace_back(100.0 + 90.0 * std::cos(2 * kPi * k / 4000),
                                 100.0 + 90.0 * std::sin(2 * kPi * k / 4000));
  for (int copy = 0; copy < 25; ++copy) s.world.obstacles.push_back(circle);
  const InputError e = ExpectInputError([&] { CheckSetupFootprint(s, DefaultFootprintParams()); });
  EXPECT_EQ(e.field(), "world.obstacles");
  ExpectContains(e.what(), "expected a world whose setup costs at most 2e+09 elementary tests, got 1.3e+10");
}

TEST(SetupFootprint, LongEdgesAcrossTheWorldAreRefusedByTheGridLists) {
  Scenario s = Room(200.0);
  for (int i = 0; i < 150; ++i)  // thin triangles from corner to corner: every edge reaches every cell
    s.world.obstacles.push_back(
        Polygon{"sliver", {Vec2(1.0, 1.0 + 0.01 * i), Vec2(199.0, 199.0 - 0.01 * i), Vec2(1.0, 2.0 + 0.01 * i)}});
  const InputError e = ExpectInputError([&] { CheckSetupFootprint(s, DefaultFootprintParams()); });
  EXPECT_EQ(e.field(), "world.obstacles");
  ExpectContains(e.what(), "hold at most 5e+07 entries, got");
}

TEST(SetupFootprint, ATinySensorRangeWithoutMarginOverflowsTheLandmarkHash) {
  Scenario s = Room(100.0);
  s.sensor.range_m = 1e-3;
  FootprintParams p = DefaultFootprintParams();
  EXPECT_NO_THROW(CheckSetupFootprint(s, p));  // the default margin of 0.5 m keeps the cells large
  p.landmark_margin_m = 0.0;
  const InputError e = ExpectInputError([&] { CheckSetupFootprint(s, p); });
  EXPECT_EQ(e.field(), "sensor.range_m");
  ExpectContains(e.what(), "the landmark hash (cells of range + 0 m) has at most 4000000 cells, got 1e+10");
}

TEST(SetupFootprint, ThePlannerConfigurationIsCheckedWhenTheWorldIsBuilt) {
  PlannerConfig config;
  config.initial_belief.spacing_m = 0.05;  // 100 x the poses of the default lattice
  const InputError e = ExpectInputError([&] { RecoveryWorld world(test::SixCorridor(), config, 1); });
  EXPECT_EQ(e.field(), "world.bounds");
  ExpectContains(e.what(), "poses in Algorithm 1's lattice (spacing 0.05 m, 12 headings), got 5488332");
}

TEST(SetupFootprint, CountsAreLimitedBeforeTheirCost) {
  Scenario many = Room(100.0);
  for (std::size_t i = 0; i < limits::kMaxLandmarks; ++i) many.landmarks.push_back(Landmark{1, Vec2(2.0, 2.0)});
  InputError e = ExpectInputError([&] { ValidateScenario(many, false); });
  EXPECT_EQ(e.field(), "landmarks");
  ExpectContains(e.what(), "expected at most 10000 landmarks, got 10001");

  Scenario big = Room(100.0);
  Polygon circle{"circle", {}};
  for (int k = 0; k < 5000; ++k)
    circle.vertices.emplace_back(50.0 + 10.0 * std::cos(2 * kPi * k / 5000),
                                 50.0 + 10.0 * std::sin(2 * kPi * k / 5000));
  big.world.obstacles.push_back(circle);
  e = ExpectInputError([&] { ValidateScenario(big, false); });
  EXPECT_EQ(e.field(), "world.obstacles[0].polygon");
  ExpectContains(e.what(), "expected at most 4096 vertices, got 5000");

  Scenario total = Room(100.0);
  for (int i = 0; i < 26; ++i) total.world.obstacles.push_back(Polygon{"p", std::vector<Vec2>(4000, Vec2(1, 1))});
  e = ExpectInputError([&] { ValidateScenario(total, false); });
  EXPECT_EQ(e.field(), "world.obstacles");
  ExpectContains(e.what(), "expected at most 100000 obstacle vertices in all, got 104000");
}

TEST(InputFiles, DirectoriesMissingAndOversizedFilesAreRefused) {
  const fs::path dir = TempDir();
  InputError e = ExpectInputError([&] { ReadTextFile(dir.string(), limits::kMaxDataFileBytes); });
  ExpectContains(e.what(), "expected a regular file");
  e = ExpectInputError([&] { LoadScenarioYamlFile((dir / "absent.yaml").string()); });
  ExpectContains(e.what(), "cannot open the file (it does not exist)");
  // A sparse 5 MiB scenario: refused by its size, never read.
  const fs::path big = dir / "big.yaml";
  WriteText(big, "name: x\n");
  fs::resize_file(big, 5u << 20);
  e = ExpectInputError([&] { LoadScenario(big.string()); });
  EXPECT_EQ(e.source(), big.string());
  ExpectContains(e.what(), "expected a file of at most 4 MiB, got 5242880 bytes");
  fs::remove_all(dir);
}

// ---- Roadmap files belong to their scenario ----------------------------------------------------------

TEST(RoadmapFiles, ARoadmapSavedForAnotherScenarioIsRefused) {
  const std::string path = kData + "/roadmaps/other_scenario.json";
  const InputError e = ExpectInputError([&] { LoadFirmRoadmapFor(path, test::SixCorridor()); });
  EXPECT_EQ(e.source(), path);
  EXPECT_EQ(e.field(), "scenario");
  ExpectContains(e.what(),
                 "a roadmap saved for the scenario 'six_corridor' (builtin:six_corridor), got one saved for 'tiny'");
}

TEST(RoadmapFiles, ARoadmapOfOtherGeometryIsRefusedByItsFingerprint) {
  const std::string path = kData + "/roadmaps/six_corridor_other_geometry.json";
  const InputError e = ExpectInputError([&] { LoadFirmRoadmapFor(path, test::SixCorridor()); });
  EXPECT_EQ(e.field(), "scenario_fingerprint");
  ExpectContains(e.what(), "got 0123456789abcdef: the roadmap was built for a world with other obstacles");
}

TEST(RoadmapFiles, TheFingerprintFollowsTheGeometryOnly) {
  Scenario s = test::SixCorridor();
  const std::string base = ScenarioGeometryFingerprint(s);
  EXPECT_EQ(base.size(), 16u);
  s.description = "another text";
  s.sensor.sigma_range_m = 0.2;
  EXPECT_EQ(ScenarioGeometryFingerprint(s), base);
  s.landmarks[7].position.x() += 1e-9;
  EXPECT_NE(ScenarioGeometryFingerprint(s), base);
  s = test::SixCorridor();
  s.world.obstacles[3].vertices[1].y() = 38.5;
  EXPECT_NE(ScenarioGeometryFingerprint(s), base);
  s = test::SixCorridor();
  s.robot_radius_m = 0.45;
  EXPECT_NE(ScenarioGeometryFingerprint(s), base);
}

TEST(RoadmapFiles, AnM3pRoadmapWithANodeInAWallIsRefusedNamingTheNode) {
  const Scenario& s = test::SixCorridor();
  FirmRoadmap rm;
  FirmNode node;
  node.stationary_cov = 1e-4 * Mat3::Identity();
  node.pose = Pose(14.0, 36.0, 0.0);
  rm.nodes.push_back(node);
  node.pose = Pose(10.0, 14.0, 0.0);  // inside the central block
  rm.nodes.push_back(node);
  rm.Index();
  const fs::path dir = TempDir();
  const std::string path = (dir / "rm.json").string();
  SaveFirmRoadmap(rm, path, s);
  const InputError e = ExpectInputError([&] { LoadFirmRoadmapFor(path, s); });
  EXPECT_EQ(e.field(), "nodes[1]");
  ExpectContains(e.what(), "a node whose robot disk (radius 0.46 m) is collision free in six_corridor");
  ExpectContains(e.what(), "at (10, 14) it is in collision");
  fs::remove_all(dir);
}

TEST(RoadmapFiles, TheAuthorsRoadmapOfAnotherWorldIsRefusedNamingTheNode) {
  const std::string path = kData + "/roadmaps/FIRMRoadMap_BoxWorld.xml";
  const InputError e = ExpectInputError([&] { LoadFirmRoadmapFor(path, test::SixCorridor()); });
  EXPECT_EQ(e.field(), "line 5: node id=0");
  ExpectContains(e.what(), "at (2, 2) it is in collision: is this the roadmap of another world?");
  // In its own world it loads.
  Warnings warnings;
  const FirmRoadmap rm = LoadFirmRoadmapFor(path, ImportFirmSetupXml(kFirm + "/SetupBoxWorld.xml"));
  EXPECT_EQ(rm.nodes.size(), 4u);
  EXPECT_EQ(rm.edges.size(), 4u);
}

TEST(RoadmapFiles, TheAuthorsNodeInsideAWallIsRefused) {
  const InputError e = ExpectInputError(
      [&] { LoadFirmRoadmapFor(kData + "/roadmaps/FIRMRoadMap_NodeInWall.xml", test::SixCorridor()); });
  EXPECT_EQ(e.field(), "line 9: node id=99");
}

TEST(RoadmapFiles, TheAuthorsShippedRoadmapLoadsIntoSixCorridorWithOneWarning) {
  if (!fs::exists(kAuthorsRoadmap)) GTEST_SKIP() << "the authors' roadmap is absent: " << kAuthorsRoadmap;
  Warnings warnings;
  const FirmRoadmap rm = LoadFirmRoadmapFor(kAuthorsRoadmap, test::SixCorridor());
  EXPECT_EQ(rm.nodes.size(), 142u);
  ASSERT_EQ(Warnings::messages().size(), 1u);
  ExpectContains(Warnings::messages()[0],
                 "line 107: node id=104 at (20.631, 8.4487): the robot disk (radius 0.46 m) "
                 "touches an obstacle of six_corridor by less than 0.05 m");
}

TEST(RoadmapFiles, SizesAndValuesAreChecked) {
  const fs::path dir = TempDir();
  const std::string path = (dir / "rm.json").string();
  nlohmann::json j = {{"format", "m3p-firm-roadmap"},
                      {"version", 2},
                      {"scenario", "x"},
                      {"scenario_fingerprint", "0"},
                      {"nodes", nlohmann::json::array()},
                      {"edges", nlohmann::json::array()}};
  const nlohmann::json node = {{"pose", {1.0, 2.0, 0.0}},
                               {"covariance", {{1e-4, 0, 0}, {0, 1e-4, 0}, {0, 0, 1e-4}}},
                               {"observable", true},
                               {"visible_landmarks", 2}};
  for (std::size_t i = 0; i <= limits::kMaxRoadmapNodes; ++i) j["nodes"].push_back(node);
  WriteText(path, j.dump());
  InputError e = ExpectInputError([&] { LoadFirmRoadmap(path); });
  EXPECT_EQ(e.field(), "nodes");
  ExpectContains(e.what(), "at most 10000 nodes, got 10001");

  j["nodes"] = nlohmann::json::array({node, node});
  j["nodes"][1]["covariance"] = {{1.0, 0, 0}, {0, -1.0, 0}, {0, 0, 1.0}};
  WriteText(path, j.dump());
  e = ExpectInputError([&] { LoadFirmRoadmap(path); });
  EXPECT_EQ(e.field(), "nodes[1].covariance");
  ExpectContains(e.what(), "not positive semi-definite");

  j["nodes"][1] = node;
  j["edges"] = nlohmann::json::array({nlohmann::json{{"from", 0},
                                                     {"to", 1},
                                                     {"cost", -1.0},
                                                     {"success_prob", 1.0},
                                                     {"runs", 1},
                                                     {"length_m", 1.0},
                                                     {"nominal_steps", 3}}});
  WriteText(path, j.dump());
  e = ExpectInputError([&] { LoadFirmRoadmap(path); });
  EXPECT_EQ(e.field(), "edges[0].cost");

  j["edges"][0]["cost"] = 1.0;
  j["edges"][0]["to"] = 18446744073709551615ull;
  WriteText(path, j.dump());
  e = ExpectInputError([&] { LoadFirmRoadmap(path); });
  EXPECT_EQ(e.field(), "edges[0].to");
  fs::remove_all(dir);
}

// ---- Silent changes of meaning -----------------------------------------------------------------------

TEST(SilentChanges, GraphSizesArePlannerParametersWithBoundedRanges) {
  // The uniqueness graph may join every pair of its nodes, FIRM every node to its neighbours: refused at
  // --set time, naming the parameter, instead of running out of memory.
  for (const char* set : {"roadmap.count=100000", "firm.max_nodes=5001", "firm.max_neighbours=1000"}) {
    SCOPED_TRACE(set);
    const std::string s = set;
    const std::string name = s.substr(0, s.find('='));
    const InputError e = ExpectInputError([&] {
      MakePlannerConfig("nbm3p", {{name, s.substr(s.find('=') + 1)}}, "command line", "--planner", "--set");
    });
    EXPECT_EQ(e.field(), "--set " + name);
  }
  FirmParams firm;
  firm.min_nodes = 700;  // above max_nodes (600): would silently become 600
  const PlannerConfig config;
  const RecoveryWorld world(test::SixCorridor(), config, 1);
  const InputError e = ExpectInputError([&] { BuildMissionRoadmap(world, config, firm, 1, Serial()); });
  EXPECT_EQ(e.field(), "firm.min_nodes");
  ExpectContains(e.what(), "expected at most firm.max_nodes (600), got 700");
}

TEST(SilentChanges, AMissionRefusesAMinimumAboveFirmsMaximum) {
  Scenario s = test::SixCorridor();  // validated with the default FIRM maximum (600) ...
  FirmParams firm;
  firm.max_nodes = 200;  // ... but this mission's FIRM samples at most 200
  s.min_roadmap_nodes = 300;
  const PlannerConfig config;
  const RecoveryWorld world(s, config, 1);
  const InputError e = ExpectInputError([&] { BuildMissionRoadmap(world, config, firm, 1, Serial()); });
  EXPECT_EQ(e.field(), "roadmap.min_nodes");
  ExpectContains(e.what(), "expected at most 200 (the FIRM max_nodes), got 300");
}

// ---- Output files --------------------------------------------------------------------------------------

TEST(OutputFiles, AtomicWritesReplaceCompletelyAndLeaveNothingBehind) {
  const fs::path dir = TempDir();
  const std::string path = (dir / "out.json").string();
  WriteFileAtomically(path, "first", "--json");
  WriteFileAtomically(path, "second, longer", "--json");
  EXPECT_EQ(ReadText(path), "second, longer");
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename().string());
  EXPECT_EQ(names, std::vector<std::string>{"out.json"});

  InputError e = ExpectInputError([&] { WriteFileAtomically(dir.string(), "x", "--json"); });
  EXPECT_EQ(e.field(), "--json");
  ExpectContains(e.what(), "it is a directory");
  e = ExpectInputError([&] { WriteFileAtomically("/dev/null", "x", "--json"); });
  ExpectContains(e.what(), "not a regular file");
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  fs::remove_all(dir);
}

TEST(OutputFiles, ChecksNameTheOptionAndTheProblem) {
  const fs::path dir = TempDir();
  InputError e = ExpectInputError([&] { CheckOutputFile(dir.string(), "--json"); });
  EXPECT_EQ(e.field(), "--json");
  ExpectContains(e.what(), "expected a file path, got an existing directory");
  e = ExpectInputError([&] { CheckOutputFile((dir / "missing" / "r.json").string(), "--save-roadmap"); });
  EXPECT_EQ(e.field(), "--save-roadmap");
  ExpectContains(e.what(), "does not exist");
  e = ExpectInputError([&] { CheckOutputFile("/dev/null", "--json"); });
  ExpectContains(e.what(), "expected a regular file (or a new path)");
  EXPECT_NO_THROW(CheckOutputFile((dir / "new.json").string(), "--json"));
  EXPECT_NO_THROW(CheckOutputDirectory((dir / "pictures").string(), "--render"));
  WriteText(dir / "file", "x");
  e = ExpectInputError([&] { CheckOutputDirectory((dir / "file").string(), "--render"); });
  ExpectContains(e.what(), "expected a directory, got an existing file");
  e = ExpectInputError([&] { CheckOutputDirectory((dir / "a" / "b").string(), "--render"); });
  ExpectContains(e.what(), "does not exist");
  EXPECT_FALSE(fs::exists(dir / "new.json"));
  fs::remove_all(dir);
}

// ---- Fuzzing: seeds and regressions ------------------------------------------------------------------

// Every seed and every regression of tests/fuzz, through the fuzz targets' entry points: each either
// loads or throws InputError (anything else escapes and fails the test). The sanitizer build replays the
// same files through the instrumented targets (ctest -R fuzz_replay).
TEST(FuzzRegressions, EveryStoredInputLoadsOrIsABadInput) {
  fuzz::SilenceWarnings();
  const struct {
    const char* target;
    void (*entry)(const std::string&);
  } targets[] = {{"scenario_yaml", fuzz::ScenarioYaml}, {"setup_xml", fuzz::SetupXml},
                 {"obj_world", fuzz::ObjWorld},         {"roadmap_json", fuzz::RoadmapJson},
                 {"roadmap_xml", fuzz::RoadmapXml},     {"study_profile", fuzz::StudyProfile}};
  int replayed = 0;
  for (const auto& t : targets) {
    for (const char* kind : {"seeds", "regressions"}) {
      const fs::path dir = fs::path(M3P_SOURCE_DIR) / "tests/fuzz" / kind / t.target;
      if (!fs::is_directory(dir)) continue;
      for (const auto& entry : fs::directory_iterator(dir)) {
        SCOPED_TRACE(entry.path().string());
        EXPECT_NO_THROW(t.entry(ReadText(entry.path())));
        ++replayed;
      }
    }
  }
  SetInputWarningSink(nullptr);
  EXPECT_GT(replayed, 40);
}

}  // namespace
}  // namespace m3p
