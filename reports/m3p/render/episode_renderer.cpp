#include "m3p/render/episode_renderer.hpp"

#include <cstdio>
#include <filesystem>

#include "m3p/common/error.hpp"
#include "m3p/common/format.hpp"

namespace m3p {

namespace {

std::vector<Pose> Slice(const std::vector<Pose>& v, int begin, int end) {
  begin = std::max(0, begin);
  end = std::min(static_cast<int>(v.size()), end < 0 ? static_cast<int>(v.size()) : end);
  if (begin >= end) return {};
  return std::vector<Pose>(v.begin() + begin, v.begin() + end);
}

}  // namespace

EpisodeRenderer::EpisodeRenderer(const Scenario& scenario, std::string directory)
    : scenario_(scenario), dir_(std::move(directory)), painter_(scenario), collision_map_(scenario.world) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (!std::filesystem::is_directory(dir_)) throw InputError(dir_, "--render", "cannot create this directory");
}

void EpisodeRenderer::Write(const std::string& name) {
  const std::string path = (std::filesystem::path(dir_) / name).string();
  painter_.Save(path);
  written_.push_back(path);
}

void EpisodeRenderer::DrawStartGoal() {
  if (scenario_.start) painter_.DrawMarker(Position(*scenario_.start), colors::kTruth, 6, "S");
  if (scenario_.goal) painter_.DrawMarker(Position(*scenario_.goal), colors::kGoal, 6, "G");
}

void EpisodeRenderer::OnInitialPolicy(const FirmRoadmap& roadmap, const std::vector<int>& path, const Pose& truth) {
  truth_path_.push_back(truth);
  painter_.Begin("1. The world, the FIRM roadmap and the initial policy from S to G");
  painter_.Caption(
      {Format("%zu belief nodes (cyan; grey: cannot localize there), %zu edges with Monte Carlo costs.",
              roadmap.nodes.size(), roadmap.edges.size()),
       "Landmarks: coloured dots share their ID with look-alikes elsewhere; green squares are unique (L1)."});
  painter_.DrawRoadmap(roadmap, true);
  painter_.DrawNodePath(roadmap, path, colors::kPolicy, 4.0);
  for (const int n : path) firm_path_.push_back(roadmap.nodes[n].pose);
  if (scenario_.kidnap_trigger && scenario_.kidnap_trigger->center) {
    painter_.DrawMarker(*scenario_.kidnap_trigger->center, Rgba{0.1, 0.3, 0.9, 0.8}, 5, "kidnapped here");
  }
  if (scenario_.kidnap) painter_.DrawMarker(Position(*scenario_.kidnap), Rgba{0.1, 0.3, 0.9, 0.8}, 5, "put here");
  DrawStartGoal();
  painter_.DrawRobot(truth, Rgba{0.05, 0.25, 0.85, 0.3}, colors::kTruth);
  painter_.Legend({{colors::kRoadmap, "FIRM nodes and edges"},
                   {colors::kPolicy, "initial FIRM policy"},
                   {colors::kTruth, "robot (true pose)"}});
  Write("01_roadmap.png");
}

void EpisodeRenderer::OnFirmStep(int, const Pose& truth, const Gaussian&) { truth_path_.push_back(truth); }

void EpisodeRenderer::OnKidnap(int step, const Pose& before, const Pose& after, const Gaussian& estimate) {
  kidnap_step_ = step;
  kidnap_before_ = before;
  truth_path_.push_back(before);
  kidnap_index_ = static_cast<int>(truth_path_.size());
  painter_.Begin(Format("2. Kidnapped at step %d: carried to (%.1f, %.1f) without telling the estimator", step,
                        after.x(), after.y()));
  painter_.Caption({"The robot was following the FIRM policy (yellow) when it was picked up and put down elsewhere.",
                    "The EKF still believes the dashed estimate; only the innovation will tell it that it is lost."});
  painter_.DrawPolyline(firm_path_, colors::kPolicy, 3.0);
  painter_.DrawPath(truth_path_, colors::kTruth, 2.0);
  painter_.DrawRobot(before, Rgba{0.05, 0.25, 0.85, 0.2}, Rgba{0.05, 0.25, 0.85, 0.5});
  painter_.DrawRobot(after, Rgba{0.05, 0.25, 0.85, 0.4}, colors::kTruth);
  painter_.DrawPolyline({before, after}, Rgba{0.05, 0.25, 0.85, 0.8}, 2.0, true);
  painter_.DrawCovariance(estimate, Rgba{0.9, 0.5, 0.0, 1.0}, 12);
  DrawStartGoal();
  painter_.Legend({{colors::kTruth, "true robot: before and after"},
                   {Rgba{0.9, 0.5, 0.0, 1.0}, "EKF estimate (3 sigma)"},
                   {colors::kPolicy, "FIRM policy"}});
  Write("02_kidnap.png");
}

