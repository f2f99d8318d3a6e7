// Studies end to end, with the real m3p binary: the schema; --jobs 1 and --jobs 2 store the same
// trial rows; a study killed mid-way and resumed equals one run straight through; shards merged
// equal the whole; OMPL's own importer loads the export; bad profiles exit 2 with one line naming
// the file and field before any trial runs; trials that fail are rows; the report renders in a real
// browser. And in process: the parameter registry, profile expansion, shards and kidnap poses.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "ci_support.hpp"
#include "cli_support.hpp"
#include "m3p/common/error.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/sim/episode.hpp"
#include "m3p/sim/params.hpp"
#include "results_db_support.hpp"
#include "store/results_db.hpp"
#include "store/trial_columns.hpp"
#include "study/profile.hpp"
#include "study/trace_profile.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using namespace m3p;

using Result = m3p::test::CliResult;
using m3p::test::ReadFile;

// Six quick trials: two planners, three seeds, the recovery at the paper's pose.
const char* kSmallStudy = R"(name: small
description: a small study for the tests
scenarios: [six_corridor]
missions: [recover]
kidnaps: [paper]
planners: [nbm3p, random]
seeds: {first: 1, count: 3}
limits: {recovery_steps: 3000, trial_timeout_s: 300}
)";

// Seed 1 of the small study again, NBM3P with the shadow particle filter beside it, and NBM3P on the
// particle filter (about 4 s).
const char* kShadowStudy = R"(name: shadow
description: the shadow particle filter and the particle belief, for the tests
scenarios: [six_corridor]
missions: [recover]
kidnaps: [paper]
planners:
  - {name: nbm3p_shadow, preset: nbm3p, set: {shadow_pf.enabled: true}}
  - pf
seeds: [1]
limits: {recovery_steps: 3000, trial_timeout_s: 300}
pictures: false
)";

class StudyTest : public ::testing::Test {
 protected:
  static fs::path Dir() {
    static const fs::path d = [] {
      fs::path p = fs::temp_directory_path() / ("m3p_study_" + std::to_string(::getpid()));
      fs::create_directories(p);
      return p;
    }();
    return d;
  }
  static void TearDownTestSuite() { fs::remove_all(Dir()); }

  static Result Run(const std::string& args) {
    static int n = 0;
    const fs::path out = Dir() / ("stdout" + std::to_string(n) + ".txt");
    const fs::path err = Dir() / ("stderr" + std::to_string(n++) + ".txt");
    return m3p::test::RunCommand(std::string(M3P_CLI) + " " + args, out, err);
  }

  static fs::path Write(const std::string& name, const std::string& text) {
    const fs::path p = Dir() / name;
    std::ofstream(p) << text;
    return p;
  }

  // The small study run once straight through, shared by the tests that compare against it.
  static const fs::path& Straight() {
    static const fs::path db = [] {
      const fs::path profile = Write("small.yaml", kSmallStudy);
      const fs::path out = Dir() / "straight";
      const Result r = Run("study " + profile.string() + " --out " + out.string() + " --jobs 1");
      EXPECT_EQ(r.code, 0) << r.out << r.err;
      return out / "results.db";
    }();
    return db;
  }

  // The shadow study run once, with its report.
  static const fs::path& Shadow() {
    static const fs::path db = [] {
      const fs::path out = Dir() / "shadow";
      const Result r = Run("study " + Write("shadow.yaml", kShadowStudy).string() + " --out " + out.string());
      EXPECT_EQ(r.code, 0) << r.out << r.err;
      return out / "results.db";
    }();
    return db;
  }
};

using test::Count;
using test::ExpectSameTrials;
using test::Text;

