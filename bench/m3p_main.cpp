// m3p: the command line. `m3p run` plays one kidnapped-robot recovery with NBM3P and reports it.
// Exit codes: 0 success, 1 internal error, 2 bad input (one line naming file, field and expectation).

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "m3p/common/error.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/scenario/scenario.hpp"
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
  bool quiet = false;

  CLI::App* run = app.add_subcommand("run", "Run one recovery from the scenario's kidnap pose");
  run->add_option("--scenario", scenario_name, "Built-in scenario name or path (.yaml, or the authors' .xml)")
      ->capture_default_str();
  run->add_option("--seed", seed, "Run seed: the episode is a function of it")->capture_default_str();
  run->add_option("--threads", threads, "Worker threads (0: all hardware threads)")->capture_default_str();
  run->add_option("--json", json_path, "Write the episode record as JSON to this file");
  run->add_option("--planner", planner, "Multi-modal planner: nbm3p or random")->capture_default_str();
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
    m3p::ValidateScenario(scenario, /*require_kidnap=*/true);
    m3p::PlannerConfig config;
    config.planner = planner;
    (void)m3p::MakeMultiModalPlanner(config);  // validates the name before any work

    const std::unique_ptr<m3p::Executor> executor = m3p::MakeExecutor(threads);
    const m3p::RecoveryRecord record = m3p::RunRecovery(scenario, config, seed, *executor);
    if (quiet) {
      std::cout << m3p::OneLineSummary(record) << '\n';
    } else {
      std::cout << m3p::RecoverySummary(record, scenario);
    }
    if (!json_path.empty()) WriteFileAtomically(json_path, m3p::RecoveryRecordToJson(record));
    return 0;
  } catch (const m3p::InputError& e) {
    std::cerr << "m3p: " << e.what() << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "m3p: internal error: " << e.what() << '\n';
    return 1;
  }
}
