// Studies on Slurm, against a real one-node Slurm cluster brought up on this machine: Debian's
// slurmctld, slurmd and munged, each started in the foreground from a temporary directory (a
// generated slurm.conf, a munge key and socket of its own, state, spool, pid and log files), so
// nothing of the machine's own Slurm or munge is touched and tests running at once do not meet.
// A 16-trial study submitted as 4 array tasks plus the merge job must give the same trial rows
// (timings aside) as the same study run in one process, with the host and the Slurm job and task
// ids of every trial, the same representative pictures and the report; a re-submission runs only
// the shards left unfinished; a task run again alone resumes its shard; a task that fails cancels
// the merge job. Without Slurm (never skipped): the scripts --dry-run prints, and the checks that
// exit 2 before anything is written.
//
// Skipped, with the reason and the daemons' logs, only where the daemons cannot start (Slurm not
// installed, or not startable here), and never in CI (CI=true: it fails then, tests/ci_support.hpp). Normally the daemons are stopped by the pids in their pid files
// once every job is gone; they also die with this process (PR_SET_PDEATHSIG) should it be killed.
// When a test fails the temporary directory is kept and the logs' tails are printed. A guard process
// ends what a test killed outright (CTest's timeout) would leave behind (see StartGuard).

#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "ci_support.hpp"
#include "results_db_support.hpp"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using m3p::test::Count;
using m3p::test::ExpectSameTrials;
using m3p::test::Rows;
using m3p::test::Text;

// Sixteen quick trials (about half a second each here): both planners, eight seeds, the recovery
// from the paper's kidnap pose, with a step limit well above the ~950 steps they take.
const char* kProfile = R"(name: slurm_small
description: sixteen quick recoveries for the Slurm test
scenarios: [six_corridor]
missions: [recover]
kidnaps: [paper]
planners: [nbm3p, random]
seeds: {first: 1, count: 8}
limits: {recovery_steps: 1500, trial_timeout_s: 120}
)";
constexpr int kTrials = 16;
constexpr int kShards = 4;

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string Tail(const fs::path& p, std::size_t max_lines = 25) {
  std::vector<std::string> lines;
  std::ifstream in(p);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  std::string out;
  for (std::size_t i = lines.size() > max_lines ? lines.size() - max_lines : 0; i < lines.size(); ++i)
    out += "    " + lines[i] + "\n";
  return out;
}

struct Result {
  int code = -1;
  std::string out, err;
};

// Runs a shell command line with its output captured in (reused) files under `dir`.
Result Shell(const fs::path& dir, const std::string& command) {
  const fs::path out = dir / "shell.out";
  const fs::path err = dir / "shell.err";
  const int status = std::system((command + " >" + out.string() + " 2>" + err.string()).c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ReadFile(out), ReadFile(err)};
}

// The m3p binary as the scripts name it (the running binary's own path).
std::string M3p() { return fs::canonical(M3P_CLI).string(); }

std::string ShortHostName() {
  char host[256] = {0};
  gethostname(host, sizeof host - 1);
  std::string h = host;
  return h.substr(0, h.find('.'));
}

std::string FullHostName() {
  char host[256] = {0};
  gethostname(host, sizeof host - 1);
  return host;
}

// A program on PATH or in the system directories daemons live in; empty if absent.
std::string FindProgram(const std::string& name) {
  std::string path = std::getenv("PATH") ? std::getenv("PATH") : "";
  std::stringstream dirs(path + ":/usr/sbin:/sbin:/usr/bin:/bin");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    if (dir.empty()) continue;
    const fs::path p = fs::path(dir) / name;
    if (access(p.c_str(), X_OK) == 0) return p.string();
  }
  return "";
}

// A TCP port free on the loopback interface now (the kernel's pick).
int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  int port = -1;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0)
    port = ntohs(addr.sin_port);
  close(fd);
  return port;
}

// A one-node Slurm cluster in a temporary directory, for as long as the object lives.
class OneNodeSlurm {
 public:
  OneNodeSlurm() = default;
  OneNodeSlurm(const OneNodeSlurm&) = delete;
  OneNodeSlurm& operator=(const OneNodeSlurm&) = delete;
  ~OneNodeSlurm() { Stop(); }

