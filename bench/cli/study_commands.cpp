// `m3p study [PROFILE]` and `m3p studies`: seeded trials of every planner of a profile into a
// results database, then the summary table and the report.

#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <optional>
#include <string>

#include "cli/commands.hpp"
#include "m3p/common/error.hpp"
#include "m3p/common/output_file.hpp"
#include "m3p/common/format.hpp"
#include "store/results_db.hpp"
#include "study/machine.hpp"
#include "study/profile.hpp"
#include "study/runner.hpp"

namespace m3p::cli {

struct StudyOptions {
  CLI::App* study = nullptr;
  CLI::App* studies = nullptr;
  std::string profile = "paper";
  int trials = 0;
  int jobs = 1;
  int threads = 0;
  std::string db;
  std::string out;
  std::string shard;
  bool resume = false;
  bool fresh = false;
  bool no_report = false;
  bool no_pictures = false;
  bool quiet = false;
};

StudyOptions* AddStudyCommands(CLI::App* app) {
  auto* o = new StudyOptions;
  CLI::App* s = app->add_subcommand("study",
                                    "Run a study: seeded trials of every planner, into a results database, "
                                    "with statistics and a report");
  o->study = s;
  s->add_option("profile", o->profile, "A built-in study (m3p studies lists them) or a profile YAML file")
      ->capture_default_str();
  s->add_option("--trials", o->trials, "Seeds per setting (replaces the profile's seeds with 1..N)");
  s->add_option("--jobs", o->jobs, "Trials at once (separate processes); timings are trustworthy with 1")
      ->capture_default_str();
  s->add_option("--threads", o->threads, "Threads inside each trial (replaces the profile's threads)");
  s->add_option("--out", o->out, "Output folder (default studies/<name>): results.db and report/");
  s->add_option("--db", o->db, "Results database (default <out>/results.db)");
  s->add_option("--shard", o->shard, "Run only shard I of N (I/N, 0-based): trials whose index is I modulo N");
  s->add_flag("--resume", o->resume, "Continue a study: skip the trials stored for the same profile and commit");
  s->add_flag("--fresh", o->fresh, "Replace an existing database");
  s->add_flag("--no-report", o->no_report, "Do not write the report at the end");
  s->add_flag("--no-pictures", o->no_pictures, "Do not store representative episode pictures");
  s->add_flag("--quiet", o->quiet, "Print only errors and the report's location");
  o->studies = app->add_subcommand("studies", "List the built-in study profiles");
  return o;
}

bool StudyCommandParsed(const StudyOptions& o) { return o.study->parsed() || o.studies->parsed(); }

namespace {

std::pair<int, int> ParseShard(const std::string& text) {
  const std::size_t slash = text.find('/');
  try {
    if (slash != std::string::npos) {
      std::size_t a = 0, b = 0;
      const int i = std::stoi(text.substr(0, slash), &a);
      const int n = std::stoi(text.substr(slash + 1), &b);
      if (a == slash && b == text.size() - slash - 1 && n >= 1 && i >= 0 && i < n) return {i, n};
    }
  } catch (const std::exception&) {
  }
  throw InputError("command line", "--shard", "expected I/N with 0 <= I < N, got '" + text + "'");
}

}  // namespace

int RunStudyCommands(const StudyOptions& o) {
  if (o.studies->parsed()) {
    for (const std::string& n : study::BuiltinStudyNames()) {
      const std::string d = study::BuiltinStudyDescription(n);
      std::cout << n << (d.empty() ? "" : "  " + d) << '\n';
    }
    return 0;
  }
  if (o.jobs < 1 || o.jobs > 1024) throw InputError("command line", "--jobs", "expected a number in [1, 1024]");
  if (o.threads < 0 || o.threads > 1024)
    throw InputError("command line", "--threads", "expected a number in [1, 1024]");
  if (o.trials < 0 || o.trials > 10000000) throw InputError("command line", "--trials", "expected a number >= 1");
  if (o.resume && o.fresh) throw InputError("command line", "--fresh", "give either --resume or --fresh");
  std::optional<std::pair<int, int>> shard;
  if (!o.shard.empty()) shard = ParseShard(o.shard);

  // Everything is checked before any trial runs: the profile (planners, parameters, scenarios) and
  // the outputs.
  study::StudyProfile profile = study::LoadStudyProfile(o.profile);
  if (o.trials > 0) study::SetTrialCount(&profile, o.trials);
  const std::string out_dir = o.out.empty() ? "studies/" + profile.name : o.out;
  const std::string db = o.db.empty() ? out_dir + "/results.db" : o.db;
  if (std::filesystem::exists(out_dir) && !std::filesystem::is_directory(out_dir))
    throw InputError(out_dir, "--out", "expected a directory, got a file");
  std::filesystem::create_directories(out_dir);
  if (std::filesystem::exists(db)) {
    if (std::filesystem::is_directory(db)) throw InputError(db, "--db", "expected a file path, got a directory");
    if (o.fresh) {
      for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(db + suffix);
    } else if (!o.resume) {
      throw InputError(db, "--db", "exists: pass --resume to continue that study, or --fresh to replace it");
    }
  } else {
    CheckOutputFile(db, "--db");
  }
  const std::vector<Scenario> scenarios = study::LoadStudyScenarios(profile);

  study::RunnerOptions ro;
  ro.db_path = db;
  ro.jobs = o.jobs;
  if (o.threads > 0) ro.threads = o.threads;
  ro.resume = o.resume;
  ro.shard = shard;
  ro.pictures = !o.no_pictures;
  ro.progress_tty = isatty(STDOUT_FILENO) != 0;
  ro.quiet = o.quiet;
  ro.command_line = g_command_line;
  const study::RunSummary summary = study::RunStudy(profile, scenarios, ro, std::cout);
  if (summary.interrupted) {
    std::cout << "Interrupted after " << summary.run << " trials; they are stored in " << db
              << ". Continue with: m3p study " << o.profile << " --db " << db << " --resume\n";
    return 130;
  }
  const study::GitState git = study::BuildGitState();
  if (!o.quiet) {
    std::cout << "\nSummary (" << (shard ? "this shard's database" : "every trial stored for this profile and commit")
              << "; success = localized to the true pose"
              << " [recover] / reached the goal after a correct recovery [full]; "
              << "steps of the recovery, correct trials only):\n"
              << study::SummaryTable(db, study::ProfileHash(profile.text), git.commit);
    if (summary.failed > 0)
      std::cout << summary.failed << " trial(s) failed (crash, error or timeout): they are rows with their reason.\n";
  }
  if (!o.no_report && !shard) {
    const std::string report_dir = out_dir + "/report";
    const int rc = MakeReport(db, report_dir, o.quiet);
    if (rc != 0) return rc;
  }
  std::cout << "Results: " << db << '\n';
  return 0;
}

}  // namespace m3p::cli
