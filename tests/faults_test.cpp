// Damaged results databases and faults during a study (issue 23), with the real m3p binary.
//
// A results database that is not one (garbage bytes, truncated, empty, a directory, unreadable, an
// SQLite file of something else, m3p's with a table gone) given to `m3p report`, `export`, `merge`
// (as an input or as the output) and `study --resume` exits 2 with one line that names the file and
// what is wrong, never "internal error" or a traceback, and leaves every file as it was. A full disk
// (SQLite's own SQLITE_FULL, brought about by the test-only M3P_FAULT_DB_MAX_PAGES) stops a study
// with what was saved and the command that continues it; SIGTERM and a Ctrl-C to the process group
// store the trials in flight as interrupted rows, and --resume completes the study with the same
// trial rows (timings aside) as a study run straight through; a trial past its memory limit is a
// `memory` row and the study goes on.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "cli_support.hpp"
#include "results_db_support.hpp"
#include "sanitized.hpp"

namespace {

namespace fs = std::filesystem;
using m3p::test::CliResult;
using m3p::test::Count;
using m3p::test::ExpectSameTrials;
using m3p::test::ReadFile;
using m3p::test::Text;

// Ten quick trials: the random policy at the paper's pose (a fraction of a second each).
const char* kTenTrials = R"(name: ten
description: ten quick trials for the fault tests
scenarios: [six_corridor]
missions: [recover]
kidnaps: [paper]
planners: [random]
seeds: {first: 1, count: 10}
limits: {recovery_steps: 3000, trial_timeout_s: 300}
pictures: false
)";

class FaultsTest : public ::testing::Test {
 protected:
  // World-writable, so that the unreadable case can run m3p as `nobody` (root reads any file).
  static fs::path Dir() {
    static const fs::path d = [] {
      fs::path p = fs::temp_directory_path() / ("m3p_faults_" + std::to_string(::getpid()));
      fs::create_directories(p);
      fs::permissions(p, fs::perms::all);
      return p;
    }();
    return d;
  }
  static void TearDownTestSuite() { fs::remove_all(Dir()); }

  static CliResult Run(const std::string& args, const std::string& prefix = "") {
    static int n = 0;
    const fs::path out = Dir() / ("stdout" + std::to_string(n) + ".txt");
    const fs::path err = Dir() / ("stderr" + std::to_string(n++) + ".txt");
    return m3p::test::RunCommand("cd " + Dir().string() + " && " + prefix + M3P_CLI + " " + args, out, err);
  }

  static fs::path Profile() {
    static const fs::path p = [] {
      const fs::path f = Dir() / "ten.yaml";
      std::ofstream(f) << kTenTrials;
      fs::permissions(f, fs::perms::all);
      return f;
    }();
    return p;
  }

  // The ten trials run straight through, one at a time: what every stopped and resumed study must equal.
  static const fs::path& Straight() {
    static const fs::path db = [] {
      const fs::path out = Dir() / "straight";
      const CliResult r = Run("study " + Profile().string() + " --out " + out.string() + " --jobs 1 --no-report");
      EXPECT_EQ(r.code, 0) << r.out << r.err;
      return out / "results.db";
    }();
    return db;
  }

  static std::string Bytes(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }

  static void Copy(const fs::path& from, const fs::path& to) {
    fs::copy_file(from, to, fs::copy_options::overwrite_existing);
  }

  // A copy of the straight database with its WAL folded in (a single file to damage).
  static fs::path Good(const std::string& name) {
    const fs::path p = Dir() / name;
    {
      m3p::store::Database d(Straight().string(), false);
      d.Exec("PRAGMA wal_checkpoint(TRUNCATE)");
    }
    Copy(Straight(), p);
    fs::permissions(p, fs::perms::all);
    return p;
  }
};

// One line on stderr, naming the file, with the expected words; never a bug's words.
void ExpectOneLine(const CliResult& r, const std::string& path, const std::string& expect, const std::string& what) {
  EXPECT_EQ(r.code, 2) << what << ": " << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << what << ": one line, got " << r.err;
  EXPECT_NE(r.err.find(path + ": "), std::string::npos) << what << ": the file is named: " << r.err;
  EXPECT_NE(r.err.find(expect), std::string::npos) << what << ": expected '" << expect << "' in " << r.err;
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << what << ": " << r.err;
  EXPECT_EQ(r.err.find("Traceback"), std::string::npos) << what << ": " << r.err;
}

