#pragma once
// Draws m3p's world, beliefs, policies and roadmaps into PNG pictures with cairo.
//
// World coordinates are metres with y up; the painter maps them to pixels (y down) with a fixed
// scale and margin. One Painter draws one picture: Begin() starts it with the world (obstacles,
// landmarks), the Draw* calls add layers, Save() writes the PNG.

#include <memory>
#include <string>
#include <vector>

#include "m3p/belief/gaussian_mixture.hpp"
#include "m3p/firm/firm.hpp"
#include "m3p/planning/policy.hpp"
#include "m3p/scenario/scenario.hpp"

namespace m3p {

struct Rgba {
  double r = 0, g = 0, b = 0, a = 1;
};

class Painter {
 public:
  /// `px_per_m`: picture scale. The picture covers the scenario's bounds plus the obstacles.
  explicit Painter(const Scenario& scenario, double px_per_m = 22.0);
  ~Painter();
  Painter(const Painter&) = delete;
  Painter& operator=(const Painter&) = delete;

  /// Starts a new picture with the world: free space, obstacles, landmarks (look-alike IDs share a
  /// colour and are labelled; unique IDs are drawn as green squares).
  void Begin(const std::string& title);
  void DrawRoadmap(const FirmRoadmap& roadmap, bool edges);
  void DrawNodePath(const FirmRoadmap& roadmap, const std::vector<int>& nodes, Rgba color, double width_px);
  void DrawPath(const std::vector<Pose>& poses, Rgba color, double width_px, bool dashed = false);
  void DrawPolyline(const std::vector<Pose>& waypoints, Rgba color, double width_px, bool dashed = false);
  /// The robot disk with a heading tick.
  void DrawRobot(const Pose& pose, Rgba fill, Rgba outline);
  /// A 3-sigma position ellipse (drawn at least `min_px` across so tiny covariances stay visible).
  void DrawCovariance(const Gaussian& g, Rgba color, double min_px = 6.0);
  /// Every mode: disk, heading, 3-sigma ellipse, "m<label> w=<weight>".
  void DrawBelief(const GaussianMixture& belief, Rgba color);
  void DrawMarker(const Vec2& p, Rgba color, double size_px, const std::string& label = "");
  /// Text lines under the title, top left.
  void Caption(const std::vector<std::string>& lines);
  /// A legend box, bottom right: (colour, text) rows.
  void Legend(const std::vector<std::pair<Rgba, std::string>>& rows);
  /// Writes the picture; throws InputError naming the path when it cannot.
  void Save(const std::string& path);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

namespace colors {
inline constexpr Rgba kTruth{0.05, 0.25, 0.85, 1.0};
inline constexpr Rgba kModes{0.85, 0.15, 0.1, 1.0};
inline constexpr Rgba kChosen{0.1, 0.65, 0.2, 1.0};
inline constexpr Rgba kCandidate{0.55, 0.55, 0.55, 0.9};
inline constexpr Rgba kRoadmap{0.2, 0.75, 0.85, 1.0};
inline constexpr Rgba kPolicy{0.95, 0.75, 0.05, 1.0};
inline constexpr Rgba kGoal{0.6, 0.1, 0.7, 1.0};
}  // namespace colors

}  // namespace m3p