TEST_F(StudyTest, SchemaHoldsTheStudyTheMachineAndEveryTrial) {
  const fs::path& db = Straight();
  EXPECT_EQ(Text(db, "PRAGMA integrity_check"), "ok");
  EXPECT_EQ(Text(db, "SELECT value FROM meta WHERE key='schema_version'"), std::to_string(store::kSchemaVersion));
  EXPECT_EQ(Count(db, "SELECT count(*) FROM trial_columns"), static_cast<int>(store::TrialColumns().size()));
  EXPECT_EQ(Count(db, "SELECT count(*) FROM studies"), 1);
  EXPECT_EQ(Count(db,
                  "SELECT count(*) FROM studies WHERE length(git_commit) > 0 AND length(host) > 0 AND cores > 0 "
                  "AND length(compiler) > 0 AND finished_at IS NOT NULL AND profile_text LIKE 'name: small%'"),
            1);
  EXPECT_EQ(Count(db, "SELECT count(*) FROM trials"), 6);
  EXPECT_EQ(Count(db,
                  "SELECT count(*) FROM trials WHERE status = 'ok' AND steps > 0 AND distance_m > 0 AND "
                  "replans > 0 AND peak_rss_kb > 0 AND planning_compute_s > 0 AND initial_modes = 6"),
            6);
  // Paired design: both planners on seeds 1..3.
  EXPECT_EQ(Count(db, "SELECT count(DISTINCT seed) FROM trials WHERE planner = 'nbm3p'"), 3);
  EXPECT_EQ(Count(db, "SELECT count(DISTINCT seed) FROM trials WHERE planner = 'random'"), 3);
  // Every parameter of every configuration is stored.
  EXPECT_EQ(Count(db, "SELECT count(*) FROM configurations"), 2);
  EXPECT_EQ(Count(db, "SELECT count(*) FROM config_params"), 2 * static_cast<int>(PlannerParams().size()));
  EXPECT_EQ(Text(db,
                 "SELECT value FROM config_params p JOIN configurations c ON c.id = p.configuration_id WHERE "
                 "c.name = 'random' AND p.name = 'planner'"),
            "random");
  // Replans and mode counts agree with the trial columns; mode counts start at Algorithm 1's.
  EXPECT_EQ(Count(db,
                  "SELECT count(*) FROM trials t WHERE replans = (SELECT count(*) FROM replans r WHERE "
                  "r.trial_id = t.id)"),
            6);
  EXPECT_EQ(Count(db, "SELECT count(*) FROM mode_counts WHERE step = 0 AND modes = 6"), 6);
  EXPECT_EQ(Count(db,
                  "SELECT count(*) FROM trials t WHERE final_modes = (SELECT modes FROM mode_counts m WHERE "
                  "m.trial_id = t.id ORDER BY step DESC LIMIT 1)"),
            6);
  // A representative picture per planner.
  EXPECT_GE(Count(db, "SELECT count(DISTINCT planner) FROM pictures WHERE length(png) > 1000"), 2);
  // And the report.
  EXPECT_TRUE(fs::exists(db.parent_path() / "report" / "index.html"));
  EXPECT_TRUE(fs::exists(db.parent_path() / "report" / "report.md"));
  // No particle filter in this study: no comparison section, and no shadow columns.
  EXPECT_EQ(ReadFile(db.parent_path() / "report" / "report.md").find("Gaussian mixture vs particle filter"),
            std::string::npos);
  EXPECT_EQ(Count(db,
                  "SELECT count(*) FROM trials WHERE belief = 'gmm' AND shadow_pf = 0 AND "
                  "shadow_localized IS NULL AND particles_final IS NULL AND belief_update_per_step_s > 0"),
            6);
}

// The shadow filter's columns are its record's, and the shadow leaves the episode alone: the
// shadowed NBM3P trial is the small study's NBM3P trial on seed 1, outcome for outcome.
TEST_F(StudyTest, ShadowAndParticleColumnsComeFromTheRecordAndTheShadowChangesNoEpisode) {
  const fs::path& db = Shadow();
  EXPECT_EQ(Count(db,
                  "SELECT count(*) FROM trials WHERE planner = 'nbm3p_shadow' AND status = 'ok' AND shadow_pf = 1 "
                  "AND belief = 'gmm' AND particles_final IS NULL "
                  "AND shadow_initial_particles = json_extract(record_json, '$.shadow_pf.initial_particles') "
                  "AND shadow_initial_particles > 10000 "
                  "AND shadow_updates = json_extract(record_json, '$.shadow_pf.updates') "
                  "AND shadow_updates = recovery_steps + json_extract(record_json, '$.initial_belief.iterations') "
                  "AND shadow_localized = json_extract(record_json, '$.shadow_pf.localized') "
                  "AND shadow_wrong = (shadow_localized AND NOT shadow_correct) "
                  "AND ((shadow_localized = 1 AND shadow_localized_step = "
                  "json_extract(record_json, '$.shadow_pf.localized_step')) OR "
                  "(shadow_localized = 0 AND shadow_localized_step IS NULL)) "
                  "AND shadow_particles_final = json_extract(record_json, '$.shadow_pf.particle_history[#-1]') "
                  "AND shadow_particles_max >= shadow_particles_mean AND shadow_particles_mean >= 1 "
                  "AND shadow_step_compute_per_step_s > 0 AND shadow_initial_compute_s > 0 "
                  "AND abs(shadow_step_compute_s / recovery_steps - shadow_step_compute_per_step_s) < 1e-12 "
                  "AND belief_update_per_step_s > 0"),
            1);
  EXPECT_EQ(Count(db,
                  "SELECT count(*) FROM trials WHERE planner = 'pf' AND status = 'ok' AND belief = 'particles' "
                  "AND shadow_pf = 0 AND shadow_localized IS NULL "
                  "AND initial_samples > 10000 "
                  "AND particles_final = json_extract(record_json, '$.particle_history[#-1]') "
                  "AND particles_max >= particles_mean AND particles_mean >= 1"),
            1);
  // The episode with the shadow is the episode without it (the record's outcome columns).
  const std::string cols =
      "SELECT success, correct, wrong_localization, collided, termination, recovery_steps, distance_m, replans, "
      "initial_modes, max_modes, final_modes, final_error_m, final_error_rad FROM trials WHERE seed = 1 AND ";
  const std::vector<std::string> with = test::Rows(db, cols + "planner = 'nbm3p_shadow'");
  const std::vector<std::string> without = test::Rows(Straight(), cols + "planner = 'nbm3p'");
  ASSERT_EQ(with.size(), 1u);
  EXPECT_EQ(with, without);
  // The report compares the two representations.
  const std::string md = ReadFile(db.parent_path() / "report" / "report.md");
  EXPECT_NE(md.find("Gaussian mixture vs particle filter"), std::string::npos);
  EXPECT_NE(md.find("As beliefs on the same data"), std::string::npos);
  EXPECT_NE(md.find("As planner beliefs"), std::string::npos);
}

