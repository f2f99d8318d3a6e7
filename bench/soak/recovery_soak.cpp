// m3p_soak: a soak benchmark (not a test). Runs many NBM3P recoveries in one process, each from a random
// kidnap pose, on one RecoveryWorld shared by all of them, and watches the resident memory: a leak or an
// ever-growing cache shows as a resident set that keeps growing with the number of recoveries; a crash
// ends the run. How to run it and the measured figures: profiles/HARDENING.md.
//
//   m3p_soak [--count 1000] [--scenario six_corridor] [--seed 1] [--threads 1] [--max-steps 1500]
//            [--kidnap random_seeing|random] [--worlds N]
//
// With --worlds N and a generated world KIND:S (office:10001, rooms:8) as the scenario, the recoveries
// cycle through the N worlds KIND:S .. KIND:S+N-1 (recovery i on world i mod N), each built once and
// kept: the unseen worlds of issue 23 (office:10001-, never used to tune) in one process.
//
// Recovery i runs with the seed seed + i from the kidnap pose a study draws for that seed
// (DrawKidnapPose, sim/episode.hpp: uniform over the free space, redrawn until a landmark is visible for
// random_seeing): the run is a function of its arguments. The step limit bounds each recovery (a pose
// that cannot be disambiguated would otherwise run for minutes); memory, not success, is measured.
// Output: one line per reported recovery (1, 10, 100, 200, ...), with the resident set (VmRSS), its peak
// (VmHWM), the localizations so far told apart (correct: within the tolerances of the true pose; wrong:
// one mode left, far from the truth, the worst failure) and the terminations, then a summary line that
// names the seeds of the wrong ones; exit status 0 when every recovery returned.

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "m3p/common/error.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/episode.hpp"
#include "m3p/sim/recovery.hpp"

namespace {

/// A field of /proc/self/status in kB (VmRSS: resident now, VmHWM: peak resident).
long StatusKb(const std::string& field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(field + ":", 0) == 0) return std::stol(line.substr(field.size() + 1));
  return -1;
}