struct Damage {
  std::string name;
  std::function<void(const fs::path&)> make;
  std::string m3p_says;     ///< in the message of export, merge and study --resume
  std::string report_says;  ///< in the report script's message
  bool as_nobody = false;   ///< run as `nobody` (an unreadable file; root reads any)
};

TEST_F(FaultsTest, DamagedDatabasesExitTwoNamingTheFileAndLeaveEveryFileAsItWas) {
  const bool root = geteuid() == 0;
  const std::vector<Damage> damages = {
      {"garbage", [](const fs::path& p) { std::ofstream(p, std::ios::binary) << std::string(5000, '\x5a') << "x"; },
       "not an SQLite database (file is not a database)", "not an SQLite database"},
      {"truncated_header",
       [](const fs::path& p) {
         Copy(Good("src_header.db"), p);
         fs::resize_file(p, 3000);
       },
       "damaged database (database disk image is malformed): SQLite may recover what is readable with `sqlite3 ",
       "damaged database"},
      {"truncated_mid",
       [](const fs::path& p) {
         Copy(Good("src_mid.db"), p);
         fs::resize_file(p, fs::file_size(p) * 7 / 10);
       },
       "damaged database", "SQLite may recover what is readable with `sqlite3 "},
      {"empty", [](const fs::path& p) { std::ofstream(p, std::ios::binary).flush(); },
       "an empty file, not an m3p results database", "an empty file"},
      {"foreign_sqlite",
       [](const fs::path& p) {
         m3p::store::Database d(p.string(), true);
         d.Exec("CREATE TABLE recipes(name TEXT)");
       },
       "not an m3p results database (no meta table)", "no table 'meta'"},
      {"no_trials_table",
       [](const fs::path& p) {
         Copy(Good("src_tables.db"), p);
         m3p::store::Database d(p.string(), false);
         d.Exec("DROP TABLE mode_counts; DROP TABLE replans; DROP TABLE trials");
       },
       "not an m3p results database: no table(s) trials", "no table 'trials'"},
      {"unreadable",
       [](const fs::path& p) {
         Copy(Good("src_unreadable.db"), p);
         fs::permissions(p, fs::perms::none);
       },
       "cannot open (unable to open database file: Permission denied)", "cannot read: Permission denied", root},
  };
  const std::string nobody = "setpriv --reuid=nobody --regid=nogroup --clear-groups ";
  for (const Damage& d : damages) {
    SCOPED_TRACE(d.name);
    const std::string file = d.name + ".db";  // named as given, relative to the working directory
    const fs::path path = Dir() / file;
    d.make(path);
    const std::string before = root && d.as_nobody ? "" : Bytes(path);
    const std::string prefix = d.as_nobody ? nobody : "";
    const bool empty = d.name == "empty";

    const CliResult report = Run("report " + file + " --out " + d.name + "_report", prefix);
    ExpectOneLine(report, file, d.report_says, "report");
    EXPECT_FALSE(fs::exists(Dir() / (d.name + "_report"))) << "nothing is written for a bad database";

    const CliResult exported = Run("export " + file + " --ompl-log " + d.name + ".log", prefix);
    ExpectOneLine(exported, file, d.m3p_says, "export");
    EXPECT_FALSE(fs::exists(Dir() / (d.name + ".log")));

    // As merge's input: no output is made, and an existing one keeps its bytes.
    const CliResult merged = Run("merge " + d.name + "_new.db " + file, prefix);
    ExpectOneLine(merged, file, d.m3p_says, "merge input");
    EXPECT_FALSE(fs::exists(Dir() / (d.name + "_new.db"))) << "a damaged input makes no output";
    const fs::path existing = Good(d.name + "_existing.db");
    const std::string existing_bytes = Bytes(existing);
    ExpectOneLine(Run("merge " + existing.filename().string() + " " + file, prefix), file, d.m3p_says,
                  "merge input into an existing output");
    EXPECT_EQ(Bytes(existing), existing_bytes) << "the existing output is left as it was";

    // As merge's output, and as the database a study resumes: an empty file holds nothing to lose
    // and becomes the results database (tested below); every other one is refused and left alone.
    if (!empty) {
      const fs::path input = Good(d.name + "_input.db");
      ExpectOneLine(Run("merge " + file + " " + input.filename().string(), prefix), file, d.m3p_says, "merge output");
      const CliResult resumed =
          Run("study " + Profile().string() + " --db " + file + " --out " + d.name + "_study --resume --no-report",
              prefix);
      ExpectOneLine(resumed, file, d.m3p_says, "study --resume");
    }
    if (!(root && d.as_nobody)) {
      EXPECT_EQ(Bytes(path), before) << "the damaged file is left as it was";
    }
    for (const char* suffix : {"-wal", "-shm", "-journal"})
      EXPECT_FALSE(fs::exists(path.string() + suffix)) << suffix;
  }
  // A directory, and a file that is not there.
  fs::create_directories(Dir() / "folder.db");
  ExpectOneLine(Run("report folder.db --out folder_report"), "folder.db", "expected an existing results database",
                "report");
  ExpectOneLine(Run("export folder.db --ompl-log folder.log"), "folder.db", "expected an existing results database",
                "export");
  ExpectOneLine(Run("merge folder_new.db folder.db"), "folder.db", "expected an existing results database", "merge");
  ExpectOneLine(Run("merge folder.db " + Good("folder_input.db").filename().string()), "folder.db",
                "expected a database file, got a directory", "merge output");
  ExpectOneLine(Run("study " + Profile().string() + " --db folder.db --out folder_study --resume --no-report"),
                "folder.db", "expected a file path, got a directory", "study --resume");
  ExpectOneLine(Run("export missing.db --ompl-log missing.log"), "missing.db", "expected an existing results database",
                "export");
}