// A database of schema version 1 (before the shadow columns) is still read: merge reads it as it is
// and fills the new columns from the records; opening it to add trials upgrades it in place; the
// report reads it. Either way the rows equal those of a version-2 database of the same trials.
TEST_F(StudyTest, VersionOneDatabasesAreMergedUpgradedAndReported) {
  const fs::path old_db = Dir() / "version1.db", upgraded = Dir() / "version1_upgraded.db";
  fs::copy_file(Shadow(), old_db, fs::copy_options::overwrite_existing);
  {
    store::Database d(old_db.string(), false);
    for (const std::string& c : store::TrialColumnsAddedAfter(1)) d.Exec("ALTER TABLE trials DROP COLUMN " + c);
    d.Exec("DROP TABLE trial_columns");
    d.Exec("UPDATE meta SET value = '1' WHERE key = 'schema_version'");
  }
  ASSERT_EQ(Count(old_db, "SELECT count(*) FROM pragma_table_info('trials') WHERE name LIKE 'shadow%'"), 0);
  fs::copy_file(old_db, upgraded, fs::copy_options::overwrite_existing);
  const fs::path merged = Dir() / "merged_from_version1.db";
  const Result m = Run("merge " + merged.string() + " " + old_db.string());
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_EQ(Text(old_db, "SELECT value FROM meta WHERE key='schema_version'"), "1") << "an input is not upgraded";
  EXPECT_EQ(Text(merged, "SELECT value FROM meta WHERE key='schema_version'"), std::to_string(store::kSchemaVersion));
  ExpectSameTrials(Shadow(), merged);
  {
    store::ResultsDb opened(upgraded.string(), false);
    EXPECT_EQ(opened.schema_version(), store::kSchemaVersion);
  }
  EXPECT_EQ(Text(upgraded, "SELECT value FROM meta WHERE key='schema_version'"), std::to_string(store::kSchemaVersion));
  EXPECT_EQ(Count(upgraded, "SELECT count(*) FROM trial_columns"), static_cast<int>(store::TrialColumns().size()));
  EXPECT_EQ(Text(upgraded, "PRAGMA integrity_check"), "ok");
  ExpectSameTrials(Shadow(), upgraded);
  const Result r = Run("report " + old_db.string() + " --out " + (Dir() / "version1_report").string());
  EXPECT_EQ(r.code, 0) << r.err;
  const Result e = Run("export " + old_db.string() + " --ompl-log " + (Dir() / "version1.log").string());
  EXPECT_EQ(e.code, 0) << e.err;
  EXPECT_EQ(Text(old_db, "SELECT value FROM meta WHERE key='schema_version'"), "1") << "read, not upgraded";
  // A version this m3p does not know is refused.
  {
    store::Database d(old_db.string(), false);
    d.Exec("UPDATE meta SET value = '99' WHERE key = 'schema_version'");
  }
  EXPECT_THROW(store::ResultsDb(old_db.string(), false), store::SqliteError);
}

TEST_F(StudyTest, JobsDoNotChangeTheTrialRows) {
  const fs::path out = Dir() / "jobs2";
  const Result r = Run("study " + Write("small.yaml", kSmallStudy).string() + " --out " + out.string() +
                       " --jobs 2 --no-report --no-pictures");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  ExpectSameTrials(Straight(), out / "results.db");
  EXPECT_EQ(Count(out / "results.db", "SELECT max(concurrent_max) FROM trials"), 2);
}

// The README's first command in a fresh clone: no studies/ folder yet; the default --out makes it.
TEST_F(StudyTest, DefaultOutputFolderIsMadeOnFirstUse) {
  const fs::path cwd = Dir() / "fresh_clone";
  fs::create_directories(cwd);
  const fs::path profile = Write("one.yaml", R"(name: one
scenarios: [six_corridor]
missions: [recover]
kidnaps: [paper]
planners: [random]
seeds: [1]
limits: {recovery_steps: 3000}
pictures: false
)");
  const Result r = m3p::test::RunCommand("cd " + cwd.string() + " && " + M3P_CLI + " study " + profile.string() +
                                             " --no-report",
                                         Dir() / "fresh_out.txt", Dir() / "fresh_err.txt");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_EQ(Count(cwd / "studies" / "one" / "results.db", "SELECT count(*) FROM trials"), 1);
}

