#pragma once
// An observer that draws an episode as PNG pictures in a directory, one per stage, so that a reader
// can set them beside the paper's figures 3-5:
//   01_roadmap.png        the world, the FIRM roadmap and the initial policy from S to G (fig. 3)
//   02_kidnap.png         the moment of kidnapping: where the robot was and where it is put (fig. 4)
//   03_replan_NN.png      at every NBM3P replan: the modes (mean, 3-sigma ellipse, weight), the
//                         candidate policies and the chosen one, the true robot (fig. 4b, 5)
//   04_localized.png      the localized belief joining the roadmap, and the new policy (fig. 6a)
//   05_complete.png       the completed path to the goal (fig. 6b)
// For a recovery-only run only 03_* and 05_complete.png are drawn.

#include <string>
#include <vector>

#include "m3p/render/painter.hpp"
#include "m3p/sim/mission.hpp"

namespace m3p {

class EpisodeRenderer final : public MissionObserver {
 public:
  /// Pictures go to `directory` (created if missing).
  EpisodeRenderer(const Scenario& scenario, std::string directory);

  void OnInitialPolicy(const FirmRoadmap& roadmap, const std::vector<int>& path, const Pose& truth) override;
  void OnFirmStep(int step, const Pose& truth, const Gaussian& estimate) override;
  void OnKidnap(int step, const Pose& before, const Pose& after, const Gaussian& estimate) override;
  void OnLost(int step, const Pose& truth, const Gaussian& estimate) override;
  void OnInitialBelief(const GaussianMixture& belief, const Pose& truth) override;
  void OnReplan(const GaussianMixture& belief, const std::vector<int>& targets,
                const std::vector<CandidatePolicy>& candidates, const PolicyChoice& choice,
                const ReplanRecord& record) override;
  void OnStep(int step, const Pose& truth, const GaussianMixture& belief) override;
  void OnRejoin(const FirmRoadmap& roadmap, int node, const std::vector<int>& path, const Pose& truth) override;
  void OnMissionEnd(const MissionRecord& record, const FirmRoadmap& roadmap) override;
  /// For recovery-only runs: the final picture.
  void OnRecoveryEnd(const RecoveryRecord& record, const GaussianMixture* belief);

  const std::vector<std::string>& written() const { return written_; }

 private:
  void Write(const std::string& name);
  void DrawStartGoal();

  const Scenario& scenario_;
  std::string dir_;
  Painter painter_;
  CollisionMap collision_map_;
  std::vector<std::string> written_;
  std::vector<Pose> truth_path_;  // every true pose seen so far
  std::vector<Pose> firm_path_;   // planned FIRM node path (initial)
  int kidnap_index_ = -1;         // index in truth_path_ of the first pose after the kidnap
  int recovery_index_ = -1;       // index where the recovery starts
  int recovery_end_index_ = -1;
  Pose kidnap_before_ = Pose::Zero();
  std::vector<Pose> initial_modes_;
  int replans_ = 0;
  int lost_step_ = -1;
  int kidnap_step_ = -1;
};

}  // namespace m3p
