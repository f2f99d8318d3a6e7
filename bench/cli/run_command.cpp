// `m3p run`: one episode, the paper's mission (FIRM, kidnapping, NBM3P recovery, FIRM to the goal)
// or, with --mission recover, one kidnapped-robot recovery; the same RunEpisode() a study's trials
// call.

#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <memory>
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "study/trace_profile.hpp"
#include "cli/report_text.hpp"
#include "m3p/common/error.hpp"
#include "m3p/common/output_file.hpp"
#include "m3p/common/trace.hpp"
#include "m3p/firm/firm.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/render/episode_renderer.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/episode.hpp"
#include "m3p/sim/params.hpp"

namespace m3p::cli {

std::string g_command_line;

struct RunOptions {
  CLI::App* command = nullptr;
  std::string scenario = "six_corridor";
  std::string seed = "1";  ///< parsed by ParseSeed: CLI11 would wrap -1 and 2^64 into other seeds
  int threads = 0;
  std::string json_path;
  std::string planner = "nbm3p";
  std::vector<std::string> sets;
  std::string post_process;
  std::string kidnap = "paper";
  std::string mission = "full";
  std::string render_dir;
  std::string roadmap_path;
  std::string save_roadmap_path;
  std::string trace_path;
  bool quiet = false;
  bool profile = false;  ///< `m3p profile`: the episode on 1 and on T threads, traced, and its phases
  int top_spans = 10;
};

std::string CommandLine(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) s += (i ? " " : "") + std::string(argv[i]);
  return s;
}

namespace {

void DeclareRunOptions(CLI::App* run, RunOptions* o) {
  o->command = run;
  run->add_option("--scenario", o->scenario,
                  "Built-in scenario name, generated world, or path (.yaml, or the authors' .xml)")
      ->capture_default_str();
  run->add_option("--seed", o->seed, "Run seed: the episode is a function of it")->capture_default_str();
  run->add_option("--threads", o->threads,
                  "Worker threads (0: all hardware threads; at most " + std::to_string(kMaxThreads) + ")")
      ->capture_default_str();
  run->add_option("--json", o->json_path, "Write the episode record as JSON to this file");
  run->add_option("--planner", o->planner, "Planner preset (m3p params lists them): nbm3p, random, ...")
      ->capture_default_str();
  run->add_option("--set", o->sets, "Set a planner parameter, NAME=VALUE (repeatable; m3p params lists them)");
  run->add_option("--post-process", o->post_process,
                  "Path post-processing: shortcut, none, ... (= --set post_process=NAME)");
  run->add_option("--kidnap", o->kidnap,
                  "Where the robot is put: paper (the scenario's pose), random, random_seeing, or x,y,theta")
      ->capture_default_str();
  run->add_option("--mission", o->mission,
                  "full: FIRM from start to goal with a kidnapping and an NBM3P recovery; recover: only the recovery "
                  "from the kidnap pose")
      ->check(CLI::IsMember({"full", "recover"}))
      ->capture_default_str();
  run->add_option("--render", o->render_dir, "Draw PNG pictures of the episode's stages into this directory");
  run->add_option("--roadmap", o->roadmap_path,
                  "Load the FIRM roadmap instead of building it: a file saved with --save-roadmap, or the authors' "
                  "FIRMRoadMap_*.xml");
  run->add_option("--save-roadmap", o->save_roadmap_path, "Save the FIRM roadmap (with edge statistics) to this file");
  run->add_option("--trace", o->trace_path,
                  "Write a task trace of the episode to this file: Chrome trace-event JSON (chrome://tracing, "
                  "Perfetto, speedscope), one span per phase and per task on the thread that ran it");
  run->add_flag("--quiet", o->quiet, "Print only the one-line result");
}

}  // namespace

std::shared_ptr<RunOptions> AddRunCommand(CLI::App* app) {
  auto o = std::make_shared<RunOptions>();
  DeclareRunOptions(app->add_subcommand("run", "Run the mission (or, with --mission recover, one recovery)"), o.get());
  return o;
}

std::shared_ptr<RunOptions> AddProfileCommand(CLI::App* app) {
  auto o = std::make_shared<RunOptions>();
  o->profile = true;
  CLI::App* cmd = app->add_subcommand(
      "profile",
      "Profile an episode (the options of run): it runs traced on 1 thread and on --threads T, then prints per "
      "phase its work (the 1-thread time), span (critical path of its tasks), parallelism (work / span), the "
      "speed-up achieved on T threads and the bound min(P, parallelism), and the hottest spans; --trace writes "
      "the T-thread trace");
  DeclareRunOptions(cmd, o.get());
  cmd->add_option("--top", o->top_spans, "Hottest spans to list")->capture_default_str();
  return o;
}