  /// Brings the cluster up; returns why it could not (with the daemons' logs), or "" when it is up
  /// and its node is idle. SLURM_CONF is set for this process and what it starts.
  std::string Start() {
    for (const char* p :
         {"munged", "mungekey", "slurmctld", "slurmd", "sbatch", "sinfo", "squeue", "scontrol", "scancel"}) {
      const std::string where = FindProgram(p);
      if (where.empty())
        return std::string("Slurm is not installed here (") + p +
               " not found; Debian packages slurmctld slurmd slurm-client munge, which .ci/setup-debian.sh installs)";
      programs_[p] = where;
    }
    char tmpl[] = "/tmp/m3p-slurm-test.XXXXXX";
    if (!mkdtemp(tmpl)) return "cannot create a temporary directory";
    dir_ = tmpl;
    // munged refuses a socket below a directory that others cannot traverse.
    chmod(dir_.c_str(), 0755);
    for (const char* d : {"munge", "state", "spool", "log", "work"}) fs::create_directories(dir_ / d);
    fs::permissions(dir_ / "munge", fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                                        fs::perms::others_read | fs::perms::others_exec);

    // munge with a key of its own on a socket of its own: a machine's /etc/munge and a running
    // munged are left alone.
    const fs::path key = dir_ / "munge" / "munge.key";
    const Result k = Shell(dir_ / "log", programs_["mungekey"] + " --create --keyfile=" + key.string());
    if (k.code != 0) return "mungekey --create failed: " + k.err;
    socket_ = dir_ / "munge" / "munge.socket";
    munged_ = Launch({programs_["munged"], "--foreground", "--socket=" + socket_.string(), "--key-file=" + key.string(),
                      "--pid-file=" + (dir_ / "munge" / "munged.pid").string(),
                      "--seed-file=" + (dir_ / "munge" / "munged.seed").string(), "--num-threads=2"},
                     dir_ / "log" / "munged.log");
    if (!WaitFor([&] { return fs::exists(socket_); }, 15.0)) return "munged did not start" + LogTails();

    const passwd* pw = getpwuid(getuid());
    user_ = pw ? pw->pw_name : "root";
    const std::string& user = user_;
    const std::string host = ShortHostName();
    const int ctld_port = FreePort();
    int slurmd_port = FreePort();
    while (slurmd_port == ctld_port) slurmd_port = FreePort();
    // The node as slurmd itself detects it (CPUs, sockets, cores, memory), so that it is not drained
    // for a configuration it does not have.
    std::string node = "NodeName=" + host + " CPUs=" + std::to_string(std::max(1L, sysconf(_SC_NPROCESSORS_ONLN)));
    {
      const Result c = Shell(dir_ / "log", programs_["slurmd"] + " -C");
      std::smatch m;
      if (c.code == 0 && std::regex_search(c.out, m, std::regex("NodeName=\\S+ ([^\\n]*)")))
        node = "NodeName=" + host + " " + std::string(m[1]);
    }
    conf_ = dir_ / "slurm.conf";
    std::ofstream conf(conf_);
    conf << "# A one-node cluster for m3p's slurm_test (written by the test).\n"
         << "ClusterName=m3ptest\n"
         << "SlurmctldHost=" << host << "(127.0.0.1)\n"
         << "SlurmctldPort=" << ctld_port << "\nSlurmdPort=" << slurmd_port << "\n"
         << "SlurmUser=" << user << "\nSlurmdUser=" << user << "\n"
         << "AuthType=auth/munge\nCredType=cred/munge\nAuthInfo=socket=" << socket_.string() << "\n"
         << "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
         << "SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\n"
         << "StateSaveLocation=" << (dir_ / "state").string() << "\n"
         << "SlurmdSpoolDir=" << (dir_ / "spool").string() << "\n"
         << "SlurmctldPidFile=" << (dir_ / "slurmctld.pid").string() << "\n"
         << "SlurmdPidFile=" << (dir_ / "slurmd.pid").string() << "\n"
         << "SlurmctldLogFile=" << (dir_ / "log" / "slurmctld.log").string() << "\n"
         << "SlurmdLogFile=" << (dir_ / "log" / "slurmd.log").string() << "\n"
         << "SlurmctldDebug=info\nSlurmdDebug=info\n"
         << "MailProg=/bin/true\nMpiDefault=none\nReturnToService=2\nMinJobAge=600\nKillWait=5\n"
         << "AccountingStorageType=accounting_storage/none\nJobCompType=jobcomp/none\n"
         << "JobAcctGatherType=jobacct_gather/none\n"
         << node << " NodeAddr=127.0.0.1 State=UNKNOWN\n"
         << "PartitionName=m3p Nodes=ALL Default=YES MaxTime=INFINITE State=UP\n";
    conf.close();
    setenv("SLURM_CONF", conf_.c_str(), 1);
    StartGuard();

    slurmctld_ = Launch({programs_["slurmctld"], "-D", "-f", conf_.string()}, dir_ / "log" / "slurmctld.stderr");
    slurmd_ = Launch({programs_["slurmd"], "-D", "-f", conf_.string()}, dir_ / "log" / "slurmd.stderr");
    std::string exited;
    const bool idle = WaitFor(
        [&] {
          for (auto [name, pid] : {std::pair{"munged", &munged_}, {"slurmctld", &slurmctld_}, {"slurmd", &slurmd_}})
            if (int status = 0; *pid > 0 && waitpid(*pid, &status, WNOHANG) == *pid) {
              exited = name;
              *pid = -1;
              return true;
            }
          const Result r = Shell(dir_ / "log", programs_["sinfo"] + " --noheader --format=%t");
          return r.code == 0 && r.out.rfind("idle", 0) == 0;
        },
        45.0);
    if (!exited.empty()) return exited + " exited at start" + LogTails();
    if (!idle) return "the Slurm daemons did not bring the node up (sinfo never said idle)" + LogTails();
    return "";
  }