TEST_F(StudyTest, KilledAndResumedEqualsStraightThrough) {
  const fs::path profile = Write("small.yaml", kSmallStudy);
  const fs::path db = Dir() / "killed.db";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const int devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, 1);
    dup2(devnull, 2);
    execl(M3P_CLI, M3P_CLI, "study", profile.c_str(), "--db", db.c_str(), "--out", (Dir() / "killed").c_str(),
          "--no-report", "--no-pictures", static_cast<char*>(nullptr));
    _exit(127);
  }
  // Kill -9 once two trials are stored (mid-way through the third, most likely).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (std::chrono::steady_clock::now() < deadline) {
    if (fs::exists(db) && Count(db, "SELECT count(*) FROM trials") >= 2) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  const int stored = Count(db, "SELECT count(*) FROM trials");
  ASSERT_GE(stored, 2);
  ASSERT_LT(stored, 6) << "the study finished before it could be killed";
  EXPECT_EQ(Text(db, "PRAGMA integrity_check"), "ok");
  EXPECT_EQ(Count(db, "SELECT count(*) FROM studies WHERE finished_at IS NULL"), 1);

  // Without --resume an existing database is refused, and left alone.
  const Result refused =
      Run("study " + profile.string() + " --db " + db.string() + " --out " + (Dir() / "killed").string() + " --no-report");
  EXPECT_EQ(refused.code, 2);
  EXPECT_NE(refused.err.find("--resume"), std::string::npos) << refused.err;
  EXPECT_EQ(Count(db, "SELECT count(*) FROM trials"), stored);

  const Result resumed = Run("study " + profile.string() + " --db " + db.string() + " --out " +
                             (Dir() / "killed").string() + " --resume --no-report --no-pictures");
  ASSERT_EQ(resumed.code, 0) << resumed.out << resumed.err;
  EXPECT_NE(resumed.out.find("already stored, skipped"), std::string::npos) << resumed.out;
  ExpectSameTrials(Straight(), db);
  // A second resume has nothing left to do.
  const Result again =
      Run("study " + profile.string() + " --db " + db.string() + " --resume --no-report --no-pictures");
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_EQ(Count(db, "SELECT count(*) FROM trials"), 6);
}

TEST_F(StudyTest, ShardsMergedEqualTheWhole) {
  const fs::path profile = Write("small.yaml", kSmallStudy);
  std::vector<std::string> shards;
  for (int i = 0; i < 3; ++i) {
    const fs::path db = Dir() / ("shard" + std::to_string(i) + ".db");
    const Result r = Run("study " + profile.string() + " --db " + db.string() + " --out " +
                         (Dir() / "shards").string() + " --shard " + std::to_string(i) + "/3 --no-pictures");
    ASSERT_EQ(r.code, 0) << r.out << r.err;
    EXPECT_EQ(Count(db, "SELECT count(*) FROM trials"), 2);
    EXPECT_EQ(Text(db, "SELECT shard FROM studies"), std::to_string(i) + "/3");
    shards.push_back(db.string());
  }
  const fs::path merged = Dir() / "merged.db";
  const Result m = Run("merge " + merged.string() + " " + shards[0] + " " + shards[1] + " " + shards[2]);
  ASSERT_EQ(m.code, 0) << m.err;
  ExpectSameTrials(Straight(), merged);
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM studies"), 3);
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM configurations"), 2);
  // Merging a shard again adds nothing.
  ASSERT_EQ(Run("merge " + merged.string() + " " + shards[1]).code, 0);
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM trials"), 6);
  EXPECT_EQ(Text(merged, "PRAGMA integrity_check"), "ok");
}

