// The m3p command line: bad input gets one clear line and exit code 2, nothing already written is
// lost, and --json writes the documented keys.

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "ci_support.hpp"
#include "cli_support.hpp"

namespace {

namespace fs = std::filesystem;

using Result = m3p::test::CliResult;
using m3p::test::ReadFile;

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("m3p_cli_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  Result Run(const std::string& args) { return RunPrefixed("", args); }

  /// The binary run through `prefix` (e.g. setpriv ... as another user).
  Result RunPrefixed(const std::string& prefix, const std::string& args) {
    const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    return m3p::test::RunCommand(prefix + M3P_CLI + " " + args, out, err);
  }

  fs::path Write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }

  // The shipped scenario with one line replaced (or removed when `with` is empty).
  fs::path Variant(const std::string& name, const std::string& line_start, const std::string& with) {
    std::istringstream in(ReadFile(fs::path(M3P_SOURCE_DIR) / "profiles/scenarios/six_corridor.yaml"));
    std::string line, text;
    bool replaced = false;
    while (std::getline(in, line)) {
      if (!replaced && line.rfind(line_start, 0) == 0) {
        replaced = true;
        if (!with.empty()) text += with + "\n";
        continue;
      }
      text += line + "\n";
    }
    EXPECT_TRUE(replaced) << line_start;
    return Write(name, text);
  }

  void ExpectInputError(const Result& r, const std::string& must_mention) {
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find(must_mention), std::string::npos) << "stderr: " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line expected: " << r.err;
  }

  fs::path dir_;
};

TEST_F(CliTest, UnknownScenarioIsExitTwo) { ExpectInputError(Run("run --scenario no_such_world"), "no_such_world"); }

TEST_F(CliTest, MalformedYamlIsExitTwo) {
  const fs::path p = Write("bad.yaml", "name: [unclosed\n  world: {");
  ExpectInputError(Run("run --scenario " + p.string()), p.string());
}

TEST_F(CliTest, MissingFieldIsExitTwo) {
  const fs::path p = Variant("missing.yaml", "  range_m:", "");
  ExpectInputError(Run("run --scenario " + p.string()), "range_m");
}

TEST_F(CliTest, NegativeNoiseIsExitTwo) {
  const fs::path p = Variant("negative.yaml", "  sigma_v_mps:", "  sigma_v_mps: -0.1");
  ExpectInputError(Run("run --scenario " + p.string()), "sigma_v_mps");
}

TEST_F(CliTest, NanNoiseIsExitTwo) {
  const fs::path p = Variant("nan.yaml", "  sigma_range_m:", "  sigma_range_m: .nan");
  ExpectInputError(Run("run --scenario " + p.string()), "sigma_range_m");
}

TEST_F(CliTest, KidnapInCollisionIsExitTwo) {
  const fs::path p = Variant("kidnap.yaml", "kidnap:", "kidnap: {x: 10.0, y: 34.0, theta_rad: 0.0}");
  ExpectInputError(Run("run --scenario " + p.string()), "kidnap");
}

TEST_F(CliTest, BadFlagIsExitTwo) { EXPECT_EQ(Run("run --threads abc").code, 2); }

// A failing run must not clobber an existing output file.
TEST_F(CliTest, FailedRunKeepsExistingJson) {
  const fs::path out = Write("out.json", "precious");
  EXPECT_EQ(Run("run --scenario no_such_world --json " + out.string()).code, 2);
  EXPECT_EQ(ReadFile(out), "precious");
}