  /// Cancels every job of the cluster, waits for them to end, and stops slurmd, slurmctld and
  /// munged by their pid files. Idempotent.
  void Stop() {
    if (slurmctld_ > 0 && Alive(slurmctld_)) {
      Shell(dir_ / "log", programs_["scancel"] + " --user=" + user_);
      WaitFor(
          [&] {
            const Result r = Shell(dir_ / "log", programs_["squeue"] + " --noheader");
            return r.code != 0 || r.out.empty();
          },
          30.0);
    }
    StopDaemon(&slurmd_, dir_ / "slurmd.pid");
    StopDaemon(&slurmctld_, dir_ / "slurmctld.pid");
    StopDaemon(&munged_, dir_ / "munge" / "munged.pid");
    if (guard_fd_ >= 0) {
      // Stopped in order: the guard has nothing to do.
      [[maybe_unused]] const ssize_t n = write(guard_fd_, "stopped", 7);
      close(guard_fd_);
      guard_fd_ = -1;
    }
  }

  /// The tails of every daemon log, for a failure message.
  std::string LogTails() const {
    std::string s;
    if (dir_.empty() || !fs::is_directory(dir_ / "log")) return s;
    for (const char* f : {"munged.log", "slurmctld.log", "slurmctld.stderr", "slurmd.log", "slurmd.stderr"}) {
      const fs::path p = dir_ / "log" / f;
      if (fs::exists(p)) s += "\n  " + p.string() + ":\n" + Tail(p);
    }
    return s;
  }

  const fs::path& dir() const { return dir_; }
  const std::string& program(const std::string& name) { return programs_[name]; }

  /// Waits until every job named is in a final state; returns their states ("" on timeout).
  std::string WaitForJobs(const std::vector<std::string>& ids, double timeout_s) {
    std::string states;
    const bool done = WaitFor(
        [&] {
          states.clear();
          for (const std::string& id : ids) {
            const Result r = Shell(dir_ / "log", programs_["scontrol"] + " --oneliner show job " + id);
            if (r.code != 0) return false;
            std::stringstream ss(r.out);
            for (std::string line; std::getline(ss, line);) {
              std::smatch m;
              if (!std::regex_search(line, m, std::regex("JobState=(\\S+)"))) continue;
              const std::string st = m[1];
              if (st == "PENDING" || st == "RUNNING" || st == "CONFIGURING" || st == "COMPLETING" ||
                  st == "SUSPENDED" || st == "REQUEUED" || st == "RESIZING")
                return false;
              states += (states.empty() ? "" : " ") + st;
            }
          }
          return !states.empty();
        },
        timeout_s, 0.25);
    return done ? states : "";
  }

 private:
  static bool Alive(pid_t pid) { return pid > 0 && kill(pid, 0) == 0; }

