#include "m3p/planning/ceres_smoother.hpp"

#include <ceres/ceres.h>
#include <ceres/cubic_interpolation.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include "m3p/common/error.hpp"

namespace m3p {

namespace {

using Grid = ceres::Grid2D<double, 1>;
using Interpolator = ceres::BiCubicInterpolator<Grid>;

// Per interior point p_i with neighbours p_{i-1}, p_{i+1}: residuals
//   [0, 1] smoothness  sqrt(w_smooth h) / h^2 * (p_{i-1} - 2 p_i + p_{i+1})
//   [2]    curvature   sqrt(w_curvature h) * max(0, kappa_i - kappa_max)
//   [3]    clearance   sqrt(w_clearance h) * max(0, c_target - c(p_i))
//   [4, 5] closeness   sqrt(w_original h) * (p_i - q_i)
// (see the header for the maths). One residual block per point keeps the Ceres overhead per
// point low; each term is a few lines below.
struct InteriorPointCost {
  const Interpolator* clearance;
  double x_min, y_min, inv_res;  // world -> grid coordinates
  double smooth_scale, curvature_scale, clearance_scale, original_scale;
  double max_curvature, clearance_target;
  Vec2 original;

  template <typename T>
  bool operator()(const T* prev, const T* cur, const T* next, T* r) const {
    using std::abs;
    using std::atan2;
    using std::sqrt;
    // Smoothness.
    r[0] = smooth_scale * (prev[0] - 2.0 * cur[0] + next[0]);
    r[1] = smooth_scale * (prev[1] - 2.0 * cur[1] + next[1]);
    // Curvature: turning angle over the mean segment length (tiny epsilon: no 0/0 for coincident points).
    const T ax = cur[0] - prev[0], ay = cur[1] - prev[1];
    const T bx = next[0] - cur[0], by = next[1] - cur[1];
    const T turn = atan2(ax * by - ay * bx, ax * bx + ay * by);
    const T mean_len = 0.5 * (sqrt(ax * ax + ay * ay + 1e-12) + sqrt(bx * bx + by * by + 1e-12));
    const T kappa = abs(turn) / mean_len;
    r[2] = kappa > T(max_curvature) ? curvature_scale * (kappa - max_curvature) : T(0.0);
    // Clearance from the interpolated field (row = y, column = x).
    T c;
    clearance->Evaluate((cur[1] - y_min) * inv_res, (cur[0] - x_min) * inv_res, &c);
    r[3] = c < T(clearance_target) ? clearance_scale * (clearance_target - c) : T(0.0);
    // Closeness to the densified input.
    r[4] = original_scale * (cur[0] - original.x());
    r[5] = original_scale * (cur[1] - original.y());
    return true;
  }

  static ceres::CostFunction* Create(const InteriorPointCost& cost) {
    return new ceres::AutoDiffCostFunction<InteriorPointCost, 6, 2, 2, 2>(new InteriorPointCost(cost));
  }
};

// Per segment: sqrt(w_length / h) * (p_{j+1} - p_j).
struct SegmentLengthCost {
  double scale;
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    r[0] = scale * (b[0] - a[0]);
    r[1] = scale * (b[1] - a[1]);
    return true;
  }
  static ceres::CostFunction* Create(double scale) {
    return new ceres::AutoDiffCostFunction<SegmentLengthCost, 2, 2, 2>(new SegmentLengthCost{scale});
  }
};

// A point confined to the line through its initial value along the unit vector `dir` (ambient 2-D,
// tangent 1-D): keeps p_1 on the start heading ray.
class RayManifold final : public ceres::Manifold {
 public:
  explicit RayManifold(const Vec2& dir) : dir_(dir) {}
  int AmbientSize() const override { return 2; }
  int TangentSize() const override { return 1; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    x_plus_delta[0] = x[0] + delta[0] * dir_.x();
    x_plus_delta[1] = x[1] + delta[0] * dir_.y();
    return true;
  }
  bool PlusJacobian(const double* /*x*/, double* jacobian) const override {
    jacobian[0] = dir_.x();  // 2 x 1, row major
    jacobian[1] = dir_.y();
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    y_minus_x[0] = (y[0] - x[0]) * dir_.x() + (y[1] - x[1]) * dir_.y();
    return true;
  }
  bool MinusJacobian(const double* /*x*/, double* jacobian) const override {
    jacobian[0] = dir_.x();  // 1 x 2
    jacobian[1] = dir_.y();
    return true;
  }