TEST_F(StudyTest, OmplExportLoadsInOmplsOwnImporter) {
  if (std::system("command -v ompl_benchmark_statistics >/dev/null 2>&1") != 0)
    M3P_SKIP_UNLESS_CI("ompl_benchmark_statistics (Debian ompl-demos) is not installed");
  const fs::path log = Dir() / "export.log";
  const Result r = Run("export " + Straight().string() + " --ompl-log " + log.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const fs::path omplDb = Dir() / "ompl.db";
  const std::string cmd = "cd " + Dir().string() + " && /usr/bin/python3 $(command -v ompl_benchmark_statistics) " +
                          log.string() + " -d " + omplDb.string() + " > ompl_import.txt 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << ReadFile(Dir() / "ompl_import.txt");
  EXPECT_EQ(Count(omplDb, "SELECT count(*) FROM experiments"), 1);
  EXPECT_EQ(Count(omplDb, "SELECT count(*) FROM plannerConfigs"), 2);
  EXPECT_EQ(Count(omplDb, "SELECT count(*) FROM runs"), 6);
  // solved = success, time = planning compute, and m3p's columns came through.
  EXPECT_EQ(Count(omplDb, "SELECT count(*) FROM runs WHERE solved = 1 AND time > 0 AND steps > 0"),
            Count(Straight(), "SELECT count(*) FROM trials WHERE success = 1"));
  EXPECT_EQ(Count(omplDb, "SELECT sum(steps) FROM runs"), Count(Straight(), "SELECT sum(steps) FROM trials"));
  EXPECT_EQ(Text(omplDb, "SELECT scenario FROM experiments"), "six_corridor");
  // Mode counts as progress data.
  EXPECT_EQ(Count(omplDb, "SELECT count(*) FROM progress"), Count(Straight(), "SELECT count(*) FROM mode_counts"));
}

TEST_F(StudyTest, BadProfilesExitTwoBeforeAnyTrialRuns) {
  struct Case {
    std::string name, text, field, expect;
  };
  const std::vector<Case> cases = {
      {"unknown_planner.yaml", "name: x\nscenarios: [six_corridor]\nplanners: [nbm3p, rrt_magic]\n", "planners[1]",
       "unknown planner 'rrt_magic'"},
      {"bad_param.yaml",
       "name: x\nscenarios: [six_corridor]\nplanners: [{name: a, preset: nbm3p, set: {rollout.cfail: 1e3}}]\n",
       "planners[0].set.rollout.cfail", "did you mean rollout.c_fail"},
      {"bad_value.yaml",
       "name: x\nscenarios: [six_corridor]\nplanners: [{name: a, preset: nbm3p, set: {rrt.iterations: -5}}]\n",
       "planners[0].set.rrt.iterations", "expected an integer"},
      {"missing_scenario.yaml", "name: x\nscenarios: [six_corridor, no_such_world]\nplanners: [nbm3p]\n",
       "scenarios[1]", "no_such_world"},
      {"malformed.yaml", "name: x\nscenarios: [six_corridor\nplanners: [nbm3p]\n", "", "invalid YAML at line"},
      {"unknown_key.yaml", "name: x\nscenarios: [six_corridor]\nplanners: [nbm3p]\nseedz: 3\n", "seedz", "unknown key"},
      {"bad_kidnap.yaml", "name: x\nscenarios: [six_corridor]\nplanners: [nbm3p]\nkidnaps: [anywhere]\n", "kidnaps[0]",
       "expected paper, random"},
      {"kidnap_in_wall.yaml", "name: x\nscenarios: [six_corridor]\nplanners: [nbm3p]\nkidnaps: [[15, 14, 0]]\n",
       "kidnaps[0]", "in collision"},
  };
  for (const Case& c : cases) {
    const fs::path profile = Write(c.name, c.text);
    const fs::path db = Dir() / (c.name + ".db");
    const Result r = Run("study " + profile.string() + " --db " + db.string() + " --no-report");
    EXPECT_EQ(r.code, 2) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(profile.string() + ": " + c.field), std::string::npos) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.name << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << c.name << ": one line, got " << r.err;
    EXPECT_FALSE(fs::exists(db)) << c.name << ": nothing may be written before the profile is checked";
  }
  const Result r = Run("study no_such_study --no-report");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("expected a built-in study (ablation, baselines, ceres, paper, pf, robust, scaling, threads"), std::string::npos)
      << r.err;
}

TEST_F(StudyTest, FailedTrialsAreRowsNotTheEndOfTheStudy) {
  // A timeout far below any trial's duration: every trial is killed and stored as a timeout row.
  std::string text = kSmallStudy;
  text.replace(text.find("trial_timeout_s: 300"), 20, "trial_timeout_s: 0.05");
  const fs::path db = Dir() / "timeouts.db";
  const Result r = Run("study " + Write("timeouts.yaml", text).string() + " --db " + db.string() + " --out " +
                       (Dir() / "timeouts").string() + " --no-pictures");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_EQ(Count(db, "SELECT count(*) FROM trials WHERE status = 'timeout' AND error LIKE 'killed after%'"), 6);
  EXPECT_NE(r.out.find("6 trial(s) failed"), std::string::npos) << r.out;
  // The report lists them with the commands that replay them.
  const std::string md = ReadFile(Dir() / "timeouts" / "report" / "report.md");
  EXPECT_NE(md.find("Failed trials (6)"), std::string::npos);
  EXPECT_NE(md.find("m3p run --scenario six_corridor --mission recover --planner random --set execution.max_steps=3000 "
                    "--seed 3 --threads 1"),
            std::string::npos);
}