void EpisodeRenderer::OnLost(int step, const Pose&, const Gaussian&) { lost_step_ = step; }

void EpisodeRenderer::OnInitialBelief(const GaussianMixture& belief, const Pose& truth) {
  if (truth_path_.empty() || (Position(truth_path_.back()) - Position(truth)).norm() > 1e-9)
    truth_path_.push_back(truth);
  recovery_index_ = static_cast<int>(truth_path_.size()) - 1;
  for (const Mode& m : belief.modes()) initial_modes_.push_back(m.g.mean);
}

void EpisodeRenderer::OnReplan(const GaussianMixture& belief, const std::vector<int>&,
                               const std::vector<CandidatePolicy>& candidates, const PolicyChoice& choice,
                               const ReplanRecord& record) {
  const Pose truth = truth_path_.back();
  painter_.Begin(Format("3.%d NBM3P replan %d at recovery step %d: %zu modes, %zu candidate policies", replans_ + 1,
                        replans_, record.step, belief.size(), candidates.size()));
  std::string scores;
  for (std::size_t j = 0; j < candidates.size() && j < choice.scores.size(); ++j)
    scores += Format("%sm%d %.0f", j ? ", " : "", candidates[j].source_label, choice.scores[j]);
  painter_.Caption(
      {Format("Reason: %s. Each candidate drives its mode to a disambiguating target node (Algorithm 4).",
              record.reason.c_str()),
       "Scores (sum of w x gain, collision penalties c_fail/k included): " + scores,
       "Faint green: the chosen controls from the true pose, open loop, up to where a wall would stop them."});
  painter_.DrawPath(Slice(truth_path_, recovery_index_, -1), colors::kTruth, 2.0);
  for (std::size_t j = 0; j < candidates.size(); ++j) {
    if (static_cast<int>(j) == choice.best) continue;
    painter_.DrawPolyline(candidates[j].waypoints, colors::kCandidate, 1.5, true);
    painter_.DrawMarker(Position(candidates[j].target), colors::kCandidate, 4);
  }
  if (choice.best >= 0) {
    const CandidatePolicy& best = candidates[choice.best];
    painter_.DrawPolyline(best.waypoints, colors::kChosen, 3.0);
    painter_.DrawMarker(Position(best.target), colors::kChosen, 5, Format("target of m%d", best.source_label));
    // The same controls from the true pose, open loop, until they would hit a wall: replanning
    // (a mode is rejected, or the look-ahead foresees the collision) cuts them short before that.
    const UnicycleModel model(scenario_.motion);
    const CollisionMap& map = collision_map_;
    std::vector<Pose> executed{truth};
    bool blocked = false;
    for (const Control& u : best.controls) {
      const Pose next = model.Propagate(executed.back(), u);
      if (!map.IsDiskFree(Position(next), scenario_.robot_radius_m)) {
        blocked = true;
        break;
      }
      executed.push_back(next);
    }
    painter_.DrawPath(executed, Rgba{0.1, 0.65, 0.2, 0.45}, 6.0);
    if (blocked) painter_.DrawMarker(Position(executed.back()), Rgba{0.8, 0.1, 0.1, 0.8}, 5, "wall");
  }
  painter_.DrawBelief(belief, colors::kModes);
  painter_.DrawRobot(truth, Rgba{0.05, 0.25, 0.85, 0.35}, colors::kTruth);
  painter_.Legend({{colors::kModes, "belief modes (3-sigma ellipses, weights)"},
                   {colors::kCandidate, "candidate policies"},
                   {colors::kChosen, "chosen policy (as planned / from the true pose)"},
                   {colors::kTruth, "true robot and its path"}});
  Write(Format("03_replan_%02d.png", replans_));
  ++replans_;
}

void EpisodeRenderer::OnStep(int, const Pose& truth, const GaussianMixture&) { truth_path_.push_back(truth); }