  template <typename Pred>
  static bool WaitFor(Pred&& done, double timeout_s, double poll_s = 0.2) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < deadline) {
      if (done()) return true;
      std::this_thread::sleep_for(std::chrono::duration<double>(poll_s));
    }
    return done();
  }

  // The daemons die with this process (PR_SET_PDEATHSIG), but a job step (slurmstepd, which ignores
  // SIGTERM, and the m3p task under it) would outlive a test killed before Stop(), say at CTest's
  // timeout. A guard, detached into its own session so that a kill of this process tree misses it,
  // waits for this process to end (end of file on a pipe); unless Stop() said "stopped", it kills
  // every process started for this cluster: exactly those whose environment has SLURM_CONF=<this
  // cluster's slurm.conf> (the daemons, the job steps and the jobs inherit it).
  void StartGuard() {
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) return;
    const std::string marker = "SLURM_CONF=" + conf_.string();
    std::fflush(nullptr);
    const pid_t pid = fork();
    if (pid == 0) {
      close(fds[1]);
      setsid();
      if (fork() != 0) _exit(0);  // the guard is reparented: no longer in this process tree
      const int devnull = ::open("/dev/null", O_RDWR);
      for (const int fd : {STDIN_FILENO, STDOUT_FILENO, STDERR_FILENO}) dup2(devnull, fd);
      char buf[16];
      std::string said;
      for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) != 0;) {
        if (n > 0) said.append(buf, static_cast<std::size_t>(n));
        if (n < 0 && errno != EINTR) break;
      }
      if (said == "stopped") _exit(0);
      const auto sweep = [&](int sig) {
        std::error_code ec;
        for (fs::directory_iterator it("/proc", ec), last; !ec && it != last; it.increment(ec)) {
          const std::string name = it->path().filename().string();
          if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
          const pid_t p = static_cast<pid_t>(std::stol(name));
          if (p == getpid()) continue;
          std::ifstream env(it->path() / "environ", std::ios::binary);
          for (std::string var; std::getline(env, var, '\0');)
            if (var == marker) {
              kill(p, sig);
              break;
            }
        }
      };
      sweep(SIGTERM);
      sleep(2);
      sweep(SIGKILL);
      _exit(0);
    }
    close(fds[0]);
    if (pid > 0) {
      waitpid(pid, nullptr, 0);
      guard_fd_ = fds[1];
    } else {
      close(fds[1]);
    }
  }

  // Starts a daemon in the foreground as a child that dies with this process.
  static pid_t Launch(const std::vector<std::string>& args, const fs::path& log) {
    const pid_t parent = getpid();
    std::fflush(nullptr);
    const pid_t pid = fork();
    if (pid == 0) {
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (getppid() != parent) _exit(1);
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        dup2(fd, STDOUT_FILENO);
        dup2(fd, STDERR_FILENO);
        close(fd);
      }
      std::vector<std::string> copy = args;
      std::vector<char*> argv;
      for (std::string& a : copy) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    return pid;
  }

  // SIGTERM to the pid in the daemon's pid file (and to the child we started, should they differ),
  // then SIGKILL after 15 s; reaps the child.
  static void StopDaemon(pid_t* child, const fs::path& pid_file) {
    if (*child <= 0) return;
    pid_t from_file = -1;
    if (std::ifstream in(pid_file); in >> from_file && from_file > 0 && from_file != *child) kill(from_file, SIGTERM);
    kill(*child, SIGTERM);
    const auto deadline = Clock::now() + std::chrono::seconds(15);
    int status = 0;
    while (waitpid(*child, &status, WNOHANG) == 0) {
      if (Clock::now() > deadline) {
        kill(*child, SIGKILL);
        waitpid(*child, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    *child = -1;
  }

  fs::path dir_, conf_, socket_;
  std::string user_;
  int guard_fd_ = -1;  ///< write end of the guard's pipe
  std::map<std::string, std::string> programs_;
  pid_t munged_ = -1, slurmctld_ = -1, slurmd_ = -1;
};

// ---- With a real cluster ----

class SlurmCluster : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    cluster_ = std::make_unique<OneNodeSlurm>();
    skip_reason_ = cluster_->Start();
    if (!skip_reason_.empty())
      std::cout << "[slurm_test] " << (m3p::test::InCi() ? "failing (CI=true)" : "skipping") << ": " << skip_reason_
                << '\n';
  }

  static void TearDownTestSuite() {
    if (!cluster_) return;
    const bool failed = ::testing::UnitTest::GetInstance()->failed_test_count() > 0;
    const fs::path dir = cluster_->dir();
    const std::string logs = cluster_->LogTails();
    cluster_->Stop();
    if (failed && !dir.empty()) {
      std::cout << "[slurm_test] a test failed: kept " << dir << "; the daemons' logs end with:" << logs << '\n';
    } else if (!dir.empty()) {
      fs::remove_all(dir);
    }
    cluster_.reset();
  }

  void SetUp() override {
    if (!skip_reason_.empty()) M3P_SKIP_UNLESS_CI(skip_reason_);
  }

  static fs::path Work() { return cluster_->dir() / "work"; }

  static Result M3pRun(const std::string& args) { return Shell(Work(), M3p() + " " + args); }

  static fs::path Profile() {
    const fs::path p = Work() / "slurm_small.yaml";
    if (!fs::exists(p)) std::ofstream(p) << kProfile;
    return p;
  }

  // The study run in one process (trials, pictures, report), once.
  static const fs::path& SingleProcess() {
    static const fs::path db = [] {
      const auto t0 = Clock::now();
      const Result r = M3pRun("study " + Profile().string() + " --out " + (Work() / "single").string());
      single_s_ = std::chrono::duration<double>(Clock::now() - t0).count();
      EXPECT_EQ(r.code, 0) << r.out << r.err;
      return Work() / "single" / "results.db";
    }();
    return db;
  }

  struct Submission {
    Result result;
    std::string array_id, merge_id, states;
    double wall_s = 0.0;
  };

  // `m3p study --slurm` with `extra` options, then waits for its merge job.
  static Submission SubmitAndWait(const std::string& extra) {
    Submission s;
    const auto t0 = Clock::now();
    s.result = M3pRun("study " + Profile().string() + " --slurm --shards " + std::to_string(kShards) +
                      " --time 00:10:00 --out " + ClusterOut().string() + " " + extra);
    std::smatch m;
    if (std::regex_search(s.result.out, m, std::regex("array job (\\d+)"))) s.array_id = m[1];
    if (std::regex_search(s.result.out, m, std::regex("merge job (\\d+)"))) s.merge_id = m[1];
    if (s.result.code == 0 && !s.merge_id.empty()) s.states = cluster_->WaitForJobs({s.merge_id}, 300.0);
    s.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
    return s;
  }

  static fs::path ClusterOut() { return Work() / "cluster"; }

  // The first submission of the study (4 array tasks and the merge job), once.
  static const Submission& FirstSubmission() {
    static const Submission s = [] {
      Submission r = SubmitAndWait("");
      EXPECT_EQ(r.result.code, 0) << r.result.out << r.result.err;
      EXPECT_EQ(r.states, "COMPLETED") << JobLogs();
      return r;
    }();
    return s;
  }

  // Every job log of the study, for a failure message.
  static std::string JobLogs() {
    std::string s;
    const fs::path logs = ClusterOut() / "slurm" / "logs";
    if (fs::is_directory(logs))
      for (const fs::directory_entry& e : fs::directory_iterator(logs))
        s += "\n  " + e.path().string() + ":\n" + Tail(e.path());
    return s + cluster_->LogTails();
  }

  static inline std::unique_ptr<OneNodeSlurm> cluster_;
  static inline std::string skip_reason_;
  static inline double single_s_ = 0.0;
};