TEST_F(StudyTest, ReportRendersInAHeadlessBrowser) {
  const char* chromium = "/usr/bin/chromium";
  if (!fs::exists(chromium)) M3P_SKIP_UNLESS_CI("chromium (Debian package) is not installed");
  const fs::path index = Straight().parent_path() / "report" / "index.html";
  ASSERT_TRUE(fs::exists(index));
  const fs::path profile_dir = Dir() / "chromium-profile";
  const fs::path dom = Dir() / "dom.html";
  const std::string flags = std::string(
                                " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
                                "--disable-background-networking --disable-component-update --disable-sync "
                                "--virtual-time-budget=10000 --user-data-dir=") +
                            profile_dir.string();
  const std::string cmd =
      std::string(chromium) + flags + " --dump-dom file://" + index.string() + " > " + dom.string() + " 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string html = ReadFile(dom);
  const std::size_t at = html.find("data-images=\"");
  ASSERT_NE(at, std::string::npos) << "the page's image check did not run";
  const std::string value = html.substr(at + 13, html.find('"', at + 13) - at - 13);
  const std::size_t slash = value.find('/');
  ASSERT_NE(slash, std::string::npos) << value;
  const int loaded = std::stoi(value.substr(0, slash)), total = std::stoi(value.substr(slash + 1));
  EXPECT_GE(total, 6) << "figures and episode pictures expected";
  EXPECT_EQ(loaded, total) << "images that did not decode in the browser";
  // A screenshot to look at (kept beside the report).
  const std::string shot = std::string(chromium) + flags + " --window-size=1280,2400 --screenshot=" +
                           (Straight().parent_path() / "report" / "screenshot.png").string() + " file://" +
                           index.string() + " >/dev/null 2>&1";
  EXPECT_EQ(std::system(shot.c_str()), 0);
}

// `m3p study --trace`: the same trial rows as the untraced study; every trial stores its phases and a
// trace that is Chrome trace-event JSON; export writes one file per trial; merge keeps both; the
// report gets its parallelism and throughput sections.
TEST_F(StudyTest, TracedTrialsStoreTheirTraceAndPhasesAndTheSameRows) {
  const fs::path out = Dir() / "traced";
  const Result r = Run("study " + Write("small.yaml", kSmallStudy).string() + " --out " + out.string() +
                       " --jobs 1 --no-pictures --trace");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const fs::path db = out / "results.db";
  ExpectSameTrials(Straight(), db);
  EXPECT_EQ(Count(db, "SELECT count(*) FROM trial_traces"), 6);
  EXPECT_EQ(Count(db, "SELECT count(*) FROM trial_phases WHERE phase = 'episode' AND instances = 1"), 6);
  EXPECT_EQ(Count(db, "SELECT count(*) FROM trial_phases WHERE phase = 'replan' AND instances >= 1 AND "
                      "work_s >= span_s AND span_s > 0 AND wall_s > 0"),
            6);
  // On one thread the work is the wall time (up to the clocks' rounding).
  EXPECT_EQ(Count(db, "SELECT count(*) FROM trial_phases WHERE abs(work_s - wall_s) > 1e-6 + 1e-6 * wall_s"), 0);
  EXPECT_GT(Count(db, "SELECT count(*) FROM studies WHERE trials_elapsed_s > 0"), 0);
  {
    store::ResultsDb open(db.string(), false);
    const auto traces = open.Traces();
    ASSERT_EQ(traces.size(), 6u);
    for (const auto& [key, id, json] : traces) {
      const nlohmann::json doc = nlohmann::json::parse(json);
      std::set<std::string> phases;
      for (const nlohmann::json& e : doc.at("traceEvents"))
        if (e.value("cat", "") == "phase") phases.insert(e.at("name").get<std::string>());
      EXPECT_TRUE(phases.count("episode") && phases.count("replan")) << key;
      EXPECT_EQ(doc.at("otherData").at("trial_key").get<std::string>(), key);
    }
  }
  const fs::path dir = Dir() / "traces";
  const Result ex = Run("export " + db.string() + " --traces " + dir.string());
  ASSERT_EQ(ex.code, 0) << ex.out << ex.err;
  EXPECT_NE(ex.out.find("Wrote 6 task trace(s)"), std::string::npos) << ex.out;
  int files = 0;
  for (const fs::directory_entry& f : fs::directory_iterator(dir)) {
    ++files;
    EXPECT_TRUE(nlohmann::json::accept(ReadFile(f.path()))) << f.path();
  }
  EXPECT_EQ(files, 6);
  const Result none = Run("export " + Straight().string() + " --traces " + (Dir() / "no_traces").string());
  EXPECT_EQ(none.code, 0) << none.err;
  EXPECT_NE(none.out.find("holds none"), std::string::npos) << none.out;
  const fs::path merged = Dir() / "traced_merged.db";
  const Result m = Run("merge " + merged.string() + " " + db.string());
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM trial_traces"), 6);
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM trial_phases"), Count(db, "SELECT count(*) FROM trial_phases"));
  const std::string report = ReadFile(out / "report" / "report.md");
  EXPECT_NE(report.find("## Parallelism (task traces)"), std::string::npos);
  EXPECT_NE(report.find("A representative replan"), std::string::npos);
  EXPECT_NE(report.find("## Throughput"), std::string::npos);
}

// ---- In process: the pieces the command is made of ----