 private:
  Vec2 dir_;
};

using Clock = std::chrono::steady_clock;

}  // namespace

std::string CeresSmootherParams::Invalid() const {
  const auto finite_nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!(std::isfinite(spacing_m) && spacing_m > 0.0)) return "spacing_m: expected a finite value > 0";
  if (!finite_nonneg(w_smooth)) return "w_smooth: expected a finite value >= 0";
  if (!finite_nonneg(w_length)) return "w_length: expected a finite value >= 0";
  if (!finite_nonneg(w_clearance)) return "w_clearance: expected a finite value >= 0";
  if (!finite_nonneg(clearance_margin_m)) return "clearance_margin_m: expected a finite value >= 0";
  if (!finite_nonneg(w_curvature)) return "w_curvature: expected a finite value >= 0";
  if (!(std::isfinite(max_curvature_per_m) && max_curvature_per_m > 0.0))
    return "max_curvature_per_m: expected a finite value > 0";
  if (!finite_nonneg(w_original)) return "w_original: expected a finite value >= 0";
  if (!(keep_start_heading_max_rad >= 0.0 && keep_start_heading_max_rad <= kPi))
    return "keep_start_heading_max_rad: expected a value in [0, pi]";
  if (max_iterations < 0) return "max_iterations: expected an integer >= 0";
  if (!(std::isfinite(field_resolution_m) && field_resolution_m > 0.0))
    return "field_resolution_m: expected a finite value > 0";
  return {};
}

std::vector<Pose> DensifyPath(const std::vector<Pose>& path, double spacing_m) {
  if (path.size() < 2) return path;
  std::vector<Pose> out{path.front()};
  for (std::size_t i = 1; i < path.size(); ++i) {
    const Vec2 a = Position(path[i - 1]), b = Position(path[i]);
    const double len = (b - a).norm();
    const int pieces = std::max(1, static_cast<int>(std::ceil(len / spacing_m - 1e-9)));
    for (int k = 1; k < pieces; ++k) {
      const Vec2 q = a + (b - a) * (static_cast<double>(k) / pieces);
      out.emplace_back(q.x(), q.y(), path[i][2]);
    }
    out.push_back(path[i]);
  }
  return out;
}

CeresPathSmoother::CeresPathSmoother(const CollisionMap& map, CeresSmootherParams params)
    : map_(&map), p_(std::move(params)) {
  if (const std::string bad = p_.Invalid(); !bad.empty()) {
    const std::size_t colon = bad.find(':');
    throw InputError("planner configuration", "ceres." + bad.substr(0, colon), bad.substr(colon + 2));
  }
  const Bounds& b = map.bounds();
  const double res = p_.field_resolution_m;
  cols_ = static_cast<int>(std::floor((b.x_max - b.x_min) / res + 1e-9)) + 1;
  rows_ = static_cast<int>(std::floor((b.y_max - b.y_min) / res + 1e-9)) + 1;
  field_.resize(static_cast<std::size_t>(rows_) * cols_);
  for (int r = 0; r < rows_; ++r)
    for (int c = 0; c < cols_; ++c)
      field_[static_cast<std::size_t>(r) * cols_ + c] = map.Clearance(Vec2(b.x_min + c * res, b.y_min + r * res));
}