TEST_F(SlurmCluster, FourShardsAndTheMergeJobGiveTheSingleProcessStudy) {
  const fs::path& single = SingleProcess();
  const Submission& sub = FirstSubmission();
  ASSERT_EQ(sub.states, "COMPLETED");
  std::cout << "[slurm_test] wall time of the 16-trial study (trials, pictures, report): one process " << single_s_
            << " s; " << kShards << " array tasks and the merge job on the one-node Slurm " << sub.wall_s
            << " s (submission to the merge job's end)\n";
  RecordProperty("single_process_s", std::to_string(single_s_));
  RecordProperty("slurm_s", std::to_string(sub.wall_s));
  EXPECT_NE(sub.result.out.find("Submitted array job " + sub.array_id + " (tasks 0-3)"), std::string::npos)
      << sub.result.out;

  const fs::path merged = ClusterOut() / "results.db";
  ASSERT_TRUE(fs::exists(merged)) << JobLogs();
  EXPECT_EQ(Text(merged, "PRAGMA integrity_check"), "ok");
  ExpectSameTrials(single, merged);
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM trials"), kTrials);

  // Every trial names the host that ran it and its array task (the shard: trial index modulo 4).
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM trials WHERE host = '" + FullHostName() + "'"), kTrials);
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM trials WHERE slurm_job_id = '" + sub.array_id +
                              "' AND CAST(slurm_array_task_id AS INTEGER) = trial_index % 4"),
            kTrials);
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM trials WHERE status = 'ok' AND success = 1"),
            Count(single, "SELECT count(*) FROM trials WHERE status = 'ok' AND success = 1"));
  // One run per shard, each with its array ids; then the run that stored the pictures, in the merge job.
  for (int k = 0; k < kShards; ++k)
    EXPECT_EQ(Count(merged, "SELECT count(*) FROM studies WHERE shard = '" + std::to_string(k) +
                                "/4' AND slurm_array_job_id = '" + sub.array_id + "' AND slurm_array_task_id = '" +
                                std::to_string(k) + "' AND trials_run = 4 AND finished_at IS NOT NULL"),
              1)
        << "shard " << k;
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM studies WHERE slurm_job_id = '" + sub.merge_id +
                              "' AND shard = '' AND trials_run = 0"),
            1);
  // The representative pictures are those a run on one machine picks, once each.
  const std::string pictures = "SELECT trial_key, caption FROM pictures ORDER BY trial_key, caption";
  EXPECT_EQ(Rows(merged, pictures), Rows(single, pictures));
  EXPECT_EQ(Count(merged, "SELECT count(DISTINCT planner) FROM pictures"), 2);
  // The report, and the shard databases beside it.
  EXPECT_TRUE(fs::exists(ClusterOut() / "report" / "index.html"));
  EXPECT_TRUE(fs::exists(ClusterOut() / "report" / "report.md"));
  EXPECT_NE(ReadFile(ClusterOut() / "report" / "report.md").find("16 trials"), std::string::npos);
  for (int k = 0; k < kShards; ++k)
    EXPECT_EQ(Count(ClusterOut() / "shards" / (std::to_string(k) + ".db"), "SELECT count(*) FROM trials"), 4);
  EXPECT_FALSE(fs::exists(ClusterOut() / "results.db.partial"));
}