// Known answers of the work-and-span model (study/trace_profile.hpp) on a hand-made two-thread trace:
// a replan (0-100 us) holding a target ranking (0-20: two 10 us tasks on two threads) and a pipeline
// (20-90: item 0's first stage 20 us then second-stage tasks of 20 and 10 us, item 1's first stage
// 20 us then one of 35 us).
TEST(TraceProfile, WorkAndSpanOfAHandMadeTrace) {
  std::vector<trace::Event> events;
  auto add = [&](const char* name, const char* cat, int thread, double b, double e, long long item = -1,
                 long long task = -1) {
    trace::Event ev;
    ev.name = name;
    ev.category = cat;
    ev.thread = thread;
    ev.begin_us = b;
    ev.end_us = e;
    if (item >= 0) {
      ev.arg_names[ev.nargs] = "item";
      ev.arg_values[ev.nargs++] = item;
    }
    if (task >= 0) {
      ev.arg_names[ev.nargs] = "task";
      ev.arg_values[ev.nargs++] = task;
    }
    events.push_back(ev);
  };
  add("replan", "phase", 0, 0, 100);
  add("nbm3p.targets", "phase", 0, 0, 20);
  add("nbm3p.targets", "task", 0, 0, 10);
  add("nbm3p.targets", "task", 1, 0, 10);
  add("nbm3p.candidates_and_rollouts", "phase", 0, 20, 90);
  add("nbm3p.candidates_and_rollouts", "task", 0, 20, 40, 0);
  add("nbm3p.candidates_and_rollouts", "task", 1, 20, 40, 1);
  add("nbm3p.candidates_and_rollouts", "task", 1, 40, 60, 0, 0);
  add("nbm3p.candidates_and_rollouts", "task", 0, 40, 50, 0, 1);
  add("nbm3p.candidates_and_rollouts", "task", 0, 50, 85, 1, 0);
  std::map<std::string, study::PhaseSummary> by;
  for (const study::PhaseSummary& p : study::SummarizePhases(events)) by[p.name] = p;
  ASSERT_EQ(by.size(), 3u);
  // targets: serial 20 - 10 = 10 us; work 10 + 20; span 10 + 10.
  EXPECT_NEAR(by["nbm3p.targets"].work_s, 30e-6, 1e-12);
  EXPECT_NEAR(by["nbm3p.targets"].span_s, 20e-6, 1e-12);
  EXPECT_EQ(by["nbm3p.targets"].tasks, 2);
  // pipeline: its tasks cover 20-85, serial 5 us; work 5 + 105; span 5 + item 1's chain 20 + 35.
  EXPECT_NEAR(by["nbm3p.candidates_and_rollouts"].work_s, 110e-6, 1e-12);
  EXPECT_NEAR(by["nbm3p.candidates_and_rollouts"].span_s, 60e-6, 1e-12);
  EXPECT_EQ(by["nbm3p.candidates_and_rollouts"].tasks, 5);
  // replan: serial 10 us outside its children; work 10 + 30 + 110; span 10 + 20 + 60; wall 100.
  EXPECT_NEAR(by["replan"].work_s, 150e-6, 1e-12);
  EXPECT_NEAR(by["replan"].span_s, 90e-6, 1e-12);
  EXPECT_NEAR(by["replan"].wall_s, 100e-6, 1e-12);
  EXPECT_NEAR(by["replan"].parallelism(), 150.0 / 90.0, 1e-9);
  // Brent's bound per instance: on 2 threads the replan takes at least max(150 / 2, 90) us; the
  // pipeline max(110 / 2, 60); on 16 threads both are their spans.
  EXPECT_NEAR(by["replan"].Bound(2), 150.0 / 90.0, 1e-9);
  EXPECT_NEAR(by["nbm3p.candidates_and_rollouts"].Bound(2), 110.0 / 60.0, 1e-9);
  EXPECT_NEAR(by["nbm3p.targets"].Bound(2), 30.0 / 20.0, 1e-9);
  EXPECT_NEAR(by["nbm3p.targets"].Bound(1), 1.0, 1e-9);
  EXPECT_EQ(study::SummarizePhases(events).front().name, "replan") << "by descending work (rows nest)";
}


TEST(Params, EveryParameterRoundTripsItsDefault) {
  const PlannerConfig defaults;
  std::set<std::string> names;
  for (const ParamInfo& p : PlannerParams()) {
    EXPECT_TRUE(names.insert(p.name).second) << "declared twice: " << p.name;
    EXPECT_FALSE(p.doc.empty()) << p.name;
    PlannerConfig c;
    SetPlannerParam(&c, p.name, p.get(defaults), "test");
    EXPECT_EQ(ConfigFingerprint(c), ConfigFingerprint(defaults)) << p.name;
  }
  EXPECT_GE(names.size(), 50u);
}

