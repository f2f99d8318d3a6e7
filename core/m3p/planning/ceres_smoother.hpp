#pragma once
// Ceres refinement of an RRT* path (the "ceres" PathPostProcessor): a smooth, dense path that the
// tracking controller (planning/path_tracking.hpp) can follow without stopping.
//
// Input. The RRT* path, shortcut first when `shortcut_first` (ShortcutPath). Densified: every segment
// of length l is split into ceil(l / spacing_m) equal pieces, giving points q_0 ... q_{n-1} (the
// original vertices among them) with mean spacing h = length / (n - 1). Densifying is what lets a
// corner be rounded: a 3-point corner has only one free point, a densified one has one every h.
//
// Variables. The interior points p_1 ... p_{n-2} (each a 2-D parameter block); p_0 = q_0 (the start)
// and p_{n-1} = q_{n-1} (the goal) are constant. Start heading: when the input's first leg leaves
// within keep_start_heading_max_rad of the start heading theta_0, p_1 lives on the ray
// p_0 + t (cos theta_0, sin theta_0) (a 1-D Ceres manifold), so the refined path leaves along the
// robot's heading; otherwise (the robot has to turn round anyway) p_1 is free.
//
// Cost F(p) = sum of squared residuals, each term scaled so that the sum approximates a
// discretisation-independent integral along the path (s: arc length):
//   smoothness, every interior i:  r = sqrt(w_smooth h) / h^2 * (p_{i-1} - 2 p_i + p_{i+1})
//       sum ~ w_smooth * integral kappa^2 ds (|second difference| ~ kappa h^2 at even spacing);
//   length, every segment j:       r = sqrt(w_length / h) * (p_{j+1} - p_j)
//       sum = w_length * sum |d_j|^2 / h, which is w_length * L at even spacing h and, for a given
//       number of points, smallest when they are evenly spaced (an elastic band);
//   clearance, every interior i:   r = sqrt(w_clearance h) * max(0, c_target - c(p_i))
//       c(p) is CollisionMap::Clearance (distance to the nearest obstacle edge or bound, capped at the
//       map's max_radius_m, 0 inside obstacles) sampled on a grid of field_resolution_m and
//       interpolated with ceres::BiCubicInterpolator (C1, so the gradient is smooth);
//       c_target = radius of the plan's validity (robot radius + RRT* clearance) + clearance_margin_m,
//       capped at max_radius_m - field_resolution_m;
//   curvature, every interior i:   r = sqrt(w_curvature h) * max(0, kappa_i - max_curvature_per_m),
//       kappa_i = |turning angle at p_i| / (mean length of its two segments);
//   closeness, every interior i:   r = sqrt(w_original h) * (p_i - q_i).
// Units: w_smooth [m], w_length [-], w_clearance [1/m^2], w_curvature [m], w_original [1/m^2], so
// every term is in metres.
//
// Solve: Levenberg-Marquardt (ceres::AutoDiffCostFunction residuals, sparse normal Cholesky with
// Eigen's sparse Cholesky: no BLAS, no threads), one problem per call, num_threads = 1 (candidates
// already run in parallel), at most max_iterations iterations, no wall-clock limit: the result is a
// function of the input only, bit for bit.
//
// Check: the refined path is kept only if every point passes PlanValidity::StateValid and every
// segment PlanValidity::MotionValid (the exact swept-capsule test RRT* uses), p_1 lies ahead of the
// start when the heading is kept, every coordinate is finite and the solver's result is usable.
// Otherwise the path the refinement started from is returned and the rejection is counted
// (PathRefinementStats::rejected).
//
// Output: p_0 ... p_{n-1} as poses, each heading the direction of the next segment, the last with the
// goal's heading.
//
// Threading: construction samples the clearance field (the only expensive set-up); afterwards the
// object is immutable and Process is safe to call concurrently.

#include <string>
#include <vector>

#include "m3p/common/param_decl.hpp"
#include "m3p/geometry/collision_map.hpp"
#include "m3p/planning/path_processing.hpp"

namespace m3p {

struct CeresSmootherParams {
  bool shortcut_first = true;               ///< refine the shortcut path (true) or the raw RRT* path (false)
  double spacing_m = 0.25;                  ///< densification: at most this far between optimised points
  double w_smooth = 1.0;                    ///< [m] bending energy, integral kappa^2 ds
  double w_length = 1.0;                    ///< [-] elastic-band length
  double w_clearance = 20.0;                ///< [1/m^2] shortfall of clearance below c_target
  double clearance_margin_m = 0.4;          ///< c_target = validity radius + this
  double w_curvature = 20.0;                ///< [m] curvature above the bound
  double max_curvature_per_m = 1.0;         ///< bound; <= omega_max / v_max (1.2 on six_corridor) keeps full speed
  double w_original = 0.05;                 ///< [1/m^2] distance to the densified input path
  double keep_start_heading_max_rad = 0.8;  ///< keep the start heading if the first leg is within this
  int max_iterations = 50;                  ///< Levenberg-Marquardt iteration bound
  double field_resolution_m = 0.1;          ///< clearance grid spacing

  /// Empty if valid; otherwise names the first offending field and what it expects.
  std::string Invalid() const;
};

/// The fields of CeresSmootherParams as parameters (sim/params.cpp mounts them as "ceres.*").
const ParamDecls<CeresSmootherParams>& CeresSmootherParamDecls();

class CeresPathSmoother final : public PathPostProcessor {
 public:
  /// Samples map.Clearance on the grid; throws InputError if params are invalid.
  CeresPathSmoother(const CollisionMap& map, CeresSmootherParams params);

  std::string name() const override { return "ceres"; }
  const CeresSmootherParams& params() const { return p_; }
  /// `validity` must refer to the map given at construction (checked).
  ProcessedPath Process(const std::vector<Pose>& path, const PlanValidity& validity) const override;

  /// The interpolated clearance field at p (what the clearance term sees), for tests.
  double FieldClearance(const Vec2& p) const;

 private:
  const CollisionMap* map_;
  CeresSmootherParams p_;
  int rows_ = 0, cols_ = 0;    ///< grid samples: rows along y, columns along x
  std::vector<double> field_;  ///< row-major, field_[r * cols_ + c] = Clearance(x_min + c res, y_min + r res)
};

/// Densifies a polyline: every segment split into ceil(length / spacing_m) equal pieces; the
/// original vertices are kept (headings copied from the segment's end vertex).
std::vector<Pose> DensifyPath(const std::vector<Pose>& path, double spacing_m);

}  // namespace m3p