TEST_F(CliTest, RecoveryJsonHasTheDocumentedKeys) {
  const fs::path out = dir_ / "run.json";
  const Result r = Run("run --mission recover --seed 2 --threads 2 --json " + out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("Planning compute"), std::string::npos);
  const nlohmann::json j = nlohmann::json::parse(ReadFile(out));
  for (const char* key : {"seed", "threads", "localized", "correct", "collided", "steps", "belief_generation_s",
                          "planning_compute_s", "replans", "mode_history"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["seed"], 2);
  EXPECT_EQ(j["threads"], 2);
  ASSERT_FALSE(j["replans"].empty());
  for (const char* key : {"modes_before", "targets_s", "candidates_s", "rollouts_s", "compute_s"})
    EXPECT_TRUE(j["replans"][0].contains(key)) << key;
  EXPECT_EQ(j["mode_history"].size(), j["steps"].get<std::size_t>() + 1);
  EXPECT_EQ(j["mode_history"][0], 6);
}

// The default run is the full mission; its JSON adds the mission keys to the recovery's, and
// --render draws every stage.
TEST_F(CliTest, MissionJsonAndPictures) {
  const fs::path out = dir_ / "mission.json";
  const fs::path pictures = dir_ / "pictures";
  const fs::path roadmap = dir_ / "roadmap.json";
  const Result r = Run("run --seed 3 --threads 2 --json " + out.string() + " --render " + pictures.string() +
                       " --save-roadmap " + roadmap.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(ReadFile(out));
  for (const char* key : {"reached_goal", "kidnapped_at_step", "lost_detected_at_step", "roadmap_build_s",
                          "roadmap_loaded", "timeline", "recovery", "seed", "threads", "localized", "correct",
                          "collided", "steps", "belief_generation_s", "planning_compute_s", "replans", "mode_history"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_TRUE(j["reached_goal"].get<bool>());
  EXPECT_FALSE(j["roadmap_loaded"].get<bool>());
  ASSERT_EQ(j["timeline"].size(), 4u);
  EXPECT_EQ(j["timeline"][2]["phase"], "nbm3p");
  for (const char* png :
       {"01_roadmap.png", "02_kidnap.png", "03_replan_00.png", "04_localized.png", "05_complete.png"}) {
    ASSERT_TRUE(fs::exists(pictures / png)) << png;
    std::ifstream in(pictures / png, std::ios::binary);
    char magic[4] = {};
    in.read(magic, 4);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG") << png;
  }
  // The saved roadmap loads back and replays the same mission.
  const fs::path again = dir_ / "again.json";
  const Result r2 = Run("run --seed 3 --threads 1 --json " + again.string() + " --roadmap " + roadmap.string());
  ASSERT_EQ(r2.code, 0) << r2.err;
  const nlohmann::json j2 = nlohmann::json::parse(ReadFile(again));
  EXPECT_TRUE(j2["roadmap_loaded"].get<bool>());
  EXPECT_EQ(j2["steps"], j["steps"]);
  EXPECT_EQ(j2["mode_history"], j["mode_history"]);
}

// Every class of bad input of tests/data (issue "every bad input a clear error"): exit 2 with one line that
// names the file, the field and what was expected.
struct BadInput {
  const char* args;         ///< after "run --quiet "; DATA stands for tests/data
  const char* file;         ///< the file the message must name (under tests/data)
  const char* field;        ///< the field it must name
  const char* expectation;  ///< and what it must say was expected
};

const BadInput kBadInputs[] = {
    {"--scenario DATA/scenarios/bounds_1e9.yaml", "scenarios/bounds_1e9.yaml", "world.bounds.x_max",
     "expected a coordinate within +-1000000 m, got 1000000000"},
    {"--scenario DATA/scenarios/bounds_3e6.yaml", "scenarios/bounds_3e6.yaml", "world.bounds.x_max",
     "within +-1000000 m"},
    {"--scenario DATA/scenarios/bounds_grid.yaml", "scenarios/bounds_grid.yaml", "world.bounds",
     "expected at most 4000000 collision-grid cells"},
    {"--scenario DATA/scenarios/bounds_lattice.yaml", "scenarios/bounds_lattice.yaml", "world.bounds",
     "expected at most 4000000 poses in Algorithm 1's lattice"},
    {"--scenario DATA/scenarios/bow_tie.yaml", "scenarios/bow_tie.yaml", "world.obstacles[0].polygon",
     "expected a simple polygon"},
    {"--scenario DATA/scenarios/zero_area.yaml", "scenarios/zero_area.yaml", "world.obstacles[0].polygon",
     "expected a polygon with non-zero area"},
    {"--scenario DATA/scenarios/min_nodes_absurd.yaml", "scenarios/min_nodes_absurd.yaml", "roadmap.min_nodes",
     "expected an integer in [1, 600]"},
    {"--scenario DATA/scenarios/landmark_far.yaml", "scenarios/landmark_far.yaml", "landmarks[1].x",
     "within +-1000000 m"},
    {"--scenario DATA/firm/SetupHeadingBeacon.xml", "firm/SetupHeadingBeacon.xml", "HeadingBeaconObservationModel",
     "unsupported observation model"},
    {"--scenario DATA/firm/SetupFarVertex.xml", "firm/Models/far_vertex.obj", "line 5", "expected a top-face vertex"},
    {"--scenario DATA/firm/SetupBowTie.xml", "firm/Models/bowtie.obj", "world.obstacles[1].polygon",
     "expected a simple polygon (obj_face_2)"},
    {"--roadmap DATA/roadmaps/other_scenario.json", "roadmaps/other_scenario.json", "scenario",
     "a roadmap saved for the scenario 'six_corridor'"},
    {"--roadmap DATA/roadmaps/six_corridor_other_geometry.json", "roadmaps/six_corridor_other_geometry.json",
     "scenario_fingerprint", "the roadmap was built for a world with other obstacles"},
    {"--roadmap DATA/roadmaps/FIRMRoadMap_BoxWorld.xml", "roadmaps/FIRMRoadMap_BoxWorld.xml", "line 5: node id=0",
     "is this the roadmap of another world?"},
    {"--roadmap DATA/roadmaps/FIRMRoadMap_NodeInWall.xml", "roadmaps/FIRMRoadMap_NodeInWall.xml", "line 9: node id=99",
     "in collision"},
};

TEST_F(CliTest, EveryClassOfBadInputIsOneLineExitTwo) {
  const std::string data = std::string(M3P_SOURCE_DIR) + "/tests/data";
  for (const BadInput& c : kBadInputs) {
    std::string args = c.args;
    args.replace(args.find("DATA"), 4, data);
    SCOPED_TRACE(args);
    const Result r = Run("run --quiet " + args);
    ExpectInputError(r, data + "/" + c.file + ": " + c.field + ": ");
    EXPECT_NE(r.err.find(c.expectation), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
}

// ---- Command-line classes: numbers, outputs, options that would do nothing, unknown commands ----

TEST_F(CliTest, SeedsThatAreNotUnsigned64BitIntegersAreRefused) {
  for (const char* seed : {"-1", "18446744073709551616", "\"\"", "1.5", "0x10", "' 7'", "+3", "1e3"}) {
    SCOPED_TRACE(seed);
    ExpectInputError(Run(std::string("run --quiet --scenario no_such_world --seed ") + seed),
                     "command line: --seed: expected an integer in [0, 18446744073709551615], got '");
  }
  // The largest seed is a seed: the command goes on to its next check, the unknown scenario.
  ExpectInputError(Run("run --quiet --scenario no_such_world --seed 18446744073709551615"), "no_such_world: ");
}

TEST_F(CliTest, ThreadCountsBeyondTheLimitAreRefusedNotCapped) {
  for (const char* threads : {"100000", "1025", "-1"}) {
    SCOPED_TRACE(threads);
    ExpectInputError(Run(std::string("run --quiet --threads ") + threads),
                     "command line: --threads: expected 0 (all hardware threads) or a number in [1, 1024], got");
  }
  EXPECT_EQ(Run("run --threads abc").code, 2);
}

// Every output is checked before the episode runs (the message is the check's, not the writer's), and a
// refused run writes nothing.
TEST_F(CliTest, OutputsAreCheckedBeforeAnyWork) {
  fs::create_directories(dir_ / "existing");
  const fs::path file = Write("file.txt", "x");
  const std::string d = dir_.string();
  const struct {
    std::string args, message;
  } cases[] = {
      {"--json " + d + "/existing", d + "/existing: --json: expected a file path, got an existing directory"},
      {"--json " + d + "/missing/run.json", "--json: expected a path in an existing directory; '" + d + "/missing'"},
      {"--save-roadmap " + d + "/missing/roadmap.json", "--save-roadmap: expected a path in an existing directory"},
      {"--json /dev/null", "/dev/null: --json: expected a regular file (or a new path)"},
      {"--render " + file.string(), "--render: expected a directory, got an existing file"},
      {"--render " + d + "/missing/pictures", "--render: expected an existing directory or a new one"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.args);
    const Result r = Run("run --quiet " + c.args);
    ExpectInputError(r, c.message);
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
  std::set<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(dir_)) names.insert(e.path().filename().string());
  EXPECT_EQ(names, (std::set<std::string>{"existing", "file.txt", "stdout.txt", "stderr.txt"}));
}

// Root may write into any directory, so the check of a read-only one runs the command as `nobody`.
TEST_F(CliTest, AReadOnlyOutputDirectoryIsRefusedBeforeAnyWork) {
  if (std::system("command -v setpriv >/dev/null 2>&1") != 0) M3P_SKIP_UNLESS_CI("setpriv (util-linux) is not installed");
  const fs::path ro = dir_ / "read_only";
  fs::create_directories(ro);
  fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read | fs::perms::group_exec |
                          fs::perms::others_read | fs::perms::others_exec);
  const std::string as_nobody = "setpriv --reuid=nobody --regid=nogroup --clear-groups ";
  for (const char* option : {"--json", "--save-roadmap"}) {
    SCOPED_TRACE(option);
    const Result r = RunPrefixed(as_nobody, std::string("run --quiet ") + option + " " + (ro / "out.json").string());
    ExpectInputError(r, std::string(option) + ": cannot create files in the directory '" + ro.string() + "'");
  }
  const Result r = RunPrefixed(as_nobody, "run --quiet --render " + (ro / "pictures").string());
  ExpectInputError(r, "--render: cannot create this directory in '" + ro.string() + "'");
  EXPECT_TRUE(fs::is_empty(ro));
}

// A run killed (SIGKILL while it computes; SIGTERM) leaves no temporary file and no partial output:
// outputs are written atomically at the end, through files that have no name while they are written.
TEST_F(CliTest, AKilledRunLeavesNoTemporaryFiles) {
  for (const char* signal : {"KILL", "TERM"}) {
    SCOPED_TRACE(signal);
    const fs::path out = dir_ / signal;
    fs::create_directories(out);
    const std::string cmd = std::string("timeout -s ") + signal + " 1.5 " + M3P_CLI + " run --quiet --json " +
                            (out / "run.json").string() + " --save-roadmap " + (out / "roadmap.json").string() +
                            " --render " + (out / "pictures").string() + " >/dev/null 2>&1";
    (void)std::system(cmd.c_str());
    for (const auto& e : fs::recursive_directory_iterator(out)) {
      const std::string name = e.path().filename().string();
      EXPECT_EQ(name.find(".tmp"), std::string::npos) << e.path();
      EXPECT_NE(name[0], '.') << e.path();
      if (e.is_regular_file()) {
        EXPECT_GT(fs::file_size(e.path()), 0u) << e.path();
      }
    }
    if (fs::exists(out / "run.json")) {
      EXPECT_NO_THROW(nlohmann::json::parse(ReadFile(out / "run.json")));
    }
  }
}

TEST_F(CliTest, OptionsThatWouldDoNothingAreRefused) {
  ExpectInputError(Run("run --mission recover --roadmap " + Write("r.json", "{}").string()),
                   "command line: --roadmap: only the full mission uses a FIRM roadmap");
  ExpectInputError(Run("run --mission recover --save-roadmap " + (dir_ / "r.json").string()),
                   "command line: --save-roadmap: only the full mission uses a FIRM roadmap");
}

TEST_F(CliTest, AnUnknownCommandIsNamed) {
  const Result r = Run("fly --scenario six_corridor");
  ExpectInputError(r, "unknown command 'fly' (expected one of ");
}

TEST_F(CliTest, BadRoadmapFileIsExitTwo) {
  const fs::path p = Write("roadmap.json", "{\"format\": 1, \"nodes\": 3}");
  ExpectInputError(Run("run --roadmap " + p.string()), p.string());
}

}  // namespace

namespace {

// The trials table of profiles/STUDIES.md is `m3p columns --markdown` (the one declaration of the
// columns, bench/store/trial_columns.cpp): the two cannot drift apart.
TEST_F(CliTest, TheDocumentedTrialColumnsAreTheDeclaredOnes) {
  const Result r = Run("columns --markdown");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string doc = ReadFile(fs::path(M3P_SOURCE_DIR) / "profiles/STUDIES.md");
  const std::string begin = "<!-- trial-columns:begin -->\n", end = "<!-- trial-columns:end -->";
  const std::size_t a = doc.find(begin), b = doc.find(end);
  ASSERT_NE(a, std::string::npos);
  ASSERT_NE(b, std::string::npos);
  EXPECT_EQ(doc.substr(a + begin.size(), b - a - begin.size()), r.out)
      << "regenerate the table: m3p columns --markdown";
}

// `m3p params` lists the registered planners and beliefs, and what reads each parameter.
TEST_F(CliTest, ParamsListTheRegistries) {
  const Result r = Run("params");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("- nbm3p: "), std::string::npos);
  EXPECT_NE(r.out.find("- particles: "), std::string::npos);
  EXPECT_NE(r.out.find("| applies to |"), std::string::npos);
  EXPECT_NE(r.out.find("| planners nbm3p, random, mlh, with post_process = ceres |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("- entropy_greedy: "), std::string::npos);
}

// A parameter the configuration does not read is refused, naming it (issue 22's example works both
// ways: the compute budget applies to the particle belief).
TEST_F(CliTest, ParametersNothingReadsAreRefused) {
  // The random policy runs no rollouts and the particle belief is no mixture: nothing reads gmm.*.
  Result r = Run("run --mission recover --planner pf-random --set pf.particles_min=1 --set gmm.delta_w=0.5 --quiet");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("--set gmm.delta_w"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("does not apply to planner random with belief particles"), std::string::npos) << r.err;
  r = Run("run --mission recover --set ceres.w_smooth=1 --quiet");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("needs post_process = ceres"), std::string::npos) << r.err;
  r = Run("run --mission recover --planner pf --set execution.max_replans=1 --set pf.initial_particles=20000 --quiet");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("compute_budget"), std::string::npos) << r.out;
}

}  // namespace

// `m3p run --trace` writes the Chrome trace-event document; `m3p profile` runs the episode on 1 and on
// T threads and prints per phase its work, span and parallelism; a trace it cannot write is refused
// before any work (issue 18).
TEST_F(CliTest, TraceAndProfile) {
  const fs::path trace = dir_ / "trace.json";
  const Result run = Run("run --mission recover --threads 2 --quiet --trace " + trace.string());
  ASSERT_EQ(run.code, 0) << run.err;
  const nlohmann::json doc = nlohmann::json::parse(ReadFile(trace));
  EXPECT_EQ(doc["otherData"]["threads"], 2);
  EXPECT_GT(doc["traceEvents"].size(), 10u);

  const Result p = Run("profile --mission recover --threads 2 --top 3");
  ASSERT_EQ(p.code, 0) << p.err;
  EXPECT_NE(p.out.find("the same result on both: yes"), std::string::npos) << p.out;
  for (const char* phase : {"episode", "replan", "nbm3p.candidates_and_rollouts", "algorithm1.prefilter"})
    EXPECT_NE(p.out.find(phase), std::string::npos) << phase;
  EXPECT_NE(p.out.find("Hottest spans on 2 thread(s)"), std::string::npos);

  const Result bad = Run("run --mission recover --trace " + (dir_ / "missing" / "t.json").string());
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--trace"), std::string::npos) << bad.err;
}
