#include "study/slurm.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <regex>
#include <set>
#include <sstream>

#include "m3p/common/error.hpp"
#include "m3p/common/format.hpp"
#include "store/results_db.hpp"

namespace m3p::study {

namespace {

namespace fs = std::filesystem;

// Characters that keep a path usable unquoted in an #SBATCH line (sbatch splits those lines on
// blanks) and free of Slurm's %-patterns in --output.
bool SafeForSbatchLine(const std::string& path) {
  return std::all_of(path.begin(), path.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || std::strchr("/._-+,=@:~", c) != nullptr;
  });
}

// "#SBATCH --partition=..." and "--time=..." lines, when given.
std::string ResourceLines(const SlurmParams& p) {
  std::string s = Format("#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=%d\n", p.cpus_per_task);
  if (!p.time_limit.empty()) s += "#SBATCH --time=" + p.time_limit + "\n";
  if (!p.partition.empty()) s += "#SBATCH --partition=" + p.partition + "\n";
  return s;
}

// The study options every m3p command of the jobs repeats, so that they expand the same trials.
std::string TrialOptions(const SlurmParams& p, const std::string& threads) {
  std::string s;
  if (p.trials) s += " --trials " + std::to_string(*p.trials);
  if (p.threads_follow_cpus) s += " --threads " + threads;
  return s;
}

}  // namespace

std::string ShellQuote(const std::string& value) {
  const bool plain = !value.empty() && std::all_of(value.begin(), value.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || std::strchr("/._-+,=@:%", c) != nullptr;
  });
  if (plain) return value;
  std::string q = "'";
  for (char c : value) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

void ValidateSlurmParams(const SlurmParams& p, const SlurmLayout& layout, int trial_count) {
  if (p.shards < 1 || p.shards > trial_count)
    throw InputError("command line", "--shards",
                     Format("expected a number in [1, %d] (the study has %d trials)", trial_count, trial_count));
  if (p.cpus_per_task < 1 || p.cpus_per_task > 1024)
    throw InputError("command line", "--cpus-per-task", "expected a number in [1, 1024]");
  if (!p.time_limit.empty()) {
    static const std::regex kTime(R"(^(?:(\d{1,3})-)?(\d{1,4}):([0-5]\d):([0-5]\d)$)");
    std::smatch m;
    const bool ok = std::regex_match(p.time_limit, m, kTime) && (!m[1].matched || std::stoi(m[2]) < 24);
    if (!ok)
      throw InputError("command line", "--time",
                       "expected HH:MM:SS or D-HH:MM:SS (Slurm's time limit per job), got '" + p.time_limit + "'");
    if (std::all_of(p.time_limit.begin(), p.time_limit.end(), [](char c) { return c == '0' || c == ':' || c == '-'; }))
      throw InputError("command line", "--time", "expected a positive time limit, got '" + p.time_limit + "'");
  }
  if (!p.partition.empty()) {
    static const std::regex kPartition(R"(^[A-Za-z0-9_.\-]+(,[A-Za-z0-9_.\-]+)*$)");
    if (!std::regex_match(p.partition, kPartition))
      throw InputError("command line", "--partition",
                       "expected a Slurm partition name (or a comma-separated list), got '" + p.partition + "'");
  }
  if (!SafeForSbatchLine(layout.out_dir))
    throw InputError(layout.out_dir, "--out",
                     "expected a folder path of letters, digits and / . _ - + , = @ : ~ (it goes into #SBATCH "
                     "lines, which split on blanks and expand %)");
}

