// `m3p merge`, `m3p export`, `m3p report`: what can be done with a results database.

#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "cli/data_dir.hpp"
#include "m3p/common/error.hpp"
#include "m3p/common/output_file.hpp"
#include "store/ompl_export.hpp"
#include "store/results_db.hpp"

namespace m3p::cli {

struct DbOptions {
  CLI::App* merge = nullptr;
  CLI::App* export_ = nullptr;
  CLI::App* report = nullptr;
  std::string merge_out;
  std::vector<std::string> merge_inputs;
  std::string export_db;
  std::string ompl_log;
  std::string traces_dir;
  std::string report_db;
  std::string report_out;
};

std::shared_ptr<DbOptions> AddDbCommands(CLI::App* app) {
  auto o = std::make_shared<DbOptions>();
  o->merge = app->add_subcommand("merge", "Join results databases (the shards of a study) into one");
  o->merge->add_option("out", o->merge_out, "The merged database (created if missing)")->required();
  o->merge->add_option("inputs", o->merge_inputs, "Databases to merge into it")->required();
  o->export_ = app->add_subcommand(
      "export", "Export a results database: OMPL's benchmark log format, or the task traces of a traced study");
  o->export_->add_option("db", o->export_db, "Results database")->required();
  CLI::Option* ompl = o->export_->add_option("--ompl-log", o->ompl_log,
                                             "Write OMPL benchmark log(s) here (for ompl_benchmark_statistics)");
  CLI::Option* traces = o->export_->add_option(
      "--traces", o->traces_dir,
      "Write the task trace of every trial a `m3p study --trace` stored into this folder, one Chrome trace-event "
      "JSON file per trial (chrome://tracing, Perfetto, speedscope), named after the trial key");
  ompl->excludes(traces);
  o->report = app->add_subcommand("report", "Write the HTML and Markdown report of a results database");
  o->report->add_option("db", o->report_db, "Results database")->required();
  o->report->add_option("--out", o->report_out, "Report folder (index.html, report.md, figures)")->required();
  return o;
}

bool DbCommandParsed(const DbOptions& o) { return o.merge->parsed() || o.export_->parsed() || o.report->parsed(); }

namespace {

void RequireDatabase(const std::string& path, const std::string& field) {
  if (!std::filesystem::is_regular_file(path)) throw InputError(path, field, "expected an existing results database");
}

// M3P_REPORT_SCRIPT, else share/m3p/reports/study_report.py beside the executable (cli/data_dir.hpp).
std::string FindReportScript() {
  if (const char* env = std::getenv("M3P_REPORT_SCRIPT")) return env;
  return FindDataFile("reports/study_report.py");
}

std::string FindPython() {
  if (const char* env = std::getenv("M3P_PYTHON")) return env;
  // Debian's interpreter, which has python3-matplotlib (a pyenv shim earlier on PATH may not).
  return std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
}

// A trace's file name: the trial key with every character but [A-Za-z0-9._-] made '_', and the trial's
// id (keys of repeated trials are the same).
std::string TraceFileName(const std::string& key, std::int64_t id) {
  std::string name;
  for (char c : key) name += (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-') ? c : '_';
  return name + "-" + std::to_string(id) + ".trace.json";
}

}  // namespace

int MakeReport(const std::string& db, const std::string& out_dir, bool quiet) {
  RequireDatabase(db, "db");
  CheckOutputDirectory(out_dir, "--out");
  const std::string script = FindReportScript();
  if (script.empty()) {
    std::string tried;
    for (const std::string& d : DataDirCandidates()) tried += (tried.empty() ? "" : ", ") + d + "/reports";
    throw InputError("study_report.py", "M3P_REPORT_SCRIPT",
                     "the report script is missing from " + tried +
                         " (install m3p with cmake --install, or set M3P_REPORT_SCRIPT or M3P_DATA_DIR)");
  }
  if (!std::filesystem::is_regular_file(script))
    throw InputError(script, "M3P_REPORT_SCRIPT", "the report script is missing (set M3P_REPORT_SCRIPT)");
  const std::string python = FindPython();
  std::vector<std::string> args = {python, script, db, "--out", out_dir};
  if (quiet) args.push_back("--quiet");
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    execvp(argv[0], argv.data());
    std::perror(("m3p: cannot run " + python).c_str());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  const int rc = WIFEXITED(status) ? WEXITSTATUS(status) : 1;
  if (rc == 0) {
    std::cout << "Report: " << out_dir << "/index.html (and " << out_dir << "/report.md)\n";
  } else if (rc != 2) {  // 2: the script printed the one line naming the database and what is wrong
    std::cerr << "m3p: the report script failed (exit code " << rc << "): " << python << ' ' << script << '\n';
  }
  return rc == 2 ? 2 : (rc == 0 ? 0 : 1);
}

int RunDbCommands(const DbOptions& o) {
  if (o.merge->parsed()) {
    for (const std::string& in : o.merge_inputs) RequireDatabase(in, "inputs");
    if (std::filesystem::exists(o.merge_out) && std::filesystem::is_directory(o.merge_out))
      throw InputError(o.merge_out, "out", "expected a database file, got a directory");
    if (!std::filesystem::exists(o.merge_out)) CheckOutputFile(o.merge_out, "out");
    store::ResultsDb::Merge(o.merge_out, o.merge_inputs);
    store::ResultsDb out(o.merge_out, false);
    std::cout << "Merged " << o.merge_inputs.size() << " database(s) into " << o.merge_out << ": " << out.CountTrials()
              << " trials\n";
    return 0;
  }
  if (o.export_->parsed() && o.ompl_log.empty() && o.traces_dir.empty())
    throw InputError("command line", "--ompl-log",
                     "expected what to export: --ompl-log FILE (OMPL's benchmark logs) or --traces DIR (task traces)");
  if (o.export_->parsed() && !o.traces_dir.empty()) {
    RequireDatabase(o.export_db, "db");
    CheckOutputDirectory(o.traces_dir, "--traces");
    store::ResultsDb db(o.export_db, false, store::ResultsDb::Open::kAsIs);
    db.CheckIntegrity();
    const auto traces = db.Traces();  // every one read (and checked) before any is written
    std::filesystem::create_directories(o.traces_dir);
    for (const auto& [key, id, json] : traces)
      WriteFileAtomically((std::filesystem::path(o.traces_dir) / TraceFileName(key, id)).string(), json, "--traces");
    std::cout << "Wrote " << traces.size() << " task trace(s) into " << o.traces_dir;
    if (traces.empty()) std::cout << " (the database holds none: run the study with --trace, or trace: true)";
    std::cout << "\n";
    return 0;
  }
  if (o.export_->parsed()) {
    RequireDatabase(o.export_db, "db");
    CheckOutputFile(o.ompl_log, "--ompl-log");
    const std::vector<std::string> files = store::ExportOmplLog(o.export_db, o.ompl_log);
    std::cout << "Wrote " << files.size() << " OMPL benchmark log(s) (one experiment each):";
    for (const std::string& f : files) std::cout << ' ' << f;
    std::cout << "\nLoad them with: ompl_benchmark_statistics " << (files.empty() ? o.ompl_log : files.front())
              << (files.size() > 1 ? " ..." : "") << " -d benchmark.db\n";
    return 0;
  }
  return MakeReport(o.report_db, o.report_out, false);
}

}  // namespace m3p::cli
