// m3p: the command line.
//   m3p run        one episode (the paper's full mission, or with --mission recover one recovery)
//   m3p study      seeded trials of every planner into a results database, with a report
//   m3p studies    the built-in study profiles
//   m3p merge / export / report    results databases: join shards, OMPL's benchmark log, the report
//   m3p scenarios / params         what m3p has: built-in scenarios, planner parameters and presets
// Exit codes: 0 success, 1 internal error, 2 bad input (one line naming file, field and expectation).

#include <CLI/CLI.hpp>
#include <iostream>
#include <set>
#include <string>

#include "cli/commands.hpp"
#include "m3p/common/error.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/params.hpp"

int main(int argc, char** argv) {
  m3p::cli::g_command_line = m3p::cli::CommandLine(argc, argv);
  CLI::App app{"m3p: plans, benchmarks and profiles multi-modal motion planning (NBM3P) for a kidnapped robot"};
  app.require_subcommand(1);

  const auto run = m3p::cli::AddRunCommand(&app);
  const auto study = m3p::cli::AddStudyCommands(&app);
  const auto db = m3p::cli::AddDbCommands(&app);
  CLI::App* scenarios = app.add_subcommand("scenarios", "List the built-in scenarios");
  CLI::App* params =
      app.add_subcommand("params", "List every planner parameter (name, default, unit, range) and the planner presets");

  // An unknown command is named, rather than CLI11's "A subcommand is required".
  if (argc > 1 && argv[1][0] != '-') {
    std::set<std::string> known;
    for (const CLI::App* sub : app.get_subcommands({})) known.insert(sub->get_name());
    if (!known.count(argv[1])) {
      std::string list;
      for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
      std::cerr << "m3p: unknown command '" << argv[1] << "' (expected one of " << list << "; see m3p --help)\n";
      return 2;
    }
  }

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
    if (scenarios->parsed()) {
      for (const std::string& n : m3p::BuiltinScenarioNames()) std::cout << n << '\n';
      return 0;
    }
    if (params->parsed()) {
      std::cout << "Planner parameters (set them with m3p run --set NAME=VALUE, or in a study profile's `set`):\n\n"
                << m3p::ParamsMarkdownTable() << "\nPlanner presets (m3p run --planner NAME; a study's planners):\n\n";
      for (const m3p::PlannerPreset& p : m3p::PlannerPresets()) {
        std::cout << "- " << p.name << ": " << p.doc;
        for (const auto& [k, v] : p.overrides) std::cout << " [" << k << "=" << v << "]";
        std::cout << '\n';
      }
      return 0;
    }
    if (m3p::cli::StudyCommandParsed(*study)) return m3p::cli::RunStudyCommands(*study);
    if (m3p::cli::DbCommandParsed(*db)) return m3p::cli::RunDbCommands(*db);
    return m3p::cli::RunRunCommand(*run);
  } catch (const m3p::InputError& e) {
    std::cerr << "m3p: " << e.what() << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "m3p: internal error: " << e.what() << '\n';
    return 1;
  }
}
