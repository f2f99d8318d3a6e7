#include "study/runner.hpp"

#include <alloca.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <new>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>

#include "m3p/common/error.hpp"
#include "m3p/common/format.hpp"
#include "m3p/common/trace.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/render/episode_renderer.hpp"
#include "m3p/sim/params.hpp"
#include "store/results_db.hpp"
#include "study/machine.hpp"
#include "study/trace_profile.hpp"

namespace m3p::study {

namespace {

using Clock = std::chrono::steady_clock;
using Json = nlohmann::json;

volatile sig_atomic_t g_interrupted = 0;  // the signal that stopped the study, 0 while none did
void OnInterrupt(int sig) { g_interrupted = sig; }

// A child's exit code when the trial ran out of memory (std::bad_alloc under its memory limit): the
// exit code alone says so, since nothing may allocate any more.
constexpr int kExitOutOfMemory = 4;

// std::terminate in a trial (an exception through a noexcept frame, or out of a worker thread):
// out of memory when the exception is std::bad_alloc, otherwise abort() as by default.
[[noreturn]] void OnTerminateInTrial() {
  if (const std::exception_ptr e = std::current_exception()) {
    try {
      std::rethrow_exception(e);
    } catch (const std::bad_alloc&) {
      _exit(kExitOutOfMemory);
    } catch (...) {
    }
  }
  std::abort();
}

std::string SignalName(int sig) {
  const char* d = strsignal(sig);
  return Format("signal %d (%s)", sig, d ? d : "?");
}

std::string Env(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}

bool WriteAll(int fd, const std::string& s) {
  std::size_t off = 0;
  while (off < s.size()) {
    const ssize_t n = write(fd, s.data() + off, s.size() - off);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    off += static_cast<std::size_t>(n);
  }
  return true;
}

std::string FormatDuration(double s) {
  if (!std::isfinite(s) || s < 0) return "--:--";
  const long t = std::lround(s);
  return t >= 3600 ? Format("%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60) : Format("%ld:%02ld", t / 60, t % 60);
}

// A child process running one trial (or rendering one), as the parent sees it.
struct Child {
  pid_t pid = -1;
  int out_fd = -1;  // the child's result (JSON)
  int err_fd = -1;  // the child's stderr (kept for the error column)
  std::string out, err;
  Clock::time_point start;
  std::string started_at;
  int concurrent_max = 1;
  TrialSpec trial;
};

// Grows the calling thread's stack by `bytes` now (touching its pages from the top down), so that a
// trial under an address-space limit never needs the kernel to grow its stack later: past the limit
// it then fails in an allocation (std::bad_alloc: a `memory` row), not with SIGSEGV in whatever
// function first went deeper than the stack had been (the prefilter's EKF update at six_corridor).
[[gnu::noinline]] void PregrowStack(std::size_t bytes) {
  volatile char* p = static_cast<volatile char*>(alloca(bytes));
  for (std::size_t i = bytes; i >= 4096; i -= 4096) p[i - 1] = 0;
  p[0] = 0;
}
constexpr std::size_t kPregrownStackBytes = std::size_t{4} << 20;  // of the 8 MiB a main thread may use

// Forks a child that runs `work` (returning the payload to send) and exits. The child dies with the
// parent (PR_SET_PDEATHSIG), so a killed study leaves no orphans. With `memory_mb`, the child's
// address space is limited to it (RLIMIT_AS), its stack grown by 4 MiB first (PregrowStack): an
// allocation past it throws std::bad_alloc, and the child exits with kExitOutOfMemory.
template <typename Work>
Child Spawn(const TrialSpec& trial, Work&& work, std::optional<int> memory_mb = std::nullopt) {
  int out[2], err[2];
  if (pipe2(out, O_CLOEXEC) != 0 || pipe2(err, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("fork failed: ") + std::strerror(errno));
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    // The parent's handlers are not the child's: a Ctrl-C (the terminal signals the whole process
    // group) or a SIGTERM ends a trial at once, and the parent stores it as interrupted.
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    if (memory_mb) {
      PregrowStack(kPregrownStackBytes);
      const rlim_t bytes = static_cast<rlim_t>(*memory_mb) << 20;
      const rlimit limit{bytes, bytes};
      setrlimit(RLIMIT_AS, &limit);
      std::set_terminate(OnTerminateInTrial);
    }
    close(out[0]);
    close(err[0]);
    dup2(err[1], STDERR_FILENO);
    const int devnull = open("/dev/null", O_WRONLY);
    if (devnull >= 0) dup2(devnull, STDOUT_FILENO);
    std::string payload;
    int code = 0;
    try {
      payload = work();
    } catch (const std::bad_alloc&) {
      _exit(kExitOutOfMemory);
    } catch (const InputError& e) {
      payload = Json{{"status", "error"}, {"error", std::string("bad input: ") + e.what()}}.dump();
      code = 3;
    } catch (const std::exception& e) {
      payload = Json{{"status", "error"}, {"error", e.what()}}.dump();
      code = 3;
    }
    WriteAll(out[1], payload);
    _exit(code);
  }
  close(out[1]);
  close(err[1]);
  Child c;
  c.pid = pid;
  c.out_fd = out[0];
  c.err_fd = err[0];
  c.start = Clock::now();
  c.started_at = store::UtcNow();
  c.trial = trial;
  return c;
}

// Reads what is available on fd into *buf; returns false at EOF.
bool Drain(int fd, std::string* buf) {
  char chunk[65536];
  for (;;) {
    const ssize_t n = read(fd, chunk, sizeof chunk);
    if (n > 0) {
      buf->append(chunk, static_cast<std::size_t>(n));
      continue;
    }
    if (n == 0) return false;
    if (errno == EINTR) continue;
    return errno == EAGAIN || errno == EWOULDBLOCK;
  }
}

struct Finished {
  Child child;
  int status = 0;  // from wait4
  rusage usage{};
  bool timed_out = false;
  double wall_s = 0.0;
};

// Collects the children that finished, and kills (and collects) those that outlived `timeout_s`.
// Blocks in poll() for at most `max_wait_ms`, and never past the first child's deadline.
std::vector<Finished> Collect(std::vector<Child>* running, double timeout_s, int max_wait_ms) {
  std::vector<pollfd> fds;
  for (Child& c : *running) {
    if (c.out_fd >= 0) fds.push_back({c.out_fd, POLLIN, 0});
    if (c.err_fd >= 0) fds.push_back({c.err_fd, POLLIN, 0});
  }
  // Wake up no later than the first deadline, so a timeout is enforced to the millisecond.
  int wait_ms = max_wait_ms;
  for (const Child& c : *running) {
    const double left_s = timeout_s - std::chrono::duration<double>(Clock::now() - c.start).count();
    wait_ms = std::min(wait_ms, std::max(0, static_cast<int>(std::ceil(left_s * 1e3))));
  }
  if (!fds.empty()) poll(fds.data(), fds.size(), wait_ms);
  std::vector<Finished> done;
  for (std::size_t i = 0; i < running->size();) {
    Child& c = (*running)[i];
    if (c.out_fd >= 0) {
      fcntl(c.out_fd, F_SETFL, O_NONBLOCK);
      if (!Drain(c.out_fd, &c.out)) {
        close(c.out_fd);
        c.out_fd = -1;
      }
    }
    if (c.err_fd >= 0) {
      fcntl(c.err_fd, F_SETFL, O_NONBLOCK);
      if (!Drain(c.err_fd, &c.err)) {
        close(c.err_fd);
        c.err_fd = -1;
      }
      if (c.err.size() > 8192) c.err.erase(0, c.err.size() - 8192);
    }
    // Done when both pipes reached EOF (the child exited); killed when it outlived the timeout.
    const double age = std::chrono::duration<double>(Clock::now() - c.start).count();
    const bool eof = c.out_fd < 0 && c.err_fd < 0;
    const bool timed_out = !eof && age > timeout_s;
    if (!eof && !timed_out) {
      ++i;
      continue;
    }
    if (timed_out) {
      kill(c.pid, SIGKILL);
      for (int* fd : {&c.out_fd, &c.err_fd})
        if (*fd >= 0) close(*fd), *fd = -1;
    }
    Finished f;
    f.child = c;
    wait4(c.pid, &f.status, 0, &f.usage);
    f.timed_out = timed_out;
    f.wall_s = age;
    done.push_back(std::move(f));
    running->erase(running->begin() + static_cast<std::ptrdiff_t>(i));
  }
  return done;
}

std::string LastLines(const std::string& text, std::size_t max_chars = 600) {
  std::string t = text;
  while (!t.empty() && (t.back() == '\n' || t.back() == ' ')) t.pop_back();
  if (t.size() > max_chars) t = "..." + t.substr(t.size() - max_chars);
  return t;
}

// The database row of a finished trial.
store::TrialResult ToResult(const StudyProfile& profile, const Finished& f, int jobs, std::int64_t config_id,
                            const std::string& host, std::optional<int> memory_mb) {
  const TrialSpec& t = f.child.trial;
  store::TrialResult r;
  r.key = t.key;
  r.trial_index = t.index;
  r.scenario = profile.scenarios[t.scenario].name;
  r.mission = MissionKindName(t.mission);
  r.kidnap = t.kidnap.Label();
  r.planner = profile.planners[t.planner].name;
  r.configuration_id = config_id;
  r.seed = t.seed;
  r.threads = t.threads;
  r.wall_s = f.wall_s;
  r.peak_rss_kb = f.usage.ru_maxrss;
  r.cpu_user_s = static_cast<double>(f.usage.ru_utime.tv_sec) + 1e-6 * static_cast<double>(f.usage.ru_utime.tv_usec);
  r.cpu_sys_s = static_cast<double>(f.usage.ru_stime.tv_sec) + 1e-6 * static_cast<double>(f.usage.ru_stime.tv_usec);
  r.host = host;
  r.jobs = jobs;
  r.concurrent_max = f.child.concurrent_max;
  r.started_at = f.child.started_at;
  r.finished_at = store::UtcNow();
  r.slurm_job_id = Env("SLURM_ARRAY_JOB_ID").empty() ? Env("SLURM_JOB_ID") : Env("SLURM_ARRAY_JOB_ID");
  r.slurm_array_task_id = Env("SLURM_ARRAY_TASK_ID");
  const std::string stderr_tail = LastLines(f.child.err);
  if (f.timed_out) {
    r.status = "timeout";
    r.error = Format("killed after the trial timeout of %g s", profile.limits.trial_timeout_s);
    return r;
  }
  if (memory_mb && WIFEXITED(f.status) && WEXITSTATUS(f.status) == kExitOutOfMemory) {
    r.status = "memory";
    r.error = Format("out of memory: an allocation failed under the trial memory limit of %d MiB (address space, "
                     "RLIMIT_AS)",
                     *memory_mb);
    return r;
  }
  // Under a memory limit, a failed allocation in C code (or a stack that cannot grow) is a signal.
  const std::string limit_note =
      memory_mb ? Format(" (under the trial memory limit of %d MiB: it may have run out of memory)", *memory_mb) : "";
  if (WIFSIGNALED(f.status)) {
    r.status = "crash";
    r.error = SignalName(WTERMSIG(f.status)) + limit_note + (stderr_tail.empty() ? "" : ": " + stderr_tail);
    return r;
  }
  Json payload;
  try {
    payload = Json::parse(f.child.out);
  } catch (const std::exception&) {
    r.status = "crash";
    r.error = Format("exit code %d without a result", WIFEXITED(f.status) ? WEXITSTATUS(f.status) : -1) +
              limit_note + (stderr_tail.empty() ? "" : ": " + stderr_tail);
    return r;
  }
  if (payload.value("status", "") != "ok") {
    r.status = "error";
    r.error = payload.value("error", "unknown error");
    return r;
  }
  const Json& k = payload["kidnap"];
  r.kidnap_x = k[0].get<double>();
  r.kidnap_y = k[1].get<double>();
  r.kidnap_theta = k[2].get<double>();
  r.record_json = payload["record"].dump();
  if (payload.contains("trace")) {
    r.trace_json = payload["trace"].get<std::string>();
    r.trace_events = payload.value("trace_events", 0);
    for (const Json& p : payload.value("phases", Json::array())) {
      store::TrialPhase ph;
      ph.name = p.at("name").get<std::string>();
      ph.instances = p.at("instances").get<int>();
      ph.tasks = p.at("tasks").get<int>();
      ph.work_s = p.at("work_s").get<double>();
      ph.span_s = p.at("span_s").get<double>();
      ph.wall_s = p.at("wall_s").get<double>();
      r.phases.push_back(ph);
    }
  }
  return r;
}

std::string DescribeOutcome(const store::TrialResult& r) {
  if (r.status != "ok") return r.status + ": " + r.error.substr(0, 120);
  const Json rec = Json::parse(r.record_json);
  const Json& recovery = r.mission == "full" ? rec["recovery"] : rec;
  std::string s = rec.value("termination", "?");
  if (recovery.value("correct", false))
    s += " (correct)";
  else if (recovery.value("localized", false))
    s += " (WRONG pose)";
  return s + Format(", %d steps", rec.value("steps", 0));
}

class Progress {
 public:
  Progress(std::ostream& out, bool tty, bool quiet, int total) : out_(out), tty_(tty), quiet_(quiet), total_(total) {}

  void Finished(const store::TrialResult& r, const std::string& label) {
    ++done_;
    if (r.status != "ok") ++failed_;
    if (quiet_) return;
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    const double eta = done_ > 0 ? elapsed / done_ * (total_ - done_) : NAN;
    if (tty_) {
      const int width = 30;
      const int filled = total_ > 0 ? width * done_ / total_ : width;
      out_ << "\r[" << std::string(filled, '#') << std::string(width - filled, '.') << "] "
           << Format("%d/%d trials, %d failed, %s elapsed, ETA %s", done_, total_, failed_,
                     FormatDuration(elapsed).c_str(), FormatDuration(eta).c_str())
           << "\033[K" << std::flush;
    } else {
      out_ << Format("[%d/%d] ", done_, total_) << label << ": " << DescribeOutcome(r)
           << Format(" (%.1f s; %d failed so far; ETA %s)", r.wall_s, failed_, FormatDuration(eta).c_str()) << '\n'
           << std::flush;
    }
  }
  void End() {
    if (tty_ && !quiet_ && done_ > 0) out_ << '\n';
  }
  int failed() const { return failed_; }

 private:
  std::ostream& out_;
  bool tty_, quiet_;
  int total_, done_ = 0, failed_ = 0;
  Clock::time_point start_ = Clock::now();
};

std::string TrialLabel(const StudyProfile& p, const TrialSpec& t) {
  return p.scenarios[t.scenario].name + " " + MissionKindName(t.mission) + " kidnap=" + t.kidnap.Label() + " " +
         p.planners[t.planner].name + " seed " + std::to_string(t.seed) +
         (p.threads.size() > 1 ? " t" + std::to_string(t.threads) : "");
}

std::vector<unsigned char> ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<unsigned char>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// One representative episode per (scenario, planner): the recovery mission at the scenario's own
// kidnap pose when the study has it, and among those the correct trial with the median recovery
// steps (the first trial when none is correct). It is replayed with the renderer (the episode is
// a function of its specification) and its first replan and final pictures are stored.
void StorePictures(const StudyProfile& profile, const std::vector<Scenario>& scenarios,
                   const std::vector<TrialSpec>& trials, store::ResultsDb& db, std::int64_t study_id,
                   const std::string& profile_hash, const std::string& commit, std::ostream& out, bool quiet) {
  std::map<std::string, const TrialSpec*> by_key;
  for (const TrialSpec& t : trials) by_key[t.key] = &t;
  for (std::size_t s = 0; s < profile.scenarios.size(); ++s) {
    for (std::size_t pl = 0; pl < profile.planners.size(); ++pl) {
      store::Statement st = db.db().Prepare(
          "SELECT t.trial_key, t.mission, t.kidnap, t.correct, t.recovery_steps FROM trials t JOIN studies s ON "
          "s.id = t.study_id WHERE s.profile_hash = ? AND s.git_commit = ? AND t.scenario = ? AND t.planner = ? AND "
          "t.status = 'ok' ORDER BY (t.mission = 'recover') DESC, (t.kidnap = 'paper') DESC, t.correct DESC, "
          "t.recovery_steps, t.trial_index");
      st.Bind(1, profile_hash).Bind(2, commit).Bind(3, profile.scenarios[s].name).Bind(4, profile.planners[pl].name);
      std::vector<std::tuple<std::string, std::string, std::string, bool, long long>> rows;
      while (st.Step()) rows.emplace_back(st.Text(0), st.Text(1), st.Text(2), st.Int(3) != 0, st.Int(4));
      if (rows.empty()) continue;
      // The best group (same mission and kidnap as the first row), correct ones first: the median.
      std::vector<std::size_t> group;
      for (std::size_t i = 0; i < rows.size(); ++i)
        if (std::get<1>(rows[i]) == std::get<1>(rows[0]) && std::get<2>(rows[i]) == std::get<2>(rows[0]) &&
            std::get<3>(rows[i]) == std::get<3>(rows[0]))
          group.push_back(i);
      const auto& pick = rows[group[group.size() / 2]];
      const std::string& key = std::get<0>(pick);
      {
        store::Statement have = db.db().Prepare("SELECT count(*) FROM pictures WHERE trial_key = ?");
        have.Bind(1, key);
        if (have.Step() && have.Int(0) > 0) continue;
      }
      const auto it = by_key.find(key);
      if (it == by_key.end()) continue;  // stored by another run of a different expansion
      const TrialSpec& trial = *it->second;
      const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                        Format("m3p-pictures-%d-%d", static_cast<int>(getpid()), trial.index);
      std::filesystem::remove_all(dir);
      std::vector<Child> running;
      running.push_back(Spawn(trial, [&] {
        Pose kidnap;
        RunTrialInProcess(profile, scenarios, trial, &kidnap, dir.string());
        return Json{{"status", "ok"}}.dump();
      }));
      while (!running.empty()) Collect(&running, 600.0, 200);
      const std::string label = TrialLabel(profile, trial);
      const std::string summary =
          Format("%s (%s, median of %zu)", label.c_str(), std::get<3>(pick) ? "correct" : "not correct", group.size());
      int stored = 0;
      for (const char* name : {"03_replan_00.png", "05_complete.png"}) {
        const std::filesystem::path file = dir / name;
        if (!std::filesystem::exists(file)) continue;
        const std::string caption =
            std::string(name == std::string("05_complete.png") ? "Episode: " : "First replan: ") + summary;
        db.InsertPicture(study_id, key, profile.scenarios[s].name, MissionKindName(trial.mission), trial.kidnap.Label(),
                         profile.planners[pl].name, caption, ReadBytes(file.string()));
        ++stored;
      }
      std::filesystem::remove_all(dir);
      if (!quiet) out << "Pictures: " << label << " (" << stored << " stored)\n";
    }
  }
}

}  // namespace

std::vector<Scenario> LoadStudyScenarios(const StudyProfile& profile) {
  std::vector<Scenario> out;
  for (const ScenarioEntry& e : profile.scenarios) out.push_back(LoadScenario(e.where));
  return out;
}

std::string RunTrialInProcess(const StudyProfile& profile, const std::vector<Scenario>& scenarios,
                              const TrialSpec& trial, Pose* kidnap_pose, const std::string& render_dir,
                              bool traced) {
  const PlannerConfig& config = profile.planners[trial.planner].config;
  const Scenario scenario = WithKidnap(scenarios[trial.scenario], trial.kidnap, trial.seed);
  *kidnap_pose = *scenario.kidnap;
  const std::unique_ptr<Executor> executor = MakeExecutor(trial.threads);
  const RecoveryWorld world(scenario, config, trial.seed);
  std::unique_ptr<EpisodeRenderer> renderer;
  if (!render_dir.empty()) renderer = std::make_unique<EpisodeRenderer>(scenario, render_dir);
  GaussianMixture belief;
  EpisodeOptions options;
  options.observer = renderer.get();
  options.final_belief = &belief;
  if (traced) trace::Start();
  const EpisodeResult result = RunEpisode(world, config, trial.mission, trial.seed, *executor, options);
  const std::vector<trace::Event> events = traced ? trace::Stop() : std::vector<trace::Event>{};
  if (renderer && trial.mission == MissionKind::kRecover) renderer->OnRecoveryEnd(result.recovery, &belief);
  Json payload;
  payload["status"] = "ok";
  payload["kidnap"] = {(*kidnap_pose)[0], (*kidnap_pose)[1], (*kidnap_pose)[2]};
  payload["record"] = Json::parse(EpisodeResultToJson(result, -1));
  if (traced) {
    const Json meta = {{"trial_key", trial.key},     {"scenario", scenario.name},
                       {"planner", profile.planners[trial.planner].name}, {"seed", trial.seed},
                       {"threads", executor->NumThreads()}, {"command", "m3p study"}};
    payload["trace"] = trace::ToChromeJson(events, meta.dump());
    payload["trace_events"] = events.size();
    Json phases = Json::array();
    for (const PhaseSummary& p : SummarizePhases(events))
      phases.push_back({{"name", p.name},
                        {"instances", p.instances},
                        {"tasks", p.tasks},
                        {"work_s", p.work_s},
                        {"span_s", p.span_s},
                        {"wall_s", p.wall_s}});
    payload["phases"] = phases;
  }
  return payload.dump();
}

RunSummary RunStudy(const StudyProfile& input_profile, const std::vector<Scenario>& scenarios, const RunnerOptions& opt,
                    std::ostream& out) {
  StudyProfile profile = input_profile;
  if (opt.threads) profile.threads = {*opt.threads};
  if (opt.jobs < 1) throw InputError("command line", "--jobs", "expected a number >= 1");
  const std::vector<TrialSpec> all = ExpandTrials(profile);
  const std::vector<TrialSpec> mine = opt.shard ? ShardOf(all, opt.shard->first, opt.shard->second) : all;

  const GitState git = BuildGitState();
  const MachineInfo machine = DescribeMachine();
  const std::string profile_hash = ProfileHash(profile.text);

  store::ResultsDb db(opt.db_path, true);
  std::set<std::string> stored;
  if (opt.resume) stored = db.StoredTrialKeys(profile_hash, git.commit);
  std::vector<TrialSpec> todo;
  for (const TrialSpec& t : mine)
    if (!stored.count(t.key)) todo.push_back(t);

  RunSummary summary;
  summary.planned = static_cast<int>(mine.size());
  summary.skipped = summary.planned - static_cast<int>(todo.size());

  store::StudyRunInfo info;
  info.name = profile.name;
  info.profile_source = profile.source;
  info.profile_text = profile.text;
  info.profile_hash = profile_hash;
  info.git_commit = git.commit;
  info.git_dirty = git.dirty;
  info.m3p_version = M3P_VERSION;
  info.host = machine.host;
  info.cpu_model = machine.cpu_model;
  info.cores = machine.cores;
  info.compiler = machine.compiler;
  info.build_type = machine.build_type;
  info.command = opt.command_line;
  info.jobs = opt.jobs;
  info.shard = opt.shard ? Format("%d/%d", opt.shard->first, opt.shard->second) : "";
  info.trials_planned = static_cast<int>(todo.size());
  info.started_at = store::UtcNow();
  info.slurm_job_id = Env("SLURM_JOB_ID");
  info.slurm_array_job_id = Env("SLURM_ARRAY_JOB_ID");
  info.slurm_array_task_id = Env("SLURM_ARRAY_TASK_ID");
  summary.study_id = db.BeginStudy(info);

  std::vector<std::int64_t> config_ids;
  for (const PlannerEntry& p : profile.planners) {
    store::ConfigurationInfo c;
    c.name = p.name;
    c.preset = p.preset;
    c.fingerprint = p.fingerprint;
    Json ov = Json::array();
    for (const auto& [k, v] : p.overrides) ov.push_back({k, v});
    c.overrides_json = ov.dump();
    c.params = DescribeConfig(p.config);
    config_ids.push_back(db.EnsureConfiguration(c));
  }

  if (!opt.quiet) {
    out << "m3p study " << profile.name << ": " << todo.size() << " trials"
        << (summary.skipped ? Format(" (%d already stored, skipped)", summary.skipped) : std::string()) << ", "
        << opt.jobs << (opt.jobs == 1 ? " trial" : " trials") << " at a time, "
        << (profile.threads.size() == 1 ? std::to_string(profile.threads[0]) : std::string("several"))
        << " thread(s) per trial; database " << opt.db_path << "\n";
    if (opt.jobs > 1 || opt.jobs * profile.threads.back() > machine.cores)
      out << "note: trials share the machine (" << opt.jobs << " at a time on " << machine.cores
          << " cores): compute figures are not comparable to one-at-a-time runs; the report says so\n";
  }

  struct sigaction sa {};
  sa.sa_handler = OnInterrupt;
  sigemptyset(&sa.sa_mask);
  struct sigaction old_int {
  }, old_term{};
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);
  g_interrupted = 0;

