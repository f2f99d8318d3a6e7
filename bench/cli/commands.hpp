#pragma once
// The subcommands of `m3p`, one function pair each: Add* declares the options on the CLI11 app,
// Run* runs the command after parsing. Commands are thin: they turn options into library calls
// (core/, bench/study, bench/store) and print. Exit codes: 0 success, 1 internal error, 2 bad input
// (a damaged results database and a full disk included; bench/cli/main.cpp).

#include <CLI/CLI.hpp>
#include <cstdint>
#include <memory>
#include <string>

namespace m3p::cli {

struct RunOptions;
struct StudyOptions;
struct DbOptions;

/// The options live in the returned object, which must outlive parsing and the Run* call.
std::shared_ptr<RunOptions> AddRunCommand(CLI::App* app);
/// `m3p profile`: run's options, the episode traced on 1 and on T threads (study/trace_profile.hpp).
std::shared_ptr<RunOptions> AddProfileCommand(CLI::App* app);
bool RunCommandParsed(const RunOptions& options);
/// run and profile
int RunRunCommand(const RunOptions& options);

/// The options live in the returned object, which must outlive parsing and the Run* call.
std::shared_ptr<StudyOptions> AddStudyCommands(CLI::App* app);
/// study, studies
int RunStudyCommands(const StudyOptions& options);
bool StudyCommandParsed(const StudyOptions& options);

/// The options live in the returned object, which must outlive parsing and the Run* call.
std::shared_ptr<DbOptions> AddDbCommands(CLI::App* app);
/// merge, export, report
int RunDbCommands(const DbOptions& options);
bool DbCommandParsed(const DbOptions& options);

/// The most worker threads a command accepts (`run --threads`, `study --threads`, `--jobs`).
inline constexpr int kMaxThreads = 1024;

/// A seed option: an integer in [0, 2^64 - 1] written with digits only; anything else (a sign, a value
/// beyond 2^64 - 1, an empty string) is an InputError naming `option`.
std::uint64_t ParseSeed(const std::string& text, const std::string& option);

/// The command line as one string, for the records.
std::string CommandLine(int argc, char** argv);
extern std::string g_command_line;

/// Runs the study report script (reports/study_report.py) on `db` into `out_dir`; returns its exit code.
int MakeReport(const std::string& db, const std::string& out_dir, bool quiet);

}  // namespace m3p::cli