// A recovered database (the recipe the damaged-database message gives) can have rows whose trial
// was lost: a study is not resumed into it (their ids would be reused), and merge, which copies
// only whole trials, makes it whole.
TEST_F(FaultsTest, ARecoveredDatabaseWithOrphanRowsIsMadeWholeByMerge) {
  const fs::path recovered = Good("recovered.db");
  {
    m3p::store::Database d(recovered.string(), false);
    d.Exec("PRAGMA foreign_keys=OFF; DELETE FROM trials WHERE trial_index >= 5");
  }
  const CliResult refused =
      Run("study " + Profile().string() + " --db recovered.db --out recovered_study --resume --no-report");
  ExpectOneLine(refused, "recovered.db", "refer to rows that are not there", "study --resume");
  EXPECT_NE(refused.err.find("m3p merge whole.db recovered.db"), std::string::npos) << refused.err;
  ASSERT_EQ(Run("merge whole.db recovered.db").code, 0);
  const CliResult resumed = Run("study " + Profile().string() + " --db whole.db --out whole_study --resume --no-report");
  ASSERT_EQ(resumed.code, 0) << resumed.err;
  ExpectSameTrials(Straight(), Dir() / "whole.db");
}

TEST_F(FaultsTest, AnEmptyFileBecomesTheResultsDatabaseOfAMergeOrAStudy) {
  std::ofstream(Dir() / "empty_out.db").flush();
  ASSERT_EQ(Run("merge empty_out.db " + Good("empty_in.db").filename().string()).code, 0);
  EXPECT_EQ(Count(Dir() / "empty_out.db", "SELECT count(*) FROM trials"), 10);
  std::ofstream(Dir() / "empty_study.db").flush();
  const CliResult r = Run("study " + Profile().string() + " --db empty_study.db --out empty_study --resume --no-report");
  ASSERT_EQ(r.code, 0) << r.err;
  ExpectSameTrials(Straight(), Dir() / "empty_study.db");
}

