// m3p_bench: the Google Benchmark micro-benchmarks of m3p's hot paths (see profiles/PROFILING.md).
//
// This file holds main() and the shared, lazily built inputs of every benchmark: the six_corridor
// scenario, its RecoveryWorld (collision map, models, sensor, uniqueness graph) and the 6-mode belief
// that Algorithm 1 produces at the kidnap pose. Everything is a function of the scenario and the seed
// (1, or the environment variable M3P_BENCH_SEED), so two runs time exactly the same work. Inputs are
// built once, on first use, outside every timed loop.
//
// The helpers are declared in bench_support.hpp.

#include <benchmark/benchmark.h>
#include <sys/stat.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "bench_support.hpp"
#include "m3p/belief/initial_belief.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/planner_config.hpp"
#include "m3p/sim/recovery.hpp"

namespace m3p_bench {

std::uint64_t Seed() {
  static const std::uint64_t seed = [] {
    const char* env = std::getenv("M3P_BENCH_SEED");
    return env != nullptr && *env != '\0' ? std::strtoull(env, nullptr, 10) : std::uint64_t{1};
  }();
  return seed;
}

const m3p::Scenario& SixCorridor() {
  static const m3p::Scenario scenario = m3p::LoadScenario("six_corridor");
  return scenario;
}

const m3p::PlannerConfig& Config() {
  static const m3p::PlannerConfig config;
  return config;
}

const m3p::RecoveryWorld& World() {
  static const m3p::RecoveryWorld world(SixCorridor(), Config(), Seed());
  return world;
}

m3p::Pose KidnapPose() { return *SixCorridor().kidnap; }

// The sensing of Algorithm 1 exactly as RunRecovery does it: noisy observations of the robot standing
// at the kidnap pose, stream (seed, kInitialSensing, iteration).
m3p::SenseFn KidnapSense() {
  return [](int iteration, std::vector<m3p::LandmarkObservation>* z) {
    m3p::Rng rng(Seed(), m3p::StreamPurpose::kInitialSensing, {static_cast<std::uint64_t>(iteration)});
    World().sensor().ObserveNoisy(KidnapPose(), rng, z);
  };
}

const m3p::GaussianMixture& KidnapBelief() {
  static const m3p::GaussianMixture belief = [] {
    const m3p::RecoveryWorld& w = World();
    const m3p::PlannerConfig& c = Config();
    return m3p::GenerateInitialBelief(w.map(), SixCorridor().robot_radius_m, w.sensor(), w.motion(), c.gmm,
                                      c.initial_belief, Seed(), KidnapSense())
        .belief;
  }();
  return belief;
}

std::size_t KidnapModeIndex() {
  static const std::size_t index = [] {
    const m3p::GaussianMixture& b = KidnapBelief();
    std::size_t best = 0;
    double best_d = 1e300;
    for (std::size_t i = 0; i < b.size(); ++i) {
      const double d = (m3p::Position(b[i].g.mean) - m3p::Position(KidnapPose())).norm();
      if (d < best_d) {
        best_d = d;
        best = i;
      }
    }
    return best;
  }();
  return index;
}

const m3p::Executor& ExecutorFor(int threads) {
  static std::mutex mutex;
  static std::map<int, std::unique_ptr<m3p::Executor>> executors;
  const std::lock_guard<std::mutex> lock(mutex);
  std::unique_ptr<m3p::Executor>& e = executors[threads];
  if (!e) e = std::make_unique<m3p::TbbExecutor>(threads);
  return *e;
}

}  // namespace m3p_bench

namespace {

// First line of a shell command's output, or "unknown" when it fails or prints nothing.
std::string CommandLine(const std::string& command) {
  std::FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return "unknown";
  std::array<char, 256> buffer{};
  std::string out;
  if (std::fgets(buffer.data(), static_cast<int>(buffer.size()), pipe) != nullptr) out = buffer.data();
  const int status = pclose(pipe);
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return status == 0 && !out.empty() ? out : "unknown";
}

// When the running executable was linked (UTC), or "unknown". The commit is read from the source tree at
// run time, so this is what tells a stale binary (linked before the last commit) from a fresh one.
std::string ExecutableLinkTime() {
  struct stat st {};
  if (stat("/proc/self/exe", &st) != 0) return "unknown";
  std::tm tm{};
  if (gmtime_r(&st.st_mtime, &tm) == nullptr) return "unknown";
  std::array<char, 32> text{};
  return std::strftime(text.data(), text.size(), "%Y-%m-%dT%H:%M:%SZ", &tm) > 0 ? std::string(text.data()) : "unknown";
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;

  const std::string src = M3P_SOURCE_DIR;
  const std::string commit = CommandLine("git -C '" + src + "' rev-parse --short HEAD 2>/dev/null");
  // A dirty tree means the numbers belong to uncommitted code: say so next to the commit.
  std::string dirty = "unknown";
  if (commit != "unknown") {
    const std::string changed =
        CommandLine("git -C '" + src + "' status --porcelain --untracked-files=no 2>/dev/null | head -c1 | wc -c");
    dirty = changed == "0" ? "no" : changed == "1" ? "yes" : "unknown";
  }
  benchmark::AddCustomContext("m3p_scenario", "six_corridor");
  benchmark::AddCustomContext("m3p_seed", std::to_string(m3p_bench::Seed()));
  benchmark::AddCustomContext("m3p_git_commit", commit);
  benchmark::AddCustomContext("m3p_git_dirty", dirty);
  benchmark::AddCustomContext(
      "m3p_git_commit_time",
      commit == "unknown" ? "unknown" : CommandLine("git -C '" + src + "' log -1 --format=%cI 2>/dev/null"));
  benchmark::AddCustomContext("m3p_binary_linked", ExecutableLinkTime());
  benchmark::AddCustomContext("m3p_hardware_threads", std::to_string(std::thread::hardware_concurrency()));
  benchmark::AddCustomContext("m3p_tbb_default_threads", std::to_string(m3p::DefaultThreadCount()));
#ifdef NDEBUG
  benchmark::AddCustomContext("m3p_assertions", "off");
#else
  benchmark::AddCustomContext("m3p_assertions", "on (not a Release build: timings are not representative)");
#endif

  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
