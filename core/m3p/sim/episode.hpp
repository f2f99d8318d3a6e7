#pragma once
// One episode as a function of (scenario, planner configuration, mission, seed): the single entry
// point that `m3p run` and every trial of a study call, returning the same record.
//
//   mission "recover": Algorithm 1 at the scenario's kidnap pose, then NBM3P (sim/recovery.hpp);
//   mission "full":    the paper's section V: FIRM, the kidnapping, the recovery, FIRM to the goal
//                      (sim/mission.hpp).
//
// Kidnap poses: a study names them per trial (KidnapSpec); WithKidnap() returns the scenario with
// that pose, drawn for `random` from the stream (seed, kKidnap), so every planner of a study meets
// the same kidnap pose on the same seed.

#include <cstdint>
#include <optional>
#include <string>

#include "m3p/common/executor.hpp"
#include "m3p/firm/firm.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/mission.hpp"
#include "m3p/sim/planner_config.hpp"
#include "m3p/sim/recovery.hpp"

namespace m3p {

enum class MissionKind { kRecover, kFull };

/// "recover" / "full"; throws InputError(source, field) for anything else.
MissionKind ParseMissionKind(const std::string& text, const std::string& source, const std::string& field);
const char* MissionKindName(MissionKind kind);

/// Where the robot is put when it is kidnapped.
struct KidnapSpec {
  enum class Kind {
    kScenario,     ///< the scenario's own kidnap pose ("paper" for six_corridor)
    kPose,         ///< a given pose
    kRandom,       ///< uniform over the free space (robot disk + 0.05 m clear), uniform heading
    kRandomSeeing  ///< as kRandom, redrawn until at least one landmark is visible from the pose
  };
  Kind kind = Kind::kScenario;
  Pose pose = Pose::Zero();  ///< kPose

  /// "paper" (or "scenario"), "random", "random_seeing", or "x,y,theta" / [x, y, theta].
  static KidnapSpec Parse(const std::string& text, const std::string& source, const std::string& field);
  /// The canonical text Parse() reads back ("paper", "random", "pose(10,29,0)").
  std::string Label() const;
};

/// A uniformly drawn collision-free pose (robot radius + clearance_m), from the stream
/// (seed, kKidnap, {1}); `must_see_landmark` redraws until a landmark is visible. Throws InputError
/// when 100,000 draws find none (the scenario has no such free space).
Pose DrawKidnapPose(const Scenario& scenario, std::uint64_t seed, bool must_see_landmark, double clearance_m = 0.05);

/// The scenario with the kidnap pose of `spec` for this seed (the scenario itself for kScenario).
Scenario WithKidnap(const Scenario& scenario, const KidnapSpec& spec, std::uint64_t seed);

struct EpisodeResult {
  MissionKind mission = MissionKind::kRecover;
  RecoveryRecord recovery;  ///< the recovery (for a full mission: its recovery phase, also in mission.recovery)
  MissionRecord full;       ///< the full mission's record (kFull only)
};

struct EpisodeOptions {
  MissionObserver* observer = nullptr;      ///< pictures, logs
  const FirmRoadmap* roadmap = nullptr;     ///< full: a prebuilt or loaded roadmap instead of building one
  FirmRoadmap* offline_roadmap = nullptr;   ///< full: receives the roadmap before the localized belief joined
  GaussianMixture* final_belief = nullptr;  ///< recover: receives the belief at the end
  const RecoveryPlanner* planner = nullptr;  ///< decide with this planner instead of config.planner's (Recover)
};

/// Runs the episode. The world must have been built for (scenario, config, seed).
EpisodeResult RunEpisode(const RecoveryWorld& world, const PlannerConfig& config, MissionKind mission,
                         std::uint64_t seed, const Executor& executor, const EpisodeOptions& options = {});

/// The record as JSON (keys in README.md, "JSON output"): the recovery's record for kRecover, the
/// mission's (with the recovery's under "recovery") for kFull.
std::string EpisodeResultToJson(const EpisodeResult& result, int indent = 2);

}  // namespace m3p