double Mb(long kb) { return kb / 1024.0; }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"m3p_soak: many NBM3P recoveries from random kidnap poses in one process, watching memory"};
  int count = 1000;
  std::string scenario_name = "six_corridor";
  std::uint64_t seed = 1;
  int threads = 1;
  int max_steps = 1500;
  std::string kidnap = "random_seeing";
  int worlds = 1;
  app.add_option("--count", count, "Recoveries to run")->capture_default_str()->check(CLI::Range(1, 1000000));
  app.add_option("--scenario", scenario_name, "Built-in scenario name or path")->capture_default_str();
  app.add_option("--seed", seed, "Seed of the kidnap poses and of the recoveries")->capture_default_str();
  app.add_option("--threads", threads, "Worker threads (results do not depend on them)")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  app.add_option("--max-steps", max_steps, "Step limit of one recovery (0: the planner default, 6000)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000000));
  app.add_option("--kidnap", kidnap, "Kidnap poses as a study draws them: random_seeing or random")
      ->capture_default_str()
      ->check(CLI::IsMember({"random", "random_seeing"}));
  app.add_option("--worlds", worlds,
                 "Cycle through this many generated worlds from the scenario's (KIND:S .. KIND:S+N-1)")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  CLI11_PARSE(app, argc, argv);

  try {
    std::vector<std::string> names{scenario_name};
    if (worlds > 1) {
      const std::size_t colon = scenario_name.rfind(':');
      std::uint64_t first = 0;
      try {
        if (colon == std::string::npos) throw std::invalid_argument("no colon");
        std::size_t used = 0;
        first = std::stoull(scenario_name.substr(colon + 1), &used);
        if (used != scenario_name.size() - colon - 1) throw std::invalid_argument("trailing text");
      } catch (const std::exception&) {
        throw m3p::InputError("--scenario", "",
                              "expected a generated world KIND:SEED with --worlds, got '" + scenario_name + "'");
      }
      names.clear();
      for (int w = 0; w < worlds; ++w)
        names.push_back(scenario_name.substr(0, colon + 1) + std::to_string(first + static_cast<std::uint64_t>(w)));
    }
    m3p::PlannerConfig config;
    if (max_steps > 0) config.execution.max_steps = max_steps;
    const m3p::TbbExecutor executor(threads);
    std::vector<m3p::Scenario> scenarios;
    std::vector<std::unique_ptr<m3p::RecoveryWorld>> built;
    for (const std::string& name : names) {
      scenarios.push_back(m3p::LoadScenario(name));
    }
    for (const m3p::Scenario& s : scenarios) built.push_back(std::make_unique<m3p::RecoveryWorld>(s, config, seed));
    const m3p::Scenario& scenario = scenarios.front();

    const long rss_start_kb = StatusKb("VmRSS");
    const std::string where =
        worlds > 1 ? std::to_string(worlds) + " worlds " + names.front() + " .. " + names.back() : scenario.name;
    std::printf("m3p_soak: %d recoveries on %s from %s kidnap poses, seed %llu, %d threads, step limit %d\n", count,
                where.c_str(), kidnap.c_str(), static_cast<unsigned long long>(seed), threads,
                config.execution.max_steps);
    std::printf("%8s %10s %10s %10s %9s %8s %6s  %s\n", "recovery", "rss_MB", "peak_MB", "wall_s", "steps", "correct",
                "wrong", "terminations");
    std::printf("%8d %10.1f %10.1f %10.1f %9s %8s %6s  (world built)\n", 0, Mb(rss_start_kb), Mb(StatusKb("VmHWM")),
                0.0, "-", "-", "-");

    std::map<std::string, int> terminations;
    int correct = 0, wrong = 0, not_localized = 0;
    std::vector<std::uint64_t> wrong_seeds;
    long long steps = 0;
    long rss_first_kb = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < count; ++i) {
      const std::uint64_t episode_seed = seed + static_cast<std::uint64_t>(i);
      const std::size_t w = static_cast<std::size_t>(i) % built.size();
      m3p::RobotState robot{m3p::DrawKidnapPose(scenarios[w], episode_seed, kidnap == "random_seeing"), 0};
      const m3p::RecoveryRecord record =
          m3p::Recover(*built[w], config, episode_seed, executor, nullptr, &robot, config.execution.max_steps);
      ++terminations[record.termination];
      steps += record.steps;
      if (record.correct) ++correct;
      if (!record.localized) ++not_localized;
      if (record.wrong_localization) {
        ++wrong;
        wrong_seeds.push_back(episode_seed);
        if (worlds > 1) std::printf("wrong: seed %llu on %s\n", static_cast<unsigned long long>(episode_seed), names[w].c_str());
      }
      const int done = i + 1;
      if (done == 1) rss_first_kb = StatusKb("VmRSS");
      if (done == 1 || done == 10 || done % 100 == 0 || done == count) {
        std::string t;
        for (const auto& [name, n] : terminations) t += name + " " + std::to_string(n) + "  ";
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::printf("%8d %10.1f %10.1f %10.1f %9lld %8d %6d  %s\n", done, Mb(StatusKb("VmRSS")), Mb(StatusKb("VmHWM")),
                    wall, steps, correct, wrong, t.c_str());
        std::fflush(stdout);
      }
    }
    const long rss_end_kb = StatusKb("VmRSS");
    std::printf(
        "m3p_soak: resident %.1f MB after the world, %.1f MB after recovery 1, %.1f MB after recovery %d "
        "(%+.1f MB since recovery 1); peak %.1f MB\n",
        Mb(rss_start_kb), Mb(rss_first_kb), Mb(rss_end_kb), count, Mb(rss_end_kb - rss_first_kb),
        Mb(StatusKb("VmHWM")));
    std::string seeds;
    for (std::size_t k = 0; k < wrong_seeds.size() && k < 20; ++k) seeds += (k ? ", " : "") + std::to_string(wrong_seeds[k]);
    if (wrong_seeds.size() > 20) seeds += ", ...";
    // Correct and wrong exclude each other; a recovery that localized after a collision is neither.
    std::printf("m3p_soak: of %d recoveries, localized correctly %d, wrongly %d%s, after a collision %d, not "
                "localized %d\n",
                count, correct, wrong, wrong ? (" (seeds " + seeds + ")").c_str() : "",
                count - correct - wrong - not_localized, not_localized);
    return 0;
  } catch (const m3p::InputError& e) {
    std::fprintf(stderr, "m3p_soak: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "m3p_soak: internal error: %s\n", e.what());
    return 1;
  }
}