double CeresPathSmoother::FieldClearance(const Vec2& p) const {
  const Grid grid(field_.data(), 0, rows_, 0, cols_);
  const Interpolator interp(grid);
  double c = 0.0;
  const Bounds& b = map_->bounds();
  interp.Evaluate((p.y() - b.y_min) / p_.field_resolution_m, (p.x() - b.x_min) / p_.field_resolution_m, &c);
  return c;
}

ProcessedPath CeresPathSmoother::Process(const std::vector<Pose>& path, const PlanValidity& validity) const {
  M3P_CHECK(validity.map == map_, "CeresPathSmoother: the validity refers to another collision map");
  const Clock::time_point t0 = Clock::now();
  ProcessedPath out;
  out.coarse_waypoints = p_.shortcut_first ? ShortcutPath(path, validity) : path;
  out.waypoints = out.coarse_waypoints;
  out.stats.length_before_m = PathLength(path);
  out.stats.min_clearance_before_m = PathMinClearance(*map_, path);
  const auto finish = [&]() -> ProcessedPath {
    out.stats.length_after_m = PathLength(out.waypoints);
    out.stats.min_clearance_after_m = PathMinClearance(*map_, out.waypoints);
    out.stats.solve_s = std::chrono::duration<double>(Clock::now() - t0).count();
    return std::move(out);
  };
  const std::vector<Pose> q = DensifyPath(out.coarse_waypoints, p_.spacing_m);
  if (q.size() < 3) return finish();  // nothing to optimise: a single straight motion of <= spacing_m
  const std::size_t n = q.size();
  out.stats.attempted = true;
  out.stats.points = static_cast<int>(n);
  const double h = PathLength(q) / static_cast<double>(n - 1);

  std::vector<double> xy(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    xy[2 * i] = q[i][0];
    xy[2 * i + 1] = q[i][1];
  }
  // Start heading: keep it when the first leg leaves roughly along it; p_1 starts on the ray.
  const Vec2 start = Position(q[0]);
  const Vec2 heading(std::cos(q[0][2]), std::sin(q[0][2]));
  const Vec2 first_leg = Position(q[1]) - start;
  const bool keep_heading =
      std::abs(WrapAngle(std::atan2(first_leg.y(), first_leg.x()) - q[0][2])) <= p_.keep_start_heading_max_rad;
  if (keep_heading) {
    const Vec2 on_ray = start + heading * std::max(first_leg.dot(heading), 0.25 * first_leg.norm());
    xy[2] = on_ray.x();
    xy[3] = on_ray.y();
  }

  const Grid grid(field_.data(), 0, rows_, 0, cols_);
  const Interpolator interp(grid);
  const Bounds& b = map_->bounds();
  InteriorPointCost point;
  point.clearance = &interp;
  point.x_min = b.x_min;
  point.y_min = b.y_min;
  point.inv_res = 1.0 / p_.field_resolution_m;
  point.smooth_scale = std::sqrt(p_.w_smooth * h) / (h * h);
  point.curvature_scale = std::sqrt(p_.w_curvature * h);
  point.clearance_scale = std::sqrt(p_.w_clearance * h);
  point.original_scale = std::sqrt(p_.w_original * h);
  point.max_curvature = p_.max_curvature_per_m;
  point.clearance_target =
      std::min(validity.radius_m + p_.clearance_margin_m, map_->options().max_radius_m - p_.field_resolution_m);

  ceres::Problem problem;
  for (std::size_t i = 0; i < n; ++i) problem.AddParameterBlock(&xy[2 * i], 2);
  problem.SetParameterBlockConstant(&xy[0]);
  problem.SetParameterBlockConstant(&xy[2 * (n - 1)]);
  if (keep_heading) problem.SetManifold(&xy[2], new RayManifold(heading));
  for (std::size_t i = 1; i + 1 < n; ++i) {
    point.original = Position(q[i]);
    problem.AddResidualBlock(InteriorPointCost::Create(point), nullptr, &xy[2 * (i - 1)], &xy[2 * i], &xy[2 * (i + 1)]);
  }
  const double length_scale = std::sqrt(p_.w_length / h);
  for (std::size_t i = 0; i + 1 < n; ++i)
    problem.AddResidualBlock(SegmentLengthCost::Create(length_scale), nullptr, &xy[2 * i], &xy[2 * (i + 1)]);

  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  options.num_threads = 1;
  options.max_num_iterations = p_.max_iterations;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  out.stats.iterations = static_cast<int>(summary.iterations.size()) - 1;  // iteration 0 is the initial point

  // Check with the same rules as RRT*; on any failure keep the path the refinement started from.
  std::vector<Pose> refined(n);
  bool ok = summary.IsSolutionUsable();
  for (std::size_t i = 0; i < n && ok; ++i) {
    refined[i] = Pose(xy[2 * i], xy[2 * i + 1], 0.0);
    ok = std::isfinite(xy[2 * i]) && std::isfinite(xy[2 * i + 1]) && validity.StateValid(Position(refined[i]));
  }
  for (std::size_t i = 0; i + 1 < n && ok; ++i)
    ok = validity.MotionValid(Position(refined[i]), Position(refined[i + 1]));
  if (ok && keep_heading) ok = (Position(refined[1]) - start).dot(heading) > 0.0;
  if (!ok) {
    out.stats.rejected = true;
    return finish();
  }
  refined[0] = q[0];
  refined[n - 1] = q[n - 1];
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const Vec2 d = Position(refined[i + 1]) - Position(refined[i]);
    refined[i][2] = std::atan2(d.y(), d.x());
  }
  out.waypoints = std::move(refined);
  out.smooth = true;
  return finish();
}

