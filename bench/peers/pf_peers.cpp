// m3p_pf_peers: m3p's particle filter and MRPT's Monte Carlo localization on the same episodes
// (issue 20). For each seed it runs one recovery of the scenario (the given planner, the kidnap pose
// of --kidnap for that seed), records the controls and observations the belief received, and replays
// them through: m3p's filter with the exact and the grid likelihood (which must agree bit for bit)
// and with the fast one (its own results: the pair cost linearised at the observations), and MRPT's filter with m3p's shared likelihood and with the textbook landmark likelihood
// (peers/mrpt_mcl.hpp says what MRPT can and cannot express). Every filter starts from the same
// initial particles and is judged by the shadow filter's rules. Prints per seed and a table; --json
// writes every result.
//
//   m3p_pf_peers --scenario six_corridor --kidnap random --first 6001 --count 50 --json peers.json
//   m3p_pf_peers ... --set pf.initial_kernel_m=0.02 --set pf.initial_kernel_rad=0.01   (m3p without annealing)

#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "episode_data.hpp"
#include "m3p/common/error.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/episode.hpp"
#include "m3p/sim/params.hpp"

namespace {

struct Totals {
  int trials = 0, localized = 0, correct = 0, wrong = 0, correct_at_end = 0;
  double correct_steps = 0.0, compute_s = 0.0, particle_updates = 0.0, updates = 0.0;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"m3p's particle filter and MRPT's Monte Carlo localization on the same episodes"};
  std::string scenario_name = "six_corridor", kidnap_text = "random", planner = "nbm3p", json_path;
  std::uint64_t first = 6001;
  int count = 10, threads = 1;
  app.add_option("--scenario", scenario_name, "scenario (built-in name or file)");
  app.add_option("--kidnap", kidnap_text, "paper, random, random_seeing or x,y,theta");
  app.add_option("--planner", planner, "the planner whose episode provides the data");
  app.add_option("--first", first, "first seed");
  app.add_option("--count", count, "number of seeds")->check(CLI::PositiveNumber);
  app.add_option("--threads", threads, "threads of the episode and of m3p's filter")->check(CLI::PositiveNumber);
  app.add_option("--json", json_path, "write every result here");
  bool without_mrpt = false;
  app.add_flag("--without-mrpt", without_mrpt, "replay through m3p's filter only (parameter studies)");
  std::vector<std::string> sets;
  app.add_option("--set", sets, "NAME=VALUE: a parameter of the configuration (repeatable; m3p params lists them)");
  CLI11_PARSE(app, argc, argv);
  try {
    m3p::PlannerConfig config = m3p::MakePlannerConfig(planner, {}, "command line", "--planner", "--set");
    // Set directly: the pf.* parameters configure the replayed filters, which the episode's planner
    // (on the mixture) does not read, so MakePlannerConfig would refuse them as inapplicable.
    for (const std::string& text : sets) {
      const std::size_t eq = text.find('=');
      if (eq == std::string::npos || eq == 0)
        throw m3p::InputError("command line", "--set", "expected NAME=VALUE, got '" + text + "'");
      m3p::SetPlannerParam(&config, text.substr(0, eq), text.substr(eq + 1), "command line", "--set");
    }
    const m3p::KidnapSpec kidnap = m3p::KidnapSpec::Parse(kidnap_text, "command line", "--kidnap");
    const m3p::Scenario loaded = m3p::LoadScenario(scenario_name);
    const std::unique_ptr<m3p::Executor> executor = m3p::MakeExecutor(threads);
    std::map<std::string, Totals> totals;
    std::vector<std::string> order;
    nlohmann::json out = nlohmann::json::array();
    std::vector<std::string> disagreements, fast_differs;
    std::printf("%-6s %-22s %-12s %-5s %-9s %-7s %-7s %-8s\n", "seed", "filter", "particles", "loc", "step", "correct",
                "at_end", "ns/part");
    for (int k = 0; k < count; ++k) {
      const std::uint64_t seed = first + static_cast<std::uint64_t>(k);
      const m3p::Scenario scenario = m3p::WithKidnap(loaded, kidnap, seed);
      const m3p::PlannerConfig effective = m3p::EffectiveConfig(scenario, config);
      const m3p::RecoveryWorld world(scenario, effective, seed);
      const m3p::EpisodeData data = m3p::RecordEpisode(world, effective, seed, *executor);
      std::vector<m3p::ReplayResult> results;
      results.push_back(m3p::ReplayOurs(world, effective, data, m3p::ParticleLikelihoodKind::kExact, seed, *executor));
      results.push_back(m3p::ReplayOurs(world, effective, data, m3p::ParticleLikelihoodKind::kGrid, seed, *executor));
      results.push_back(m3p::ReplayOurs(world, effective, data, m3p::ParticleLikelihoodKind::kFast, seed, *executor));
      if (!without_mrpt) {
        results.push_back(m3p::ReplayMrpt(world, effective, data, m3p::MrptLikelihood::kShared, seed));
        results.push_back(m3p::ReplayMrpt(world, effective, data, m3p::MrptLikelihood::kTextbook, seed));
      }
      if (results[0].localized != results[1].localized || results[0].localized_step != results[1].localized_step ||
          results[0].correct != results[1].correct)
        throw m3p::InvariantError("m3p_pf_peers: the exact and the grid likelihood disagree on seed " +
                                  std::to_string(seed));
      for (const m3p::ReplayResult& r : results) {
        if (!totals.count(r.filter)) order.push_back(r.filter);
        Totals& t = totals[r.filter];
        ++t.trials;
        t.localized += r.localized;
        t.correct += r.correct;
        t.wrong += r.localized && !r.correct;
        t.correct_at_end += r.correct_at_end;
        if (r.correct) t.correct_steps += r.localized_step;
        t.compute_s += r.compute_s;
        t.particle_updates += r.particle_updates;
        t.updates += r.updates;
        std::printf("%-6llu %-22s %-12.0f %-5s %-9d %-7s %-7s %-8.0f\n", static_cast<unsigned long long>(seed),
                    r.filter.c_str(), r.mean_particles(), r.localized ? "yes" : "no", r.localized_step,
                    r.correct ? "yes" : "no", r.correct_at_end ? "yes" : "no", r.ns_per_particle());
        out.push_back({{"seed", seed},
                       {"scenario", scenario_name},
                       {"kidnap", kidnap.Label()},
                       {"episode_steps", data.record.steps},
                       {"episode_correct", data.record.correct},
                       {"filter", r.filter},
                       {"initial_particles", r.initial_particles},
                       {"mean_particles", r.mean_particles()},
                       {"updates", r.updates},
                       {"localized", r.localized},
                       {"localized_step", r.localized_step},
                       {"correct", r.correct},
                       {"converged_at_end", r.converged_at_end},
                       {"correct_at_end", r.correct_at_end},
                       {"compute_s", r.compute_s},
                       {"ns_per_particle", r.ns_per_particle()}});
      }
      // results: m3p exact, grid, fast, then MRPT shared and textbook.
      constexpr std::size_t kGrid = 1, kFast = 2, kMrptShared = 3;
      if (!without_mrpt &&
          (results[0].correct != results[kMrptShared].correct || results[0].localized != results[kMrptShared].localized))
        disagreements.push_back(std::to_string(seed));
      if (results[kGrid].correct != results[kFast].correct || results[kGrid].localized != results[kFast].localized)
        fast_differs.push_back(std::to_string(seed));
      std::fflush(stdout);
    }
    std::printf("\n| filter | trials | localized | correct | wrong | correct at the end | mean step of a correct "
                "convergence | particles per update (mean) | ns per particle update |\n|---|---|---|---|---|---|---|---|---|\n");
    for (const std::string& name : order) {
      const Totals& t = totals[name];
      std::printf("| %s | %d | %d | %d | %d | %d | %.1f | %.0f | %.0f |\n", name.c_str(), t.trials, t.localized, t.correct,
                  t.wrong, t.correct_at_end, t.correct > 0 ? t.correct_steps / t.correct : 0.0,
                  t.updates > 0 ? t.particle_updates / t.updates : 0.0,
                  t.particle_updates > 0 ? t.compute_s * 1e9 / t.particle_updates : 0.0);
    }
    std::printf("\nseeds where MRPT (shared) and m3p disagree on localized/correct: %s\n",
                disagreements.empty() ? "none" : "");
    for (const std::string& s : disagreements) std::printf("  %s\n", s.c_str());
    std::printf("seeds where m3p's fast and grid likelihoods differ on localized/correct: %s\n",
                fast_differs.empty() ? "none" : "");
    for (const std::string& s : fast_differs) std::printf("  %s\n", s.c_str());
    if (!json_path.empty()) {
      std::ofstream f(json_path);
      f << out.dump(1) << "\n";
      if (!f) throw m3p::InputError(json_path, "--json", "a writable file");
    }
  } catch (const m3p::InputError& e) {
    std::fprintf(stderr, "m3p_pf_peers: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "m3p_pf_peers: internal error: %s\n", e.what());
    return 1;
  }
  return 0;
}