// SQLITE_FULL from SQLite itself: the database may grow to a fixed number of pages (PRAGMA
// max_page_count through M3P_FAULT_DB_MAX_PAGES), as a full disk stops it growing.
TEST_F(FaultsTest, AFullDiskStopsTheStudyWithWhatWasSavedAndHowToContinue) {
  const int schema_pages = [] {
    const fs::path probe = Dir() / "probe.db";
    m3p::store::ResultsDb db(probe.string(), true);
    m3p::store::Statement st = db.db().Prepare("PRAGMA page_count");
    return st.Step() ? static_cast<int>(st.Int(0)) : 0;
  }();
  ASSERT_GT(schema_pages, 0);
  const CliResult full = Run("study " + Profile().string() + " --db full.db --out full --jobs 2 --no-report",
                             "M3P_FAULT_DB_MAX_PAGES=" + std::to_string(schema_pages + 8) + " ");
  EXPECT_EQ(full.code, 2) << full.out << full.err;
  EXPECT_EQ(std::count(full.err.begin(), full.err.end(), '\n'), 1) << full.err;
  EXPECT_NE(full.err.find("m3p: disk full (SQLite: database or disk is full): "), std::string::npos) << full.err;
  const std::string resume = "free space and continue with: m3p study " + Profile().string() +
                             " --out full --db full.db --resume\n";
  EXPECT_NE(full.err.find(resume), std::string::npos) << full.err;
  EXPECT_EQ(full.err.find("internal error"), std::string::npos) << full.err;
  // What it says was saved is what is there, intact.
  const fs::path db = Dir() / "full.db";
  const int stored = Count(db, "SELECT count(*) FROM trials");
  EXPECT_GT(stored, 0);
  EXPECT_LT(stored, 10) << "the page limit was meant to fill the database mid-way";
  EXPECT_NE(full.err.find(": " + std::to_string(stored) + " trial(s) of this run saved in full.db"), std::string::npos)
      << full.err;
  EXPECT_EQ(Text(db, "PRAGMA integrity_check"), "ok");
  EXPECT_EQ(Count(db, "SELECT count(*) FROM trials WHERE status != 'ok'"), 0);
  // The command it gives, with space again, completes the study.
  const CliResult resumed = Run("study " + Profile().string() + " --out full --db full.db --resume --no-report");
  ASSERT_EQ(resumed.code, 0) << resumed.out << resumed.err;
  ExpectSameTrials(Straight(), db);
  // A full disk as the study starts (no room for its schema) says the same, with nothing saved.
  const CliResult at_start = Run("study " + Profile().string() + " --db full0.db --out full0 --no-report",
                                 "M3P_FAULT_DB_MAX_PAGES=2 ");
  EXPECT_EQ(at_start.code, 2) << at_start.err;
  EXPECT_NE(at_start.err.find("disk full (SQLite: database or disk is full): 0 trial(s) of this run saved in full0.db"),
            std::string::npos)
      << at_start.err;
}