const ParamDecls<CeresSmootherParams>& CeresSmootherParamDecls() {
  static const ParamDecls<CeresSmootherParams> decls = [] {
    ParamDecls<CeresSmootherParams> d;
    // --- The Ceres refinement (post_process = ceres; the maths in planning/ceres_smoother.hpp) ---
    d.Bool("shortcut_first", "refine the shortcut path (true) or the raw RRT* path (false)",
           &CeresSmootherParams::shortcut_first);
    d.Real("spacing_m", "m", 0.01, 100, "densification: at most this far between optimised points",
           &CeresSmootherParams::spacing_m);
    d.Real("w_smooth", "m", 0, 1e9, "weight of the bending energy (second differences)",
           &CeresSmootherParams::w_smooth);
    d.Real("w_length", "", 0, 1e9, "weight of the elastic-band length", &CeresSmootherParams::w_length);
    d.Real("w_clearance", "1/m^2", 0, 1e9, "weight of the clearance shortfall below the target",
           &CeresSmootherParams::w_clearance);
    d.Real("clearance_margin_m", "m", 0, 10, "clearance target = validity radius + this margin",
           &CeresSmootherParams::clearance_margin_m);
    d.Real("w_curvature", "m", 0, 1e9, "weight of the curvature above the bound", &CeresSmootherParams::w_curvature);
    d.Real("max_curvature_per_m", "1/m", 1e-6, 1e6, "curvature bound (omega_max / v_max keeps full speed)",
           &CeresSmootherParams::max_curvature_per_m);
    d.Real("w_original", "1/m^2", 0, 1e9, "weight of the distance to the densified input path",
           &CeresSmootherParams::w_original);
    d.Real("keep_start_heading_max_rad", "rad", 0, kPi,
           "keep the start heading when the first leg leaves within this of it",
           &CeresSmootherParams::keep_start_heading_max_rad).Probe("3");
    d.Int("max_iterations", "", 0, 100000, "Levenberg-Marquardt iteration bound", &CeresSmootherParams::max_iterations).Probe("1");
    d.Real("field_resolution_m", "m", 0.01, 10, "grid spacing of the sampled clearance field",
           &CeresSmootherParams::field_resolution_m);
    return d;
  }();
  return decls;
}

}  // namespace m3p