bool RunCommandParsed(const RunOptions& o) { return o.command && o.command->parsed(); }

std::uint64_t ParseSeed(const std::string& text, const std::string& option) {
  std::uint64_t seed = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, seed);
  // Digits only: no sign (from_chars takes none for unsigned, but "-1" must not become 2^64 - 1), no
  // spaces, nothing after the number, and no value beyond 2^64 - 1 (not saturated into another seed).
  const bool digits =
      !text.empty() && std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!digits || ec != std::errc() || ptr != end)
    throw InputError("command line", option,
                     "expected an integer in [0, 18446744073709551615], got '" + text + "'" +
                         (digits && ec == std::errc::result_out_of_range ? " (too large)" : ""));
  return seed;
}

namespace {

// The record without what measures time (keys ending in _s) or where it ran.
std::string TimingFree(const std::string& record) {
  nlohmann::json j = nlohmann::json::parse(record);
  std::function<void(nlohmann::json*)> strip = [&](nlohmann::json* x) {
    if (x->is_object()) {
      for (auto it = x->begin(); it != x->end();) {
        const std::string& k = it.key();
        if ((k.size() > 2 && k.compare(k.size() - 2, 2, "_s") == 0) || k == "threads") {
          it = x->erase(it);
        } else {
          strip(&it.value());
          ++it;
        }
      }
    } else if (x->is_array()) {
      for (nlohmann::json& y : *x) strip(&y);
    }
  };
  strip(&j);
  return j.dump();
}

void WriteTrace(const std::string& path, const std::vector<trace::Event>& events, const std::string& scenario,
                const std::string& planner, std::uint64_t seed, int threads) {
  std::string meta = "{\"scenario\":\"";
  for (char c : scenario) {
    if (c == '"' || c == '\\') meta += '\\';
    meta += c;
  }
  meta += "\",\"planner\":\"" + planner + "\",\"seed\":" + std::to_string(seed) +
          ",\"threads\":" + std::to_string(threads) + ",\"command\":\"m3p\"}";
  WriteFileAtomically(path, trace::ToChromeJson(events, meta), "--trace");
}

}  // namespace