TEST(Params, SetChangesTheFieldAndTheFingerprint) {
  PlannerConfig c;
  SetPlannerParam(&c, "rollout.c_fail", "1e3", "test");
  EXPECT_EQ(c.nbm3p.rollout.c_fail, 1e3);
  SetPlannerParam(&c, "rrt.iterations", "2000", "test");
  EXPECT_EQ(c.nbm3p.rrt.iterations, 2000);
  SetPlannerParam(&c, "execution.remove_impossible_modes", "false", "test");
  EXPECT_FALSE(c.execution.remove_impossible_modes);
  EXPECT_NE(ConfigFingerprint(c), ConfigFingerprint(PlannerConfig{}));
  EXPECT_EQ(MakePlannerConfig("random", {}, "test").planner, "random");
}

TEST(Params, BadNamesAndValuesAreInputErrors) {
  PlannerConfig c;
  auto message = [&](const std::string& name, const std::string& value) {
    try {
      SetPlannerParam(&c, name, value, "src.yaml", "field");
    } catch (const InputError& e) {
      EXPECT_EQ(e.source(), "src.yaml");
      EXPECT_EQ(e.field(), "field");
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("rollout.cfail", "1").find("did you mean rollout.c_fail"), std::string::npos);
  EXPECT_NE(message("c_fail", "1").find("rollout.c_fail"), std::string::npos);
  EXPECT_NE(message("rrt.iterations", "1.5").find("expected an integer in [1, 10000000]"), std::string::npos);
  EXPECT_NE(message("gmm.delta_w", "2").find("expected a number in [0, 1]"), std::string::npos);
  EXPECT_NE(message("gmm.delta_w", "nan").find("expected a number"), std::string::npos);
  EXPECT_NE(message("gmm.delta_w", "0.5x").find("expected a number"), std::string::npos);
  EXPECT_NE(message("planner", "magic").find("expected one of nbm3p, random"), std::string::npos);
  EXPECT_NE(message("nbm3p.align_final_heading", "maybe").find("true or false"), std::string::npos);
  EXPECT_THROW(MakePlannerConfig("no_such_planner", {}, "test"), InputError);
}

TEST(Profile, ExpandsSeedMajorWithStableKeysAndPartitionsIntoShards) {
  const study::StudyProfile p = study::ParseStudyProfile(
      "name: t\nscenarios: [six_corridor]\nmissions: [recover, full]\nkidnaps: [paper, random]\n"
      "planners: [nbm3p, {name: risk, preset: nbm3p, set: {nbm3p.max_collision_risk: 0.2}}]\nseeds: [4, 7]\nthreads: [1, 2]\n",
      "t.yaml", "");
  const std::vector<study::TrialSpec> trials = study::ExpandTrials(p);
  ASSERT_EQ(trials.size(), 2u * 2u * 2u * 2u * 2u);
  EXPECT_EQ(trials.front().seed, 4u);
  EXPECT_EQ(trials[trials.size() / 2].seed, 7u);  // seed-major
  std::set<std::string> keys;
  for (const study::TrialSpec& t : trials) EXPECT_TRUE(keys.insert(t.key).second) << t.key;
  EXPECT_EQ(trials.front().key, "six_corridor|recover|paper|nbm3p@" + p.planners[0].fingerprint + "|4|t1");
  EXPECT_NE(p.planners[0].fingerprint, p.planners[1].fingerprint);
  // Shards partition the trials.
  std::multiset<std::string> union_keys;
  for (int i = 0; i < 5; ++i)
    for (const study::TrialSpec& t : study::ShardOf(trials, i, 5)) union_keys.insert(t.key);
  EXPECT_EQ(union_keys.size(), trials.size());
  EXPECT_EQ(std::set<std::string>(union_keys.begin(), union_keys.end()), keys);
}

TEST(Kidnap, RandomPosesAreCollisionFreeDeterministicAndSpread) {
  const Scenario& sc = test::SixCorridor();
  const CollisionMap map(sc.world);
  const LandmarkSensor sensor(sc.landmarks, sc.sensor, map);
  std::vector<int> visible;
  double min_x = 1e9, max_x = -1e9;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    const Pose p = DrawKidnapPose(sc, seed, false);
    EXPECT_EQ(p, DrawKidnapPose(sc, seed, false));
    EXPECT_TRUE(map.IsDiskFree(Position(p), sc.robot_radius_m + 0.05)) << p.transpose();
    min_x = std::min(min_x, p.x());
    max_x = std::max(max_x, p.x());
    const Pose q = DrawKidnapPose(sc, seed, true);
    sensor.VisibleLandmarks(q, &visible);
    EXPECT_FALSE(visible.empty()) << q.transpose();
  }
  EXPECT_GT(max_x - min_x, 15.0);
  EXPECT_EQ(KidnapSpec::Parse("10,29,0", "t", "k").Label(), "pose(10,29,0)");
  EXPECT_EQ(KidnapSpec::Parse("pose(10,29,0)", "t", "k").pose, Pose(10, 29, 0));
  EXPECT_THROW(KidnapSpec::Parse("10,29", "t", "k"), InputError);
  EXPECT_THROW(WithKidnap(sc, KidnapSpec::Parse("15,14,0", "t", "k"), 1), InputError);  // inside a block
}

}  // namespace