  const std::optional<int> memory_mb = opt.trial_memory_mb ? opt.trial_memory_mb : profile.limits.trial_memory_mb;
  const bool traced = opt.trace || profile.trace;
  Progress progress(out, opt.progress_tty, opt.quiet, static_cast<int>(todo.size()));
  const Clock::time_point trials_start = Clock::now();
  std::vector<Child> running;
  std::size_t next = 0;
  while (!summary.disk_full && ((next < todo.size() && !g_interrupted) || !running.empty())) {
    while (!g_interrupted && next < todo.size() && static_cast<int>(running.size()) < opt.jobs) {
      const TrialSpec& t = todo[next++];
      running.push_back(Spawn(
          t,
          [&] {
            Pose kidnap;
            return RunTrialInProcess(profile, scenarios, t, &kidnap, {}, traced);
          },
          memory_mb));
      const int n = static_cast<int>(running.size());
      for (Child& c : running) c.concurrent_max = std::max(c.concurrent_max, n);
    }
    if (g_interrupted)
      for (Child& c : running) kill(c.pid, SIGKILL);
    const std::vector<Finished> finished = Collect(&running, profile.limits.trial_timeout_s, 250);
    // Read after Collect: a signal that arrived while it waited (a Ctrl-C reaches the children too)
    // has set the flag by the time a child killed by it is collected.
    const int stopped_by = g_interrupted;
    for (std::size_t i = 0; i < finished.size(); ++i) {
      const Finished& f = finished[i];
      store::TrialResult r = ToResult(profile, f, opt.jobs, config_ids[f.child.trial.planner], machine.host, memory_mb);
      // A trial that ended by a signal once the study was told to stop was killed by that (by us, or
      // by the terminal's Ctrl-C to the process group): a placeholder --resume re-runs, not a result.
      // One that finished before keeps its result.
      const bool interrupted = stopped_by && !f.timed_out && WIFSIGNALED(f.status);
      if (interrupted) {
        r.status = "interrupted";
        r.error = Format("running when the study was stopped by %s (after %.1f s); m3p study --resume re-runs it",
                         stopped_by == SIGINT ? "SIGINT" : stopped_by == SIGTERM ? "SIGTERM" : "a signal", f.wall_s);
        r.record_json.clear();
      }
      try {
        db.InsertTrial(summary.study_id, r);
      } catch (const store::SqliteError& e) {
        if (e.code() != SQLITE_FULL) throw;
        // A full disk: this trial's transaction was rolled back, those committed before are intact.
        summary.disk_full = true;
        summary.disk_error = e.message();
        summary.lost_in_flight = static_cast<int>(finished.size() - i + running.size());
        break;
      }
      if (interrupted) {
        ++summary.interrupted_rows;
        continue;
      }
      ++summary.run;
      progress.Finished(r, TrialLabel(profile, f.child.trial));
    }
  }
  if (summary.disk_full) {
    for (Child& c : running) kill(c.pid, SIGKILL);
    while (!running.empty()) Collect(&running, profile.limits.trial_timeout_s, 250);
  }
  progress.End();
  summary.trials_elapsed_s = std::chrono::duration<double>(Clock::now() - trials_start).count();
  summary.failed = progress.failed();
  summary.signal = g_interrupted;
  summary.interrupted = g_interrupted != 0;
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  if (summary.disk_full) return summary;  // nothing more can be written (finished_at stays NULL)
  if (!summary.interrupted && opt.pictures && profile.pictures)
    StorePictures(profile, scenarios, mine, db, summary.study_id, profile_hash, git.commit, out, opt.quiet);
  db.FinishStudy(summary.study_id, store::UtcNow(), summary.run, summary.trials_elapsed_s);
  return summary;
}

std::string SummaryTable(const std::string& db_path, const std::string& profile_hash, const std::string& commit) {
  store::ResultsDb db(db_path, false, store::ResultsDb::Open::kAsIs);
  store::Statement st = db.db().Prepare(
      "SELECT t.scenario, t.mission, t.kidnap, t.planner, t.status, t.success, t.wrong_localization, t.collided, "
      "t.recovery_steps, t.planning_compute_s FROM trials t JOIN studies s ON s.id = t.study_id WHERE "
      "s.profile_hash = ? AND s.git_commit = ? ORDER BY t.trial_index");
  st.Bind(1, profile_hash).Bind(2, commit);
  struct Cell {
    int n = 0, ok = 0, success = 0, wrong = 0, collided = 0, failed = 0;
    std::vector<double> steps, compute;
  };
  std::vector<std::string> order;
  std::map<std::string, Cell> cells;
  while (st.Step()) {
    const std::string key = st.Text(0) + "\t" + st.Text(1) + "\t" + st.Text(2) + "\t" + st.Text(3);
    if (!cells.count(key)) order.push_back(key);
    Cell& c = cells[key];
    ++c.n;
    if (st.Text(4) != "ok") {
      ++c.failed;
      continue;
    }
    ++c.ok;
    c.success += static_cast<int>(st.Int(5));
    c.wrong += static_cast<int>(st.Int(6));
    c.collided += static_cast<int>(st.Int(7));
    if (st.Int(5)) c.steps.push_back(static_cast<double>(st.Int(8)));
    c.compute.push_back(st.Real(9));
  }
  auto median = [](std::vector<double> v) -> double {
    if (v.empty()) return std::nan("");
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  };
  std::ostringstream os;
  os << Format("%-16s %-8s %-14s %-18s %6s %9s %6s %6s %7s %10s %10s\n", "scenario", "mission", "kidnap", "planner",
               "trials", "success", "wrong", "coll.", "failed", "med.steps", "med.comp.s");
  for (const std::string& key : order) {
    const Cell& c = cells[key];
    std::vector<std::string> f;
    std::stringstream ss(key);
    for (std::string part; std::getline(ss, part, '\t');) f.push_back(part);
    os << Format("%-16s %-8s %-14s %-18s %6d %8.0f%% %6d %6d %7d %10.0f %10.3f\n", f[0].c_str(), f[1].c_str(),
                 f[2].c_str(), f[3].c_str(), c.n, c.n ? 100.0 * c.success / c.n : 0.0, c.wrong, c.collided, c.failed,
                 median(c.steps), median(c.compute));
  }
  return os.str();
}

}  // namespace m3p::study
