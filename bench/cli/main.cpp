// m3p: the command line.
//   m3p run        one episode (the paper's full mission, or with --mission recover one recovery)
//   m3p profile    one episode traced on 1 and on T threads: work, span and parallelism per phase
//   m3p study      seeded trials of every planner into a results database, with a report
//   m3p studies    the built-in study profiles
//   m3p merge / export / report    results databases: join shards, OMPL's benchmark log, the report
//   m3p scenarios / params / columns   what m3p has: built-in scenarios, planners, beliefs, parameters and
//                  presets, the results database's trial columns
// Exit codes: 0 success, 1 internal error (m3p's own bug), 2 bad input (one line naming file, field and
// expectation) or a file or machine problem the user fixes: a results database that is not one, is
// damaged, unreadable or locked, a full disk; 128 + N when a study was stopped by signal N (130
// SIGINT, 143 SIGTERM).

#include <CLI/CLI.hpp>
#include <iostream>
#include <optional>
#include <set>
#include <string>

#include "cli/commands.hpp"
#include "m3p/common/error.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/params.hpp"
#include "m3p/sim/registry.hpp"
#include "store/sqlite.hpp"
#include "store/trial_columns.hpp"

int main(int argc, char** argv) {
  m3p::cli::g_command_line = m3p::cli::CommandLine(argc, argv);
  CLI::App app{"m3p: plans, benchmarks and profiles multi-modal motion planning (NBM3P) for a kidnapped robot"};
  app.require_subcommand(1);

  const auto run = m3p::cli::AddRunCommand(&app);
  const auto profile = m3p::cli::AddProfileCommand(&app);
  const auto study = m3p::cli::AddStudyCommands(&app);
  const auto db = m3p::cli::AddDbCommands(&app);
  CLI::App* scenarios = app.add_subcommand("scenarios", "List the built-in scenarios");
  CLI::App* params = app.add_subcommand(
      "params", "List the registered planners and beliefs, every parameter (default, unit, range, what reads it) and the presets");
  CLI::App* columns = app.add_subcommand("columns", "List the typed columns of a results database's trials table");
  bool columns_markdown = false;
  columns->add_flag("--markdown", columns_markdown, "as the Markdown table of profiles/STUDIES.md");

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
    if (columns->parsed()) {
      if (columns_markdown) {
        std::cout << m3p::store::TrialColumnsMarkdown();
      } else {
        for (const m3p::store::TrialColumn& c : m3p::store::TrialColumns())
          std::cout << c.name << '\t' << c.type << '\t' << c.unit << '\t' << c.doc << '\n';
      }
      return 0;
    }
    if (params->parsed()) {
      std::cout << "Planners (a preset names one; m3p run --set planner=NAME):\n\n";
      for (const m3p::PlannerRegistration& p : m3p::RegisteredPlanners())
        std::cout << "- " << p.name << ": " << p.doc << " (" << p.reference << ")\n";
      std::cout << "\nBeliefs (--set belief=NAME):\n\n";
      for (const m3p::BeliefRegistration& b : m3p::RegisteredBeliefs()) std::cout << "- " << b.name << ": " << b.doc << '\n';
      std::cout << "\nPlanner parameters (set them with m3p run --set NAME=VALUE, or in a study profile's `set`):\n\n"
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
    if (m3p::cli::RunCommandParsed(*profile)) return m3p::cli::RunRunCommand(*profile);
    return m3p::cli::RunRunCommand(*run);
  } catch (const m3p::InputError& e) {
    std::cerr << "m3p: " << e.what() << '\n';
    return 2;
  } catch (const m3p::store::SqliteError& e) {
    // The database file's fault or the machine's (store/sqlite.hpp), or else m3p's.
    if (const std::optional<std::string> line = m3p::store::DescribeFileProblem(e)) {
      std::cerr << "m3p: " << *line << '\n';
      return 2;
    }
    std::cerr << "m3p: internal error: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "m3p: internal error: " << e.what() << '\n';
    return 1;
  }
}