TEST_F(SlurmCluster, AResubmittedStudyRunsOnlyItsUnfinishedShards) {
  const fs::path& single = SingleProcess();
  const Submission& first = FirstSubmission();
  ASSERT_EQ(first.states, "COMPLETED");
  const fs::path array_script = ClusterOut() / "slurm" / "array.sbatch";
  const fs::path merged = ClusterOut() / "results.db";

  // A task run again alone resumes its shard: everything is stored, nothing runs twice.
  const Result again = Shell(Work(), cluster_->program("sbatch") + " --parsable --array=2 " + array_script.string());
  ASSERT_EQ(again.code, 0) << again.err;
  const std::string again_id = again.out.substr(0, again.out.find_first_of(";\n"));
  EXPECT_EQ(cluster_->WaitForJobs({again_id}, 120.0), "COMPLETED") << JobLogs();
  const fs::path shard2 = ClusterOut() / "shards" / "2.db";
  EXPECT_EQ(Count(shard2, "SELECT count(*) FROM trials"), 4);
  EXPECT_EQ(Count(shard2, "SELECT count(*) FROM studies"), 2);
  EXPECT_EQ(Count(shard2, "SELECT trials_run FROM studies ORDER BY id DESC LIMIT 1"), 0);
  EXPECT_NE(ReadFile(ClusterOut() / "slurm" / "logs" / ("shard-2.job-" + again_id + ".out")).find("4 already stored"),
            std::string::npos);

  // A task that fails (here: started with CPUs other than the study's threads) cancels the merge
  // job waiting for it, and its shard is left as it was.
  const Result bad =
      Shell(Work(), cluster_->program("sbatch") + " --parsable --array=1 --cpus-per-task=2 " + array_script.string());
  ASSERT_EQ(bad.code, 0) << bad.err;
  const std::string bad_id = bad.out.substr(0, bad.out.find_first_of(";\n"));
  const Result waiting = Shell(Work(), cluster_->program("sbatch") + " --parsable --dependency=afterok:" + bad_id +
                                           " " + (ClusterOut() / "slurm" / "merge.sbatch").string());
  ASSERT_EQ(waiting.code, 0) << waiting.err;
  const std::string waiting_id = waiting.out.substr(0, waiting.out.find_first_of(";\n"));
  EXPECT_EQ(cluster_->WaitForJobs({bad_id, waiting_id}, 120.0), "FAILED CANCELLED") << JobLogs();
  EXPECT_NE(ReadFile(ClusterOut() / "slurm" / "logs" / ("shard-1.job-" + bad_id + ".out")).find("--cpus-per-task=1"),
            std::string::npos);
  EXPECT_EQ(Count(ClusterOut() / "shards" / "1.db", "SELECT count(*) FROM studies"), 1);

  // A shard whose database is gone: the re-submission runs that task alone and merges again.
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(ClusterOut() / "shards" / (std::string("3.db") + suffix));
  const Submission resumed = SubmitAndWait("--no-pictures --no-report");
  ASSERT_EQ(resumed.result.code, 0) << resumed.result.out << resumed.result.err;
  EXPECT_NE(resumed.result.out.find("Shards complete (kept): 0-2; to run: 3"), std::string::npos) << resumed.result.out;
  EXPECT_NE(resumed.result.out.find("(tasks 3)"), std::string::npos) << resumed.result.out;
  ASSERT_EQ(resumed.states, "COMPLETED") << JobLogs();
  ExpectSameTrials(single, merged);
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM trials WHERE slurm_job_id = '" + resumed.array_id +
                              "' AND slurm_array_task_id = '3'"),
            4);
  EXPECT_EQ(Count(merged, "SELECT count(*) FROM trials WHERE slurm_job_id = '" + first.array_id + "'"), 12);

  // Every shard complete: only the merge job is submitted.
  const Submission merge_only = SubmitAndWait("--no-pictures --no-report");
  ASSERT_EQ(merge_only.result.code, 0) << merge_only.result.out << merge_only.result.err;
  EXPECT_NE(merge_only.result.out.find("Every shard is complete: submitted merge job"), std::string::npos)
      << merge_only.result.out;
  EXPECT_TRUE(merge_only.array_id.empty());
  ASSERT_EQ(merge_only.states, "COMPLETED") << JobLogs();
  ExpectSameTrials(single, merged);

  // Refused, before anything is submitted: a job of this study still queued (a shard must never
  // have two writers), another shard count, an edited profile. --fresh would start over.
  const std::string study = "study " + Profile().string() + " --slurm --out " + ClusterOut().string();
  const Result held =
      Shell(Work(), cluster_->program("sbatch") + " --parsable --hold --array=0 " + array_script.string());
  ASSERT_EQ(held.code, 0) << held.err;
  const std::string held_id = held.out.substr(0, held.out.find_first_of(";\n"));
  Result r = M3pRun(study + " --shards 4");
  EXPECT_EQ(r.code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("jobs of this study are still queued or running (" + held_id), std::string::npos) << r.err;
  Shell(Work(), cluster_->program("scancel") + " " + held_id);
  EXPECT_NE(cluster_->WaitForJobs({held_id}, 60.0), "");
  r = M3pRun(study + " --shards 2 --dry-run");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(".db: --shards: is a shard of a submission with more than 2 shards; pass --fresh"),
            std::string::npos)
      << r.err;
  r = M3pRun(study + " --shards 8 --dry-run");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("shards/0.db: --shards: holds shard 0/4 of another submission, not 0/8"), std::string::npos)
      << r.err;
  const fs::path edited = Work() / "edited" / "slurm_small.yaml";
  fs::create_directories(edited.parent_path());
  std::ofstream(edited) << std::string(kProfile) + "pictures: true\n";
  r = M3pRun("study " + edited.string() + " --slurm --shards 4 --dry-run --out " + ClusterOut().string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("holds trials of another profile text"), std::string::npos) << r.err;
  r = M3pRun("study " + edited.string() + " --slurm --shards 4 --dry-run --fresh --out " + ClusterOut().string());
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("sbatch --parsable --array=0-3 "), std::string::npos) << r.out;
}