void EpisodeRenderer::OnRejoin(const FirmRoadmap& roadmap, int node, const std::vector<int>& path, const Pose& truth) {
  recovery_end_index_ = static_cast<int>(truth_path_.size());
  painter_.Begin("4. Localized: the belief joins the roadmap and a new FIRM policy leads to G");
  const FirmNode& n = roadmap.nodes[node];
  painter_.Caption(
      {Format("Localized belief at (%.2f, %.2f, %.2f rad), 3-sigma ellipse magnified to stay visible.", n.pose.x(),
              n.pose.y(), n.pose[2]),
       Format("It becomes roadmap node %d with %zu Monte Carlo edges; dynamic programming is solved again.", node,
              roadmap.out_edges[node].size())});
  painter_.DrawRoadmap(roadmap, true);
  painter_.DrawPath(Slice(truth_path_, recovery_index_, -1), colors::kTruth, 2.0);
  for (int e : roadmap.out_edges[node]) {
    const Pose& b = roadmap.nodes[roadmap.edges[e].to].pose;
    painter_.DrawPolyline({n.pose, b}, Rgba{0.1, 0.5, 0.9, 0.9}, 2.0);
  }
  painter_.DrawNodePath(roadmap, path, colors::kPolicy, 4.0);
  painter_.DrawCovariance(Gaussian{n.pose, n.stationary_cov}, colors::kModes, 14);
  painter_.DrawRobot(truth, Rgba{0.05, 0.25, 0.85, 0.35}, colors::kTruth);
  DrawStartGoal();
  painter_.Legend({{colors::kPolicy, "new FIRM policy"},
                   {Rgba{0.1, 0.5, 0.9, 0.9}, "edges of the new node"},
                   {colors::kTruth, "recovery path"}});
  Write("04_localized.png");
}

void EpisodeRenderer::OnMissionEnd(const MissionRecord& record, const FirmRoadmap&) {
  painter_.Begin(Format("5. Mission %s after %d steps (%.0f s of motion)", record.reached_goal ? "completed" : "ended",
                        record.steps, record.steps * scenario_.motion.dt_s));
  painter_.Caption({Format("FIRM from S (blue), kidnapped at step %d, lost detected at step %d, NBM3P recovery (red),",
                           record.kidnapped_at_step, record.lost_detected_at_step),
                    Format("then FIRM to G (green). Termination: %s; final distance to the goal %.2f m.",
                           record.termination.c_str(), record.goal_error_m)});
  const std::vector<Pose>& path = record.true_path;
  const int kid = record.kidnapped_at_step >= 0 ? record.kidnapped_at_step : static_cast<int>(path.size());
  const int rec_start =
      record.lost_detected_at_step >= 0 ? record.lost_detected_at_step : static_cast<int>(path.size());
  const int rec_end = rec_start + record.recovery.steps;
  painter_.DrawPath(Slice(path, 0, kid), colors::kTruth, 3.0);
  painter_.DrawPath(Slice(path, kid, rec_start + 1), Rgba{0.9, 0.5, 0.0, 1.0}, 3.0);
  painter_.DrawPath(Slice(path, rec_start, rec_end + 1), colors::kModes, 3.0);
  painter_.DrawPath(Slice(path, rec_end, -1), colors::kChosen, 3.0);
  if (record.kidnapped_at_step >= 0)
    painter_.DrawPolyline({kidnap_before_, path[kid]}, Rgba{0.3, 0.3, 0.3, 0.8}, 1.5, true);
  for (const Pose& m : initial_modes_) painter_.DrawRobot(m, Rgba{0.85, 0.15, 0.1, 0.15}, Rgba{0.85, 0.15, 0.1, 0.5});
  DrawStartGoal();
  painter_.DrawRobot(record.final_true_pose, Rgba{0.1, 0.65, 0.2, 0.35}, colors::kChosen);
  painter_.Legend({{colors::kTruth, "FIRM before the kidnapping"},
                   {Rgba{0.9, 0.5, 0.0, 1.0}, "kidnapped, not yet detected"},
                   {colors::kModes, "NBM3P recovery (faint: initial modes)"},
                   {colors::kChosen, "FIRM to the goal"}});
  Write("05_complete.png");
}

void EpisodeRenderer::OnRecoveryEnd(const RecoveryRecord& record, const GaussianMixture* belief) {
  painter_.Begin(Format("Recovery %s after %d steps: %d modes -> %zu", record.localized ? "localized" : "ended",
                        record.steps, record.initial_modes, belief ? belief->size() : 0));
  painter_.Caption({Format("Final error %.3f m / %.2f deg; %zu replans; planning compute %.3f s.", record.final_error_m,
                           RadToDeg(record.final_error_rad), record.replans.size(), record.planning_compute_s)});
  painter_.DrawPath(Slice(truth_path_, recovery_index_, -1), colors::kTruth, 3.0);
  for (const Pose& m : initial_modes_) painter_.DrawRobot(m, Rgba{0.85, 0.15, 0.1, 0.15}, Rgba{0.85, 0.15, 0.1, 0.5});
  if (belief) painter_.DrawBelief(*belief, colors::kModes);
  painter_.DrawRobot(record.final_true_pose, Rgba{0.05, 0.25, 0.85, 0.35}, colors::kTruth);
  Write("05_complete.png");
}

}  // namespace m3p