std::string SlurmArrayScript(const SlurmParams& p, const SlurmLayout& l, int trial_count) {
  const int n = p.shards;
  const int per_shard = (trial_count + n - 1) / n;
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# m3p study " << l.name << " on Slurm: array task K runs shard K of " << n << " (the trials whose index is\n"
    << "# K modulo " << n << "; " << trial_count << " trials, at most " << per_shard << " per task) into its own "
    << "database " << l.ShardDir() << "/K.db.\n"
    << "# Written by `m3p study --slurm` (profiles/SLURM.md). Re-runnable as is: a task resumes its shard\n"
    << "# (--resume skips the trials its database holds), so `sbatch --array=K " << l.ArrayScript() << "`\n"
    << "# re-runs task K alone and `sbatch " << l.ArrayScript() << "` re-runs the array.\n"
    << "#SBATCH --job-name=m3p-" << l.name << "\n"
    << "#SBATCH --array=" << SlurmIndexList([&] {
         std::vector<int> all(static_cast<std::size_t>(n));
         for (int k = 0; k < n; ++k) all[static_cast<std::size_t>(k)] = k;
         return all;
       }())
    << "\n"
    << ResourceLines(p) << "#SBATCH --output=" << l.LogDir() << "/shard-%a.job-%A.out\n"
    << "set -euo pipefail\n"
    << ": \"${SLURM_ARRAY_TASK_ID:?run this script with sbatch: it is a job array}\"\n";
  if (p.threads_follow_cpus) {
    s << "# The threads of a trial are part of its key: a shard runs with the CPUs it was planned with.\n"
      << "if [ \"${SLURM_CPUS_PER_TASK:-}\" != " << p.cpus_per_task << " ]; then\n"
      << "  echo \"m3p: the trials of this study run with " << p.cpus_per_task
      << " thread(s); submit with --cpus-per-task=" << p.cpus_per_task
      << " (got '${SLURM_CPUS_PER_TASK:-unset}')\" >&2\n"
      << "  exit 2\n"
      << "fi\n";
  } else {
    s << "# The trials keep the profile's thread counts (a thread sweep); the task has the CPUs of the largest.\n";
  }
  s << "mkdir -p " << ShellQuote(l.ShardDir()) << "\n"
    << "exec " << ShellQuote(l.m3p) << " study " << ShellQuote(l.profile) << TrialOptions(p, "\"$SLURM_CPUS_PER_TASK\"")
    << " \\\n"
    << "  --shard \"$SLURM_ARRAY_TASK_ID/" << n << "\" --db " << ShellQuote(l.ShardDir())
    << "/\"$SLURM_ARRAY_TASK_ID\".db"
    << " --out " << ShellQuote(l.out_dir) << " \\\n"
    << "  --resume --no-pictures" << (p.trace ? " --trace" : "") << "\n";
  return s.str();
}

std::string SlurmMergeScript(const SlurmParams& p, const SlurmLayout& l) {
  SlurmParams merge = p;
  merge.cpus_per_task = 1;  // merging and the report are serial
  const std::string m3p = ShellQuote(l.m3p);
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# m3p study " << l.name << " on Slurm: once every array task has succeeded, merges the " << p.shards
    << " shard databases\n"
    << "# into " << l.MergedDb() << (p.pictures ? ", stores the representative episode pictures" : "")
    << (p.report ? " and writes the report " + l.out_dir + "/report/" : "") << ".\n"
    << "# Written by `m3p study --slurm` (profiles/SLURM.md), which submits it with\n"
    << "# --dependency=afterok:<array job id>. Re-runnable as is: `sbatch " << l.MergeScript() << "`.\n"
    << "#SBATCH --job-name=m3p-" << l.name << "-merge\n"
    << ResourceLines(merge) << "#SBATCH --kill-on-invalid-dep=yes\n"
    << "#SBATCH --output=" << l.LogDir() << "/merge.job-%j.out\n"
    << "set -euo pipefail\n"
    << "cd " << ShellQuote(l.out_dir) << "\n"
    << "# Into a new file first: results.db is only ever replaced by a complete merge.\n"
    << "rm -f results.db.partial results.db.partial-wal results.db.partial-shm\n"
    << "shards=()\n"
    << "for ((k = 0; k < " << p.shards << "; k++)); do shards+=(\"shards/$k.db\"); done\n"
    << m3p << " merge results.db.partial \"${shards[@]}\"\n";
  if (p.pictures) {
    s << "# The representative episode pictures, chosen over the whole study as a run on one machine\n"
      << "# chooses them (the shards store none). Every trial is stored, so this resume runs no trial.\n"
      << m3p << " study " << ShellQuote(l.profile) << TrialOptions(p, std::to_string(p.cpus_per_task))
      << " --db results.db.partial --out " << ShellQuote(l.out_dir) << " --resume --no-report\n";
  }
  s << "rm -f results.db-wal results.db-shm\n"
    << "mv -f results.db.partial results.db\n";
  if (p.report) s << m3p << " report results.db --out report\n";
  s << "echo \"m3p: study " << l.name << " merged into " << l.MergedDb()
    << (p.report ? "; report " + l.ReportIndex() : "") << "\"\n";
  return s.str();
}