// ---- Without a cluster ----

class SlurmScripts : public ::testing::Test {
 protected:
  static fs::path Dir() {
    static const fs::path d = [] {
      const fs::path p = fs::temp_directory_path() / ("m3p_slurm_scripts_" + std::to_string(getpid()));
      fs::create_directories(p);
      std::ofstream(p / "slurm_small.yaml") << kProfile;
      return p;
    }();
    return d;
  }
  static void TearDownTestSuite() { fs::remove_all(Dir()); }
  static std::string Profile() { return (Dir() / "slurm_small.yaml").string(); }
};

TEST_F(SlurmScripts, DryRunPrintsBothScriptsAndWritesNothing) {
  const fs::path out = Dir() / "study";
  const Result r =
      Shell(Dir(), M3p() + " study " + Profile() + " --slurm --shards 4 --time 00:10:00 --partition debug" + " --out " +
                       out.string() + " --dry-run");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(fs::exists(out)) << "--dry-run writes nothing";
  const std::string& s = r.out;
  for (const std::string& expect : {
           std::string("16 trials in 4 shard(s) (at most 4 per task), 1 CPU per task, time limit 00:10:00"),
           std::string("#SBATCH --array=0-3\n"),
           std::string("#SBATCH --cpus-per-task=1\n"),
           std::string("#SBATCH --time=00:10:00\n"),
           std::string("#SBATCH --partition=debug\n"),
           "#SBATCH --output=" + out.string() + "/slurm/logs/shard-%a.job-%A.out\n",
           "exec " + M3p() + " study " + Profile() + " --threads \"$SLURM_CPUS_PER_TASK\"",
           "--shard \"$SLURM_ARRAY_TASK_ID/4\" --db " + out.string() + "/shards/\"$SLURM_ARRAY_TASK_ID\".db --out " +
               out.string(),
           std::string("--resume --no-pictures\n"),
           std::string("#SBATCH --kill-on-invalid-dep=yes\n"),
           M3p() + " merge results.db.partial \"${shards[@]}\"\n",
           M3p() + " study " + Profile() + " --threads 1 --db results.db.partial --out " + out.string() +
               " --resume --no-report\n",
           M3p() + " report results.db --out report\n",
           "sbatch --parsable --array=0-3 " + out.string() + "/slurm/array.sbatch\n",
           "sbatch --parsable --dependency=afterok:<array job id> " + out.string() + "/slurm/merge.sbatch\n",
       })
    EXPECT_NE(s.find(expect), std::string::npos) << "missing: " << expect << "\nin:\n" << s;

  // Both scripts are valid bash.
  const std::size_t a = s.find("#!/bin/bash"), m = s.find("#!/bin/bash", a + 1), end = s.find("\n# The submission");
  ASSERT_NE(m, std::string::npos);
  std::ofstream(Dir() / "array.sbatch") << s.substr(a, m - a);
  std::ofstream(Dir() / "merge.sbatch") << s.substr(m, end - m);
  EXPECT_EQ(std::system(("bash -n " + (Dir() / "array.sbatch").string()).c_str()), 0);
  EXPECT_EQ(std::system(("bash -n " + (Dir() / "merge.sbatch").string()).c_str()), 0);

  // A thread sweep keeps the profile's threads; its tasks get the CPUs of the largest count.
  const Result sweep = Shell(
      Dir(), M3p() + " study threads --slurm --trials 2 --shards 2 --out " + (Dir() / "sweep").string() + " --dry-run");
  ASSERT_EQ(sweep.code, 0) << sweep.err;
  EXPECT_NE(sweep.out.find("#SBATCH --cpus-per-task=8\n"), std::string::npos) << sweep.out;
  EXPECT_EQ(sweep.out.find("--threads"), std::string::npos) << sweep.out;
  EXPECT_NE(sweep.out.find("exec " + M3p() + " study threads --trials 2 \\\n"), std::string::npos) << sweep.out;
}