int RunRunCommand(const RunOptions& o) {
  const std::uint64_t seed = ParseSeed(o.seed, "--seed");
  // Refused rather than capped: a thread count is part of what a run reports, so it is never changed
  // silently (results are identical for any count; more threads than cores only oversubscribe).
  if (o.threads < 0 || o.threads > kMaxThreads)
    throw InputError("command line", "--threads",
                     "expected 0 (all hardware threads) or a number in [1, " + std::to_string(kMaxThreads) + "], got " +
                         std::to_string(o.threads));
  // Every output is checked before any work, so that a run is never lost to a path it cannot write.
  if (!o.json_path.empty()) CheckOutputFile(o.json_path, "--json");
  if (!o.trace_path.empty()) CheckOutputFile(o.trace_path, "--trace");
  if (!o.save_roadmap_path.empty()) CheckOutputFile(o.save_roadmap_path, "--save-roadmap");
  if (!o.render_dir.empty()) CheckOutputDirectory(o.render_dir, "--render");
  const MissionKind mission = ParseMissionKind(o.mission, "command line", "--mission");
  if (mission == MissionKind::kRecover && (!o.roadmap_path.empty() || !o.save_roadmap_path.empty()))
    throw InputError("command line", o.roadmap_path.empty() ? "--save-roadmap" : "--roadmap",
                     "only the full mission uses a FIRM roadmap (drop it, or run with --mission full)");

  std::vector<std::pair<std::string, std::string>> overrides;
  if (!o.post_process.empty()) overrides.emplace_back("post_process", o.post_process);
  for (const std::string& s : o.sets) {
    const std::size_t eq = s.find('=');
    if (eq == std::string::npos || eq == 0)
      throw InputError("command line", "--set", "expected NAME=VALUE, got '" + s + "'");
    overrides.emplace_back(s.substr(0, eq), s.substr(eq + 1));
  }
  const PlannerConfig config = MakePlannerConfig(o.planner, overrides, "command line", "--planner", "--set");
  const KidnapSpec kidnap = KidnapSpec::Parse(o.kidnap, "command line", "--kidnap");

  const Scenario loaded = LoadScenario(o.scenario);
  if (kidnap.kind == KidnapSpec::Kind::kScenario && !loaded.kidnap)
    throw InputError(loaded.source, "kidnap", "missing (required to run a recovery; or pass --kidnap random)");
  const Scenario scenario = WithKidnap(loaded, kidnap, seed);
  if (mission == MissionKind::kFull && (!scenario.start || !scenario.goal))
    throw InputError(scenario.source, scenario.start ? "goal" : "start",
                     "the full mission needs a start and a goal (or run with --mission recover)");
  std::optional<FirmRoadmap> roadmap;
  if (!o.roadmap_path.empty()) roadmap = LoadFirmRoadmapFor(o.roadmap_path, scenario);
  // Created once every input is known to be good.
  std::unique_ptr<EpisodeRenderer> renderer;
  if (!o.render_dir.empty()) renderer = std::make_unique<EpisodeRenderer>(scenario, o.render_dir);

  const std::unique_ptr<Executor> executor = MakeExecutor(o.threads);
  const RecoveryWorld world(scenario, config, seed);
  GaussianMixture belief;
  FirmRoadmap offline;
  EpisodeOptions options;
  options.observer = renderer.get();
  options.roadmap = roadmap ? &*roadmap : nullptr;
  options.offline_roadmap = &offline;
  options.final_belief = &belief;
  std::vector<trace::Event> one_thread;
  std::string reference_json;
  if (o.profile) {
    // The reference: the same episode on one thread, traced (no observer: pictures are the T-thread run's).
    const std::unique_ptr<Executor> serial = study::MakeChunkedSerialExecutor();
    EpisodeOptions quiet = options;
    quiet.observer = nullptr;
    FirmRoadmap unused;
    GaussianMixture unused_belief;
    quiet.offline_roadmap = &unused;
    quiet.final_belief = &unused_belief;
    trace::Start();
    const EpisodeResult reference = RunEpisode(world, config, mission, seed, *serial, quiet);
    one_thread = trace::Stop();
    reference_json = TimingFree(EpisodeResultToJson(reference, -1));
  }
  if (!o.trace_path.empty() || o.profile) trace::Start();
  const EpisodeResult result = RunEpisode(world, config, mission, seed, *executor, options);
  std::vector<trace::Event> events;
  if (!o.trace_path.empty() || o.profile) events = trace::Stop();
  if (o.profile) {
    std::cout << "m3p profile: " << scenario.name << ", planner " << config.planner << ", seed " << seed << ", "
              << executor->NumThreads() << " thread(s) against 1, " << one_thread.size() << " and " << events.size()
              << " spans; the same result on both: "
              << (TimingFree(EpisodeResultToJson(result, -1)) == reference_json ? "yes" : "NO (a determinism bug)")
              << "\n\n"
              << study::ProfileTable(study::ProfilePhases(one_thread, events), executor->NumThreads(), o.top_spans, events);
    if (!o.json_path.empty()) WriteFileAtomically(o.json_path, EpisodeResultToJson(result) + "\n", "--json");
    if (!o.trace_path.empty()) WriteTrace(o.trace_path, events, scenario.name, config.planner, seed, executor->NumThreads());
    return 0;
  }
  if (mission == MissionKind::kFull) {
    std::cout << (o.quiet ? OneLineSummary(result.full) + "\n" : MissionSummary(result.full, scenario));
    if (!o.save_roadmap_path.empty()) SaveFirmRoadmap(offline, o.save_roadmap_path, scenario);
  } else {
    if (renderer) renderer->OnRecoveryEnd(result.recovery, &belief);
    std::cout << (o.quiet ? OneLineSummary(result.recovery) + "\n" : RecoverySummary(result.recovery, scenario));
  }
  if (renderer && !o.quiet) {
    std::cout << "Pictures:";
    for (const std::string& p : renderer->written()) std::cout << ' ' << p;
    std::cout << '\n';
  }
  if (!o.json_path.empty()) WriteFileAtomically(o.json_path, EpisodeResultToJson(result) + "\n", "--json");
  if (!o.trace_path.empty()) WriteTrace(o.trace_path, events, scenario.name, config.planner, seed, executor->NumThreads());
  return 0;
}

}  // namespace m3p::cli