std::vector<ShardState> InspectShards(const StudyProfile& profile, const std::string& commit, const SlurmParams& p,
                                      const SlurmLayout& l) {
  const std::vector<TrialSpec> all = ExpandTrials(profile);
  const std::string hash = ProfileHash(profile.text);
  const std::string fresh_hint = "pass --fresh to discard the shard databases, or choose another --out";
  // Databases of a submission with more shards would be merged by nobody.
  std::error_code ec;
  if (fs::is_directory(l.ShardDir(), ec)) {
    for (const fs::directory_entry& e : fs::directory_iterator(l.ShardDir())) {
      const std::string file = e.path().filename().string();
      static const std::regex kShardDb(R"(^(\d+)\.db$)");
      std::smatch m;
      if (std::regex_match(file, m, kShardDb) && std::stoll(m[1]) >= p.shards)
        throw InputError(e.path().string(), "--shards",
                         Format("is a shard of a submission with more than %d shards; ", p.shards) + fresh_hint);
    }
  }
  std::vector<ShardState> states;
  for (int k = 0; k < p.shards; ++k) {
    ShardState st;
    st.index = k;
    const std::vector<TrialSpec> mine = ShardOf(all, k, p.shards);
    st.trials = static_cast<int>(mine.size());
    const std::string path = l.ShardDb(k);
    if (fs::exists(path)) {
      st.has_database = true;
      std::set<std::string> stored;
      try {
        store::ResultsDb db(path, false, store::ResultsDb::Open::kAsIs);
        const std::string shard = Format("%d/%d", k, p.shards);
        store::Statement q = db.db().Prepare("SELECT shard, profile_hash, git_commit FROM studies ORDER BY id");
        while (q.Step()) {
          if (q.Text(0) != shard)
            throw InputError(path, "--shards",
                             "holds shard " + q.Text(0) + " of another submission, not " + shard + "; " + fresh_hint);
          if (q.Text(1) != hash)
            throw InputError(
                path, "profile",
                "holds trials of another profile text (the profile changed since they ran); " + fresh_hint);
          if (q.Text(2) != commit)
            throw InputError(path, "commit",
                             "holds trials of m3p commit " + q.Text(2).substr(0, 12) + ", this m3p is " +
                                 commit.substr(0, 12) + " (rebuilt since); " + fresh_hint);
        }
        stored = db.StoredTrialKeys(hash, commit);
      } catch (const store::SqliteError& e) {
        throw InputError(path, "", std::string("expected a shard's results database: ") + e.what());
      }
      for (const TrialSpec& t : mine) st.stored += static_cast<int>(stored.count(t.key));
    }
    states.push_back(st);
  }
  return states;
}

std::string SlurmIndexList(const std::vector<int>& indices) {
  std::string s;
  for (std::size_t i = 0; i < indices.size();) {
    std::size_t j = i;
    while (j + 1 < indices.size() && indices[j + 1] == indices[j] + 1) ++j;
    std::string range = std::to_string(indices[i]);
    if (j > i) range.append("-").append(std::to_string(indices[j]));
    if (!s.empty()) s.push_back(',');
    s.append(range);
    i = j + 1;
  }
  return s;
}

std::string FindOnPath(const std::string& program) {
  if (program.find('/') != std::string::npos) return access(program.c_str(), X_OK) == 0 ? program : "";
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    if (dir.empty()) continue;
    const fs::path candidate = fs::path(dir) / program;
    std::error_code ec;
    if (fs::is_regular_file(candidate, ec) && access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  return "";
}

CommandOutput RunProgram(const std::vector<std::string>& args) {
  CommandOutput r;
  const std::string program = FindOnPath(args.at(0));
  if (program.empty()) {
    r.err = args[0] + ": not found on PATH";
    return r;
  }
  int out[2], err[2];
  if (pipe2(out, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
  if (pipe2(err, O_CLOEXEC) != 0) {
    close(out[0]);
    close(out[1]);
    throw std::runtime_error("pipe failed");
  }
  std::vector<std::string> copy = args;
  std::vector<char*> argv;
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("fork failed: ") + std::strerror(errno));
  if (pid == 0) {
    dup2(out[1], STDOUT_FILENO);
    dup2(err[1], STDERR_FILENO);
    execv(program.c_str(), argv.data());
    _exit(127);
  }
  close(out[1]);
  close(err[1]);
  // Both pipes at once, so that a chatty stderr cannot block the child.
  pollfd fds[2] = {{out[0], POLLIN, 0}, {err[0], POLLIN, 0}};
  std::string* bufs[2] = {&r.out, &r.err};
  int open_fds = 2;
  while (open_fds > 0) {
    if (poll(fds, 2, -1) < 0) {
      if (errno == EINTR) continue;
      break;
    }
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      char chunk[4096];
      const ssize_t n = read(fds[i].fd, chunk, sizeof chunk);
      if (n > 0) {
        bufs[i]->append(chunk, static_cast<std::size_t>(n));
      } else if (n == 0 || errno != EINTR) {
        close(fds[i].fd);
        fds[i].fd = -1;
        --open_fds;
      }
    }
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string ParseSbatchJobId(const std::string& text) {
  std::string first = text.substr(0, text.find_first_of(";\n"));
  while (!first.empty() && std::isspace(static_cast<unsigned char>(first.back()))) first.pop_back();
  const bool digits = !first.empty() && std::all_of(first.begin(), first.end(),
                                                    [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
  return digits ? first : "";
}

}  // namespace m3p::study