TEST_F(SlurmScripts, BadOptionsExitTwoWithOneLineBeforeAnythingIsWritten) {
  struct Case {
    std::string options, expect;
  };
  const std::string bad_profile = (Dir() / "bad.yaml").string();
  std::ofstream(bad_profile) << "name: x\nscenarios: [six_corridor]\nplanners: [nbm3p, rrt_magic]\n";
  const std::vector<Case> cases = {
      {"--slurm --shards 0", "--shards: expected a number in [1, 16] (the study has 16 trials)"},
      {"--slurm --shards 17", "--shards: expected a number in [1, 16]"},
      {"--slurm --time 10:00", "--time: expected HH:MM:SS or D-HH:MM:SS"},
      {"--slurm --time 00:61:00", "--time: expected HH:MM:SS"},
      {"--slurm --time 00:00:00", "--time: expected a positive time limit"},
      {"--slurm --partition 'a b'", "--partition: expected a Slurm partition name"},
      {"--slurm --cpus-per-task 0", "--cpus-per-task: expected a number in [1, 1024]"},
      {"--slurm --threads 2 --cpus-per-task 4", "--threads: with --slurm every trial runs with its task's CPUs"},
      {"--slurm --shard 1/4", "--shard: with --slurm the job array gives every task its shard"},
      {"--slurm --db x.db", "--db: with --slurm the shards go to OUT/shards/K.db"},
      {"--slurm --jobs 2", "--jobs: with --slurm every array task runs one trial at a time"},
      {"--shards 4", "--shards: only with --slurm"},
      {"--dry-run", "--dry-run: only with --slurm"},
  };
  for (const Case& c : cases) {
    const fs::path out = Dir() / "never";
    const Result r = Shell(Dir(), M3p() + " study " + Profile() + " --out " + out.string() + " " + c.options);
    EXPECT_EQ(r.code, 2) << c.options << ": " << r.out << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.options << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << c.options << ": one line, got " << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.options << ": nothing may be written";
  }
  // The profile is checked as `m3p study` checks it.
  Result r = Shell(Dir(), M3p() + " study " + bad_profile + " --slurm --dry-run --out " + (Dir() / "never").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(bad_profile + ": planners[1]"), std::string::npos) << r.err;
  // An output folder that cannot go into #SBATCH lines.
  r = Shell(Dir(),
            M3p() + " study " + Profile() + " --slurm --dry-run --out '" + (Dir() / "with space").string() + "'");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--out: expected a folder path of letters"), std::string::npos) << r.err;
  // No sbatch on PATH (a dry run does not need it).
  r = Shell(Dir(),
            "env PATH=/nonexistent " + M3p() + " study " + Profile() + " --slurm --out " + (Dir() / "never").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("sbatch: not found on PATH: --slurm submits with Slurm's sbatch and squeue"), std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(Dir() / "never"));
  // A folder holding a study that was not submitted to Slurm is not taken over.
  const fs::path local = Dir() / "local";
  fs::create_directories(local);
  std::ofstream(local / "results.db") << "";
  r = Shell(Dir(), M3p() + " study " + Profile() + " --slurm --dry-run --out " + local.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("holds a study that was not submitted with --slurm"), std::string::npos) << r.err;
}

}  // namespace
