// `m3p study [PROFILE]` and `m3p studies`: seeded trials of every planner of a profile into a
// results database, then the summary table and the report. With --slurm, the study is submitted
// to a Slurm cluster instead: a job array over its shards and a dependent merge job
// (bench/study/slurm.hpp, profiles/SLURM.md).

#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "m3p/common/error.hpp"
#include "m3p/common/format.hpp"
#include "m3p/common/output_file.hpp"
#include "store/results_db.hpp"
#include "study/machine.hpp"
#include "study/profile.hpp"
#include "study/runner.hpp"
#include "study/slurm.hpp"

namespace m3p::cli {

struct StudyOptions {
  CLI::App* study = nullptr;
  CLI::App* studies = nullptr;
  std::string profile = "paper";
  int trials = 0;
  int jobs = 0;  // 0: from the cores and the threads per trial
  int threads = 0;
  std::string db;
  std::string out;
  std::string shard;
  bool resume = false;
  bool fresh = false;
  bool no_report = false;
  bool no_pictures = false;
  bool trace = false;
  bool quiet = false;
  int trial_memory_mb = 0;  // 0: the profile's limits.trial_memory_mb
  // Slurm (the "Slurm" option group)
  bool slurm = false;
  int shards = 0;
  std::string partition;
  std::string time_limit;
  int cpus_per_task = 0;
  bool dry_run = false;
};

std::shared_ptr<StudyOptions> AddStudyCommands(CLI::App* app) {
  auto o = std::make_shared<StudyOptions>();
  CLI::App* s = app->add_subcommand("study",
                                    "Run a study: seeded trials of every planner, into a results database, "
                                    "with statistics and a report");
  o->study = s;
  s->add_option("profile", o->profile, "A built-in study (m3p studies lists them) or a profile YAML file")
      ->capture_default_str();
  s->add_option("--trials", o->trials, "Seeds per setting (replaces the profile's seeds with 1..N)");
  s->add_option("--jobs", o->jobs,
                "Trials at once (separate processes; default: the cores / threads per trial); timings are "
                "trustworthy with 1");
  s->add_option("--threads", o->threads, "Threads inside each trial (replaces the profile's threads)");
  s->add_option("--out", o->out, "Output folder (default studies/<name>): results.db and report/");
  s->add_option("--db", o->db, "Results database (default <out>/results.db)");
  s->add_option("--shard", o->shard, "Run only shard I of N (I/N, 0-based): trials whose index is I modulo N");
  s->add_flag("--resume", o->resume, "Continue a study: skip the trials stored for the same profile and commit");
  s->add_flag("--fresh", o->fresh, "Replace an existing database");
  s->add_flag("--no-report", o->no_report, "Do not write the report at the end");
  s->add_flag("--no-pictures", o->no_pictures, "Do not store representative episode pictures");
  s->add_flag("--trace", o->trace,
              "Store every trial's task trace (Chrome trace-event JSON; m3p export --traces writes them out) and its "
              "phases' work, span and parallelism, which the report's parallelism section reads (as the profile's "
              "trace: true)");
  s->add_flag("--quiet", o->quiet, "Print only errors and the report's location");
  s->add_option("--trial-memory-mb", o->trial_memory_mb,
                "Memory limit per trial, MiB of address space (replaces the profile's limits.trial_memory_mb); a "
                "trial past it is a `memory` row");
  CLI::Option_group* slurm = s->add_option_group(
      "Slurm",
      "Submit the study to a Slurm cluster: a job array over its shards, then a merge job (profiles/SLURM.md)");
  slurm->add_flag("--slurm", o->slurm,
                  "Write the sbatch scripts into the output folder and submit them (a re-submission resumes)");
  slurm->add_option("--shards", o->shards, "Array tasks, one shard each (default: the trial count, at most 100)");
  slurm->add_option("--partition", o->partition, "Slurm partition (default: the cluster's default)");
  slurm->add_option("--time", o->time_limit, "Time limit per job, HH:MM:SS or D-HH:MM:SS (default: the partition's)");
  slurm->add_option("--cpus-per-task", o->cpus_per_task,
                    "CPUs per array task = threads per trial (default: --threads, else the profile's)");
  slurm->add_flag("--dry-run", o->dry_run, "Print the scripts and the sbatch commands; write and submit nothing");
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

namespace fs = std::filesystem;

// A Slurm command failed (the controller is unreachable, sbatch refused a job): exit code 1.
class SlurmCommandError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// sbatch's message, one line (its stderr, else its stdout).
std::string OneLine(const study::CommandOutput& r) {
  std::string text = r.err.empty() ? r.out : r.err;
  std::string line;
  std::stringstream ss(text);
  for (std::string part; std::getline(ss, part);)
    if (!part.empty()) line += (line.empty() ? "" : "; ") + part;
  return line.empty() ? Format("exit code %d", r.exit_code) : line;
}

// Submits `script` with sbatch --parsable and the extra options; returns the job id.
std::string Sbatch(const std::vector<std::string>& options, const std::string& script) {
  std::vector<std::string> argv = {"sbatch", "--parsable"};
  argv.insert(argv.end(), options.begin(), options.end());
  argv.push_back(script);
  const study::CommandOutput r = study::RunProgram(argv);
  const std::string id = study::ParseSbatchJobId(r.out);
  if (r.exit_code != 0 || id.empty()) throw SlurmCommandError("sbatch refused " + script + ": " + OneLine(r));
  return id;
}

// Jobs of this study (its array or merge script) that are still queued or running, as squeue
// names them ("12_[1-3]", "13").
std::vector<std::string> ActiveJobs(const study::SlurmLayout& layout) {
  const study::CommandOutput r =
      study::RunProgram({"squeue", "--noheader", "--user=" + std::to_string(getuid()), "--format=%i|%o"});
  if (r.exit_code != 0) throw SlurmCommandError("squeue failed: " + OneLine(r));
  std::vector<std::string> ids;
  std::stringstream ss(r.out);
  for (std::string line; std::getline(ss, line);) {
    const std::size_t bar = line.find('|');
    if (bar == std::string::npos) continue;
    const std::string command = line.substr(bar + 1);
    if (command == layout.ArrayScript() || command == layout.MergeScript()) ids.push_back(line.substr(0, bar));
  }
  return ids;
}

void WriteScript(const std::string& path, const std::string& text) {
  WriteFileAtomically(path, text, "--slurm");
  chmod(path.c_str(), 0755);
}

// The command that continues a stopped study: what chose its trials (profile, --trials, --threads,
// --shard), where it writes (--out, --db), and --resume.
std::string ResumeCommand(const StudyOptions& o, const std::string& db) {
  std::string c = "m3p study " + o.profile;
  if (o.trials > 0) c += " --trials " + std::to_string(o.trials);
  if (o.threads > 0) c += " --threads " + std::to_string(o.threads);
  if (!o.shard.empty()) c += " --shard " + o.shard;
  if (o.trial_memory_mb > 0) c += " --trial-memory-mb " + std::to_string(o.trial_memory_mb);
  if (o.trace) c += " --trace";
  if (!o.out.empty()) c += " --out " + o.out;
  return c + " --db " + db + " --resume";
}

// How many trials of this profile and commit the database holds (-1 when it cannot be read).
int StoredTrials(const std::string& db, const study::StudyProfile& profile) {
  try {
    store::ResultsDb r(db, false, store::ResultsDb::Open::kAsIs);
    return static_cast<int>(r.StoredTrialKeys(study::ProfileHash(profile.text), study::BuildGitState().commit).size());
  } catch (const std::exception&) {
    return -1;
  }
}

void RemoveDatabase(const std::string& path) {
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(path + suffix);
}

// `m3p study PROFILE --slurm`: checks everything, writes the two scripts and submits them.
int SubmitToSlurm(const StudyOptions& o, study::StudyProfile profile) {
  if (!o.shard.empty())
    throw InputError("command line", "--shard", "with --slurm the job array gives every task its shard (see --shards)");
  if (!o.db.empty())
    throw InputError("command line", "--db",
                     "with --slurm the shards go to OUT/shards/K.db and the merged database is OUT/results.db "
                     "(choose OUT with --out)");
  if (o.study->count("--jobs") > 0 && o.jobs != 1)
    throw InputError("command line", "--jobs", "with --slurm every array task runs one trial at a time (use --shards)");

  // Threads per trial are the task's CPUs, unless the profile sweeps them and --threads is not given.
  study::SlurmParams sp;
  const bool threads_given = o.threads > 0;
  const bool cpus_given = o.study->count("--cpus-per-task") > 0;
  if (threads_given && cpus_given && o.threads != o.cpus_per_task)
    throw InputError("command line", "--threads",
                     "with --slurm every trial runs with its task's CPUs: give --cpus-per-task or --threads, not "
                     "two different values");
  sp.threads_follow_cpus = threads_given || profile.threads.size() == 1;
  const int largest = *std::max_element(profile.threads.begin(), profile.threads.end());
  sp.cpus_per_task = cpus_given ? o.cpus_per_task : threads_given ? o.threads : largest;
  if (!sp.threads_follow_cpus && cpus_given && o.cpus_per_task < largest)
    throw InputError("command line", "--cpus-per-task",
                     Format("expected at least %d: the profile runs trials with up to %d threads", largest, largest));
  if (sp.threads_follow_cpus) profile.threads = {sp.cpus_per_task};
  if (o.trials > 0) sp.trials = o.trials;
  sp.partition = o.partition;
  sp.time_limit = o.time_limit;
  sp.pictures = !o.no_pictures && profile.pictures;
  sp.report = !o.no_report;
  sp.trace = o.trace;

  // The profile is checked as `m3p study` checks it: every scenario loads.
  study::LoadStudyScenarios(profile);
  const int trial_count = static_cast<int>(study::ExpandTrials(profile).size());
  sp.shards = o.study->count("--shards") > 0 ? o.shards : std::min(trial_count, 100);

  study::SlurmLayout layout;
  layout.m3p = fs::read_symlink("/proc/self/exe").string();
  bool builtin = false;
  for (const std::string& n : study::BuiltinStudyNames()) builtin = builtin || n == o.profile;
  layout.profile = builtin ? o.profile : fs::absolute(o.profile).lexically_normal().string();
  std::string out = fs::absolute(o.out.empty() ? "studies/" + profile.name : o.out).lexically_normal().string();
  while (out.size() > 1 && out.back() == '/') out.pop_back();
  layout.out_dir = out;
  layout.name = profile.name;
  study::ValidateSlurmParams(sp, layout, trial_count);
  if (fs::exists(layout.out_dir) && !fs::is_directory(layout.out_dir))
    throw InputError(layout.out_dir, "--out", "expected a directory, got a file");
  if (!o.dry_run)
    for (const char* program : {"sbatch", "squeue"})
      if (study::FindOnPath(program).empty())
        throw InputError(program, "",
                         "not found on PATH: --slurm submits with Slurm's sbatch and squeue (Debian package "
                         "slurm-client); --dry-run shows the scripts without them");
  if (!o.fresh && fs::exists(layout.MergedDb()) && !fs::exists(layout.ArrayScript()))
    throw InputError(layout.MergedDb(), "--out",
                     "holds a study that was not submitted with --slurm: pass --fresh to replace it, or choose "
                     "another --out");

  // What the shard databases already hold: a re-submission runs only the shards left unfinished.
  std::vector<study::ShardState> shards;
  if (o.fresh) {
    for (int k = 0; k < sp.shards; ++k) shards.push_back({k, 0, 0, false});
  } else {
    shards = study::InspectShards(profile, study::BuildGitState().commit, sp, layout);
  }
  std::vector<int> pending, complete;
  for (const study::ShardState& st : shards) (!o.fresh && st.Complete() ? complete : pending).push_back(st.index);

  const std::string array_script = study::SlurmArrayScript(sp, layout, trial_count);
  const std::string merge_script = study::SlurmMergeScript(sp, layout);
  const std::vector<std::string> array_options = {"--array=" + study::SlurmIndexList(pending)};
  const std::string cpu_text = Format("%d CPU%s per task", sp.cpus_per_task, sp.cpus_per_task == 1 ? "" : "s");
  const std::string plan =
      Format("m3p study %s --slurm: %d trials in %d shard(s) (at most %d per task), ", profile.name.c_str(),
             trial_count, sp.shards, (trial_count + sp.shards - 1) / sp.shards) +
      cpu_text + (sp.time_limit.empty() ? ", the partition's time limit" : ", time limit " + sp.time_limit) +
      (sp.partition.empty() ? ", the default partition" : ", partition " + sp.partition) + "\n";
  const std::string progress =
      complete.empty() ? ""
                       : Format("Shards complete (kept): %s; to run: %s\n", study::SlurmIndexList(complete).c_str(),
                                pending.empty() ? "none" : study::SlurmIndexList(pending).c_str());

  if (o.dry_run) {
    std::cout << plan << progress << "--dry-run: nothing written, nothing submitted.\n\n"
              << "# " << layout.ArrayScript() << "\n"
              << array_script << "\n# " << layout.MergeScript() << "\n"
              << merge_script << "\n# The submission:\n";
    if (!pending.empty())
      std::cout << "sbatch --parsable " << array_options[0] << ' ' << layout.ArrayScript() << "\n"
                << "sbatch --parsable --dependency=afterok:<array job id> " << layout.MergeScript() << "\n";
    else
      std::cout << "sbatch --parsable " << layout.MergeScript() << "\n";
    return 0;
  }

  // A shard must never run twice at once (two writers of one database).
  const std::vector<std::string> active = ActiveJobs(layout);
  if (!active.empty()) {
    std::string list;
    for (const std::string& id : active) list += (list.empty() ? "" : " ") + id;
    throw InputError(layout.out_dir, "--out",
                     "jobs of this study are still queued or running (" + list +
                         "): wait for them, or cancel them with scancel, before submitting it again");
  }

  fs::create_directories(layout.LogDir());
  fs::create_directories(layout.ShardDir());
  WriteScript(layout.ArrayScript(), array_script);
  WriteScript(layout.MergeScript(), merge_script);

  // Slurm's own check of the first job (partition, time limit, CPUs) before anything is submitted.
  {
    std::vector<std::string> argv = {"sbatch", "--test-only"};
    if (!pending.empty()) argv.push_back(array_options[0]);
    argv.push_back(pending.empty() ? layout.MergeScript() : layout.ArrayScript());
    const study::CommandOutput r = study::RunProgram(argv);
    if (r.exit_code != 0) throw InputError("sbatch --test-only", "", "Slurm refused the job: " + OneLine(r));
  }
  if (o.fresh) {
    // Every shard database, also those of an earlier submission with more shards.
    static const std::regex kShardDb(R"(^\d+\.db$)");
    std::vector<std::string> old;
    for (const fs::directory_entry& e : fs::directory_iterator(layout.ShardDir()))
      if (std::regex_match(e.path().filename().string(), kShardDb)) old.push_back(e.path().string());
    for (const std::string& db : old) RemoveDatabase(db);
    RemoveDatabase(layout.MergedDb());
  }

  std::string array_id, merge_id;
  if (!pending.empty()) array_id = Sbatch(array_options, layout.ArrayScript());
  try {
    merge_id = Sbatch(
        array_id.empty() ? std::vector<std::string>{} : std::vector<std::string>{"--dependency=afterok:" + array_id},
        layout.MergeScript());
  } catch (const SlurmCommandError& e) {
    std::cerr << "m3p: submitted array job " << array_id << ", but not the merge job: " << e.what()
              << "\nm3p: submit it with: sbatch --dependency=afterok:" << array_id << ' ' << layout.MergeScript()
              << '\n';
    return 1;
  }
  {
    std::ofstream log(layout.ScriptDir() + "/submissions.log", std::ios::app);
    log << store::UtcNow() << " array_job=" << (array_id.empty() ? "-" : array_id)
        << " tasks=" << (pending.empty() ? "-" : study::SlurmIndexList(pending)) << " merge_job=" << merge_id
        << " command=" << g_command_line << '\n';
  }

  if (!o.quiet) {
    std::cout << plan << progress << "Scripts: " << layout.ArrayScript() << ", " << layout.MergeScript() << " (logs in "
              << layout.LogDir() << "/)\n";
  }
  if (!array_id.empty())
    std::cout << "Submitted array job " << array_id << " (tasks " << study::SlurmIndexList(pending)
              << ") and merge job " << merge_id << " (runs once every task of " << array_id << " has succeeded)\n";
  else
    std::cout << "Every shard is complete: submitted merge job " << merge_id << '\n';
  std::cout << "When job " << merge_id << " has finished: " << layout.MergedDb()
            << (sp.report ? ", report " + layout.ReportIndex() : std::string()) << '\n';
  if (!o.quiet)
    std::cout << "Follow them with: squeue -j " << (array_id.empty() ? "" : array_id + ",") << merge_id
              << ". Should a task fail, run this command again (finished shards are kept), or re-run task K "
                 "alone: sbatch --array=K "
              << layout.ArrayScript() << '\n';
  return 0;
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
  if (!o.slurm) {
    for (const char* opt : {"--shards", "--partition", "--time", "--cpus-per-task", "--dry-run"})
      if (o.study->count(opt) > 0) throw InputError("command line", opt, "only with --slurm");
  } else if (o.study->count("--trial-memory-mb") > 0) {
    throw InputError("command line", "--trial-memory-mb",
                     "with --slurm set the profile's limits.trial_memory_mb (the array tasks run the profile)");
  }
  if (o.study->count("--trial-memory-mb") > 0 && (o.trial_memory_mb < 1 || o.trial_memory_mb > (1 << 24)))
    throw InputError("command line", "--trial-memory-mb", "expected a number of MiB in [1, 16777216]");
  if (o.study->count("--jobs") > 0 && (o.jobs < 1 || o.jobs > kMaxThreads))
    throw InputError("command line", "--jobs", "expected a number in [1, " + std::to_string(kMaxThreads) + "]");
  if (o.threads < 0 || o.threads > kMaxThreads)
    throw InputError("command line", "--threads",
                     "expected a number in [1, " + std::to_string(kMaxThreads) + "] (0: the profile's)");
  if (o.trials < 0 || o.trials > 10000000) throw InputError("command line", "--trials", "expected a number >= 1");
  if (o.resume && o.fresh) throw InputError("command line", "--fresh", "give either --resume or --fresh");
  std::optional<std::pair<int, int>> shard;
  if (!o.shard.empty()) shard = ParseShard(o.shard);

  // Everything is checked before any trial runs: the profile (planners, parameters, scenarios) and
  // the outputs.
  study::StudyProfile profile = study::LoadStudyProfile(o.profile);
  if (o.trials > 0) study::SetTrialCount(&profile, o.trials);
  if (o.slurm) {
    try {
      return SubmitToSlurm(o, profile);
    } catch (const SlurmCommandError& e) {
      std::cerr << "m3p: " << e.what() << '\n';
      return 1;
    }
  }
  const std::string out_dir = o.out.empty() ? "studies/" + profile.name : o.out;
  const std::string db = o.db.empty() ? out_dir + "/results.db" : o.db;
  if (std::filesystem::exists(out_dir) && !std::filesystem::is_directory(out_dir))
    throw InputError(out_dir, "--out", "expected a directory, got a file");
  // The default folder's parent, studies/, is m3p's own: made on first use (a fresh clone has none).
  // A given --out must be in an existing directory, so that a typo does not grow a tree.
  if (o.out.empty() && !std::filesystem::exists("studies")) std::filesystem::create_directory("studies");
  CheckOutputDirectory(out_dir, "--out");
  // A study is resumed only into a results database that is whole: one that is not one, or is
  // damaged, is refused (exit 2, naming what is wrong) before anything is written, and left as it is.
  // An empty one (a file SQLite made and nothing was written to: a study stopped as it started)
  // holds nothing, and the study starts in it.
  if (o.resume && std::filesystem::is_regular_file(db) && std::filesystem::file_size(db) > 0) {
    bool empty = false;
    {
      store::Database plain(db, false);
      store::Statement st = plain.Prepare("SELECT count(*) FROM sqlite_master");
      empty = st.Step() && st.Int(0) == 0;
    }
    if (!empty) {
      store::ResultsDb existing(db, false, store::ResultsDb::Open::kAsIs);
      existing.CheckIntegrity();
      existing.CheckReferences();
    }
  }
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
  // Trials at once: as many as the cores hold at the threads each trial runs, unless told; told more, a
  // warning (the records keep jobs, threads and concurrent_max, and the report flags shared timings).
  int per_trial = o.threads;
  if (per_trial <= 0)
    for (int t : profile.threads) per_trial = std::max(per_trial, t);
  per_trial = std::max(1, per_trial);
  const int cores = std::max(1, study::DescribeMachine().cores);
  ro.jobs = o.jobs > 0 ? o.jobs : std::max(1, cores / per_trial);
  if (ro.jobs * per_trial > cores && !o.quiet)
    std::cerr << "m3p: warning: --jobs " << ro.jobs << " x " << per_trial << " threads per trial oversubscribes the "
              << cores << " cores: timings will be shared-machine timings\n";
  if (o.threads > 0) ro.threads = o.threads;
  ro.resume = o.resume;
  ro.shard = shard;
  ro.pictures = !o.no_pictures;
  ro.trace = o.trace;
  ro.progress_tty = isatty(STDOUT_FILENO) != 0;
  ro.quiet = o.quiet;
  ro.command_line = g_command_line;
  if (o.trial_memory_mb > 0) ro.trial_memory_mb = o.trial_memory_mb;
  study::RunSummary summary;
  try {
    summary = study::RunStudy(profile, scenarios, ro, std::cout);
  } catch (const store::SqliteError& e) {
    if (e.code() != SQLITE_FULL) throw;
    summary.disk_full = true;  // before any trial (the study's or a configuration's row)
    summary.disk_error = e.message();
  }
  if (summary.disk_full) {
    // Exit code 2: the machine's problem, which the user fixes; the trials committed are intact.
    const int stored = StoredTrials(db, profile);
    std::cerr << "m3p: disk full (SQLite: " << summary.disk_error << "): " << summary.run
              << " trial(s) of this run saved in " << db
              << (stored >= 0 ? Format(", %d of the study's stored in all", stored) : std::string())
              << (summary.lost_in_flight > 0 ? Format(", %d in flight lost", summary.lost_in_flight) : std::string())
              << "; free space and continue with: " << ResumeCommand(o, db) << '\n';
    return 2;
  }
  if (summary.interrupted) {
    const char* name = summary.signal == SIGINT ? "SIGINT" : summary.signal == SIGTERM ? "SIGTERM" : "a signal";
    std::cerr << "m3p: interrupted by " << name << ": " << summary.run << " trial(s) of this run saved in " << db;
    if (summary.interrupted_rows > 0)
      std::cerr << ", " << summary.interrupted_rows << " in flight stored as interrupted (--resume re-runs them)";
    std::cerr << "; continue with: " << ResumeCommand(o, db) << '\n';
    return 128 + summary.signal;
  }
  const study::GitState git = study::BuildGitState();
  if (!o.quiet) {
    std::cout << "\nSummary (" << (shard ? "this shard's database" : "every trial stored for this profile and commit")
              << "; success = localized to the true pose"
              << " [recover] / reached the goal after a correct recovery [full]; "
              << "steps of the recovery, correct trials only):\n"
              << study::SummaryTable(db, study::ProfileHash(profile.text), git.commit);
    if (summary.failed > 0)
      std::cout << summary.failed << " trial(s) failed (crash, error, timeout or memory): they are rows with their reason.\n";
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