// Starts `m3p study` on the ten trials into `db` (its own process group) and signals it once
// `after` trials are stored; returns its exit code.
int StudyStoppedBy(int sig, bool group, const fs::path& dir, const fs::path& profile, const fs::path& db, int after) {
  const pid_t pid = fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    setpgid(0, 0);
    const int devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, 1);
    dup2(open((dir / (db.filename().string() + ".stderr")).c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644), 2);
    execl(M3P_CLI, M3P_CLI, "study", profile.c_str(), "--db", db.c_str(), "--out", (dir / "stopped").c_str(), "--jobs",
          "2", "--no-report", static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (std::chrono::steady_clock::now() < deadline) {
    if (fs::exists(db) && Count(db, "SELECT count(*) FROM trials") >= after) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  kill(group ? -pid : pid, sig);
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

TEST_F(FaultsTest, SigtermAndCtrlCStoreTheTrialsInFlightAsInterruptedAndResumeCompletesTheStudy) {
  struct Case {
    int sig;
    bool group;  ///< to the process group, as a terminal's Ctrl-C (the trials get it too)
    std::string name;
    int code;
  };
  for (const Case& c : {Case{SIGTERM, false, "sigterm", 143}, Case{SIGINT, true, "ctrl_c", 130}}) {
    SCOPED_TRACE(c.name);
    const fs::path db = Dir() / (c.name + ".db");
    const int code = StudyStoppedBy(c.sig, c.group, Dir(), Profile(), db, 2);
    EXPECT_EQ(code, c.code);
    const std::string err = ReadFile(Dir() / (c.name + ".db.stderr"));
    EXPECT_NE(err.find(std::string("m3p: interrupted by ") + (c.sig == SIGTERM ? "SIGTERM" : "SIGINT")),
              std::string::npos)
        << err;
    EXPECT_NE(err.find("continue with: m3p study " + Profile().string() + " --out " + (Dir() / "stopped").string() +
                       " --db " + db.string() + " --resume"),
              std::string::npos)
        << err;
    const int ok = Count(db, "SELECT count(*) FROM trials WHERE status = 'ok'");
    const int interrupted = Count(db, "SELECT count(*) FROM trials WHERE status = 'interrupted'");
    ASSERT_GE(ok, 2);
    ASSERT_LT(ok, 10) << "the study finished before it could be stopped";
    EXPECT_GE(interrupted, 1) << "a trial was in flight (two at a time)";
    EXPECT_EQ(Count(db, "SELECT count(*) FROM trials"), ok + interrupted) << "no crash rows: " << err;
    EXPECT_EQ(Count(db, "SELECT count(*) FROM trials WHERE status = 'interrupted' AND record_json IS NULL AND error "
                        "LIKE 'running when the study was stopped by SIG%'"),
              interrupted);
    EXPECT_EQ(Text(db, "PRAGMA integrity_check"), "ok");
    EXPECT_EQ(Count(db, "SELECT count(*) FROM studies WHERE finished_at IS NOT NULL"), 1);
    // A stopped study's database reports (its interrupted rows among the failed trials), and merges
    // without its placeholders.
    const CliResult report = Run("report " + db.string() + " --out " + c.name + "_report");
    EXPECT_EQ(report.code, 0) << report.err;
    ASSERT_EQ(Run("merge " + c.name + "_merged.db " + db.string()).code, 0);
    EXPECT_EQ(Count(Dir() / (c.name + "_merged.db"), "SELECT count(*) FROM trials"), ok);
    // --resume re-runs the interrupted trials and replaces their rows: the straight study's rows.
    const CliResult resumed = Run("study " + Profile().string() + " --out " + (Dir() / "stopped").string() + " --db " +
                                  db.string() + " --resume --no-report");
    ASSERT_EQ(resumed.code, 0) << resumed.out << resumed.err;
    EXPECT_NE(resumed.out.find(std::to_string(10 - ok) + " trials (" + std::to_string(ok) + " already stored, skipped)"),
              std::string::npos)
        << resumed.out;
    EXPECT_EQ(Count(db, "SELECT count(*) FROM trials WHERE status = 'interrupted'"), 0);
    ExpectSameTrials(Straight(), db);
  }
}

TEST_F(FaultsTest, ATrialPastItsMemoryLimitIsAMemoryRowAndTheStudyGoesOn) {
  // AddressSanitizer reserves terabytes of address space for its shadow memory at start-up, so a trial
  // of the sanitizer build's m3p cannot run under an address-space limit at all (it exits 1 before
  // its first step): the limit is the release suite's to test.
  if (m3p::SanitizedBuild()) GTEST_SKIP() << "RLIMIT_AS and AddressSanitizer's shadow memory do not mix";
  // An absurd limit (1 MiB of address space): every trial's first allocation fails.
  const CliResult tiny = Run("study " + Profile().string() + " --db tiny.db --out tiny --trial-memory-mb 1 --no-report");
  ASSERT_EQ(tiny.code, 0) << tiny.out << tiny.err;
  const fs::path db = Dir() / "tiny.db";
  EXPECT_EQ(Count(db, "SELECT count(*) FROM trials WHERE status = 'memory' AND error LIKE 'out of memory: an "
                      "allocation failed under the trial memory limit of 1 MiB%'"),
            10);
  EXPECT_NE(tiny.out.find("10 trial(s) failed"), std::string::npos) << tiny.out;
  // The same from the profile's limits, and the report lists them.
  std::string text = kTenTrials;
  text.replace(text.find("trial_timeout_s: 300"), 20, "trial_timeout_s: 300, trial_memory_mb: 1");
  const fs::path profile = Dir() / "tiny.yaml";
  std::ofstream(profile) << text;
  const CliResult from_profile = Run("study " + profile.string() + " --db tiny_profile.db --out tiny_profile");
  ASSERT_EQ(from_profile.code, 0) << from_profile.out << from_profile.err;
  EXPECT_EQ(Count(Dir() / "tiny_profile.db", "SELECT count(*) FROM trials WHERE status = 'memory'"), 10);
  EXPECT_NE(ReadFile(Dir() / "tiny_profile" / "report" / "report.md").find("Failed trials (10)"), std::string::npos);
  // A limit the trials fit in changes nothing.
  const CliResult roomy =
      Run("study " + Profile().string() + " --db roomy.db --out roomy --trial-memory-mb 8192 --no-report");
  ASSERT_EQ(roomy.code, 0) << roomy.err;
  ExpectSameTrials(Straight(), Dir() / "roomy.db");
  // Bad values are refused before anything runs.
  const CliResult bad = Run("study " + Profile().string() + " --db bad.db --out bad --trial-memory-mb 0 --no-report");
  EXPECT_EQ(bad.code, 2) << bad.err;
  EXPECT_NE(bad.err.find("--trial-memory-mb: expected a number of MiB"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(Dir() / "bad.db"));
}

}  // namespace
