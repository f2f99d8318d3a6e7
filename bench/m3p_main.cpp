// m3p: the command line. `m3p run` plays the paper's mission (FIRM, kidnapping, NBM3P recovery,
// FIRM to the goal) or, with --mission recover, one kidnapped-robot recovery, and reports it.
// Exit codes: 0 success, 1 internal error, 2 bad input (one line naming file, field and expectation).

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>

#include "m3p/common/error.hpp"
#include "m3p/firm/firm.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/render/episode_renderer.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/mission.hpp"
#include "m3p/sim/record_json.hpp"
#include "m3p/sim/recovery.hpp"
#include "report_text.hpp"

namespace {

// Writes `text` to `path` atomically (temporary file, then rename), so an existing file is never
// left half-written.
void WriteFileAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw m3p::InputError(path, "", "cannot write here (check that the directory exists)");
    out << text << '\n';
    if (!out.flush()) throw m3p::InputError(path, "", "write failed");
  }
  std::filesystem::rename(tmp, path);
}

// Fails early (before any compute) when the JSON output cannot be created.
void CheckWritable(const std::string& path) {
  const std::filesystem::path p(path);
  const std::filesystem::path dir = p.has_parent_path() ? p.parent_path() : std::filesystem::path(".");
  if (!std::filesystem::is_directory(dir))
    throw m3p::InputError(path, "--json", "expected a path in an existing directory");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"m3p: multi-modal motion planning (NBM3P) for a kidnapped robot"};
  app.require_subcommand(1);

  std::string scenario_name = "six_corridor";
  std::uint64_t seed = 1;
  int threads = 0;
  std::string json_path;
  std::string planner = "nbm3p";
  std::string mission = "full";
  std::string render_dir;
  std::string roadmap_path;
  std::string save_roadmap_path;
  bool quiet = false;

  CLI::App* run = app.add_subcommand("run", "Run the mission (or, with --mission recover, one recovery)");
  run->add_option("--scenario", scenario_name, "Built-in scenario name or path (.yaml, or the authors' .xml)")
      ->capture_default_str();
  run->add_option("--seed", seed, "Run seed: the episode is a function of it")->capture_default_str();
  run->add_option("--threads", threads, "Worker threads (0: all hardware threads)")->capture_default_str();
  run->add_option("--json", json_path, "Write the episode record as JSON to this file");
  run->add_option("--planner", planner, "Multi-modal planner: nbm3p or random")->capture_default_str();
  run->add_option("--mission", mission,
                  "full: FIRM from start to goal with a kidnapping and an NBM3P recovery; recover: only the recovery "
                  "from the kidnap pose")
      ->check(CLI::IsMember({"full", "recover"}))
      ->capture_default_str();
  run->add_option("--render", render_dir, "Draw PNG pictures of the episode's stages into this directory");
  run->add_option("--roadmap", roadmap_path,
                  "Load the FIRM roadmap instead of building it: a file saved with --save-roadmap, or the authors' "
                  "FIRMRoadMap_*.xml");
  run->add_option("--save-roadmap", save_roadmap_path, "Save the FIRM roadmap (with edge statistics) to this file");
  run->add_flag("--quiet", quiet, "Print only the one-line result");

  CLI::App* list = app.add_subcommand("scenarios", "List the built-in scenarios");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "m3p: " << e.what() << " (see m3p --help)\n";
    return 2;
  }

  try {
    if (list->parsed()) {
      for (const std::string& n : m3p::BuiltinScenarioNames()) std::cout << n << '\n';
      return 0;
    }
    if (threads < 0) throw m3p::InputError("command line", "--threads", "expected a number >= 0");
    if (!json_path.empty()) CheckWritable(json_path);
    const m3p::Scenario scenario = m3p::LoadScenario(scenario_name);
    // LoadScenario has validated every field; both missions also need the kidnap pose.
    if (!scenario.kidnap) throw m3p::InputError(scenario.source, "kidnap", "missing (required to run a recovery)");
    m3p::PlannerConfig config;
    config.planner = planner;
    (void)m3p::MakeMultiModalPlanner(config);  // validates the name before any work

    if (!save_roadmap_path.empty()) CheckWritable(save_roadmap_path);
    const bool full = mission == "full";
    if (full && (!scenario.start || !scenario.goal))
      throw m3p::InputError(scenario.source, scenario.start ? "goal" : "start",
                            "the full mission needs a start and a goal (or run with --mission recover)");
    std::unique_ptr<m3p::EpisodeRenderer> renderer;
    if (!render_dir.empty()) renderer = std::make_unique<m3p::EpisodeRenderer>(scenario, render_dir);

    const std::unique_ptr<m3p::Executor> executor = m3p::MakeExecutor(threads);
    const m3p::RecoveryWorld world(scenario, config, seed);
    std::string json;
    if (full) {
      const m3p::FirmParams firm;
      std::optional<m3p::FirmRoadmap> loaded;
      if (!roadmap_path.empty()) loaded = m3p::LoadFirmRoadmapFor(roadmap_path, scenario);
      m3p::FirmRoadmap roadmap_out;
      const m3p::MissionRecord record = m3p::RunMission(world, config, firm, m3p::MissionParams{}, seed, *executor,
                                                        renderer.get(), loaded ? &*loaded : nullptr, &roadmap_out);
      std::cout << (quiet ? m3p::OneLineSummary(record) + "\n" : m3p::MissionSummary(record, scenario));
      if (!save_roadmap_path.empty()) m3p::SaveFirmRoadmap(roadmap_out, save_roadmap_path, scenario);
      json = m3p::MissionRecordToJson(record);
    } else {
      m3p::GaussianMixture belief;
      m3p::RobotState robot{*scenario.kidnap, 0};
      const m3p::RecoveryRecord record =
          m3p::Recover(world, config, seed, *executor, renderer.get(), &robot, config.execution.max_steps, &belief);
      if (renderer) renderer->OnRecoveryEnd(record, &belief);
      std::cout << (quiet ? m3p::OneLineSummary(record) + "\n" : m3p::RecoverySummary(record, scenario));
      json = m3p::RecoveryRecordToJson(record);
    }
    if (renderer && !quiet) {
      std::cout << "Pictures:";
      for (const std::string& p : renderer->written()) std::cout << ' ' << p;
      std::cout << '\n';
    }
    if (!json_path.empty()) WriteFileAtomically(json_path, json);
    return 0;
  } catch (const m3p::InputError& e) {
    std::cerr << "m3p: " << e.what() << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "m3p: internal error: " << e.what() << '\n';
    return 1;
  }
}
