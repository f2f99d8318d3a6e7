#include "m3p/belief/gaussian_mixture.hpp"

#include <algorithm>
#include <boost/container/small_vector.hpp>
#include <cmath>
#include <limits>
#include <numeric>

#include "m3p/common/error.hpp"

namespace m3p {

std::size_t GaussianMixture::MostLikely() const {
  std::size_t best = 0;
  for (std::size_t i = 1; i < modes_.size(); ++i)
    if (modes_[i].weight > modes_[best].weight) best = i;
  return best;
}

void GaussianMixture::Predict(const UnicycleModel& model, const Control& u, const Executor& ex) {
  ex.ForEach(modes_.size(), 256, [&](std::size_t i) { EkfPredict(model, u, &modes_[i].g); });
}

void GaussianMixture::Normalize() {
  double sum = 0.0;
  for (const Mode& m : modes_) sum += m.weight;
  if (!(sum > 0.0) || !std::isfinite(sum)) {
    for (Mode& m : modes_) m.weight = 1.0 / static_cast<double>(modes_.size());
    return;
  }
  for (Mode& m : modes_) m.weight /= sum;
}

int SelectBelowThreshold(const std::vector<double>& w, double threshold, std::vector<char>* drop) {
  drop->assign(w.size(), 0);
  if (w.size() <= 1) return 0;
  std::size_t best = 0;
  for (std::size_t i = 1; i < w.size(); ++i)
    if (w[i] > w[best]) best = i;
  int count = 0;
  for (std::size_t i = 0; i < w.size(); ++i)
    if (i != best && w[i] < threshold) {
      (*drop)[i] = 1;
      ++count;
    }
  return count;
}

int SelectNegligibleModes(const std::vector<double>& w, double total, double threshold, double relative,
                          double mass_budget, const std::vector<char>* eligible, double strong_relative,
                          std::vector<char>* drop, double* removed_mass) {
  if (removed_mass) *removed_mass = 0.0;
  drop->assign(w.size(), 0);
  if (w.size() <= 1) return 0;
  double wmax = 0.0;
  for (double x : w) wmax = std::max(wmax, x);
  const double limit = std::min(threshold, relative * wmax);
  // Candidates (never the heaviest: its weight is not below relative x itself for relative <= 1).
  thread_local std::vector<std::size_t> light;
  light.clear();
  for (std::size_t i = 0; i < w.size(); ++i)
    if (w[i] < limit && (!eligible || (*eligible)[i] || w[i] < strong_relative * wmax)) light.push_back(i);
  if (light.empty()) return 0;
  std::stable_sort(light.begin(), light.end(), [&](std::size_t a, std::size_t b) {
    if (w[a] != w[b]) return w[a] < w[b];
    return a > b;
  });
  double removed = 0.0;
  int count = 0;
  for (std::size_t i : light) {
    const double x = w[i] / total;
    if (removed + x > mass_budget) break;
    removed += x;
    (*drop)[i] = 1;
    ++count;
  }
  if (removed_mass) *removed_mass = removed;
  return count;
}

namespace {

// The modes' weights, and their unexplained marks (PruneRule::kUnexplained's eligibility).
std::vector<double> Weights(const std::vector<Mode>& modes) {
  std::vector<double> w(modes.size());
  for (std::size_t i = 0; i < modes.size(); ++i) w[i] = modes[i].weight;
  return w;
}

}  // namespace

void GaussianMixture::RemoveMarked(const std::vector<char>& drop, int count) {
  if (count > 0) {
    std::vector<Mode> kept;
    kept.reserve(modes_.size() - static_cast<std::size_t>(count));
    for (std::size_t i = 0; i < modes_.size(); ++i)
      if (!drop[i]) kept.push_back(modes_[i]);
    modes_ = std::move(kept);
  }
  Normalize();
}

int GaussianMixture::Prune(double threshold) {
  if (modes_.size() <= 1) return 0;
  std::vector<char> drop;
  const int count = SelectBelowThreshold(Weights(modes_), threshold, &drop);
  RemoveMarked(drop, count);
  return count;
}

int GaussianMixture::PruneNegligible(double threshold, double relative, double mass_budget, double* removed_mass,
                                     bool only_unexplained, double strong_relative) {
  if (removed_mass) *removed_mass = 0.0;
  if (modes_.size() <= 1) return 0;
  const std::vector<double> w = Weights(modes_);
  double total = 0.0;
  for (double x : w) total += x;
  std::vector<char> eligible;
  if (only_unexplained) {
    eligible.resize(modes_.size());
    for (std::size_t i = 0; i < modes_.size(); ++i) eligible[i] = modes_[i].unexplained > 0 ? 1 : 0;
  }
  std::vector<char> drop;
  const int count = SelectNegligibleModes(w, total, threshold, relative, mass_budget,
                                          only_unexplained ? &eligible : nullptr, strong_relative, &drop, removed_mass);
  RemoveMarked(drop, count);
  return count;
}

int GaussianMixture::PruneWith(const GmmParams& params) {
  if (params.prune_rule == PruneRule::kPaper) return Prune(params.delta_w);
  return PruneNegligible(params.delta_w, params.prune_relative, params.prune_mass_budget, nullptr,
                         params.prune_rule == PruneRule::kUnexplained, params.prune_strong_relative);
}

int GaussianMixture::RemoveImpossible(const CollisionMap& map) {
  std::vector<Mode> kept;
  for (const Mode& m : modes_)
    if (!map.IsPointBlocked(Position(m.g.mean))) kept.push_back(m);
  const int removed = static_cast<int>(modes_.size() - kept.size());
  if (kept.empty()) return 0;  // every hypothesis is impossible: keep the belief rather than nothing
  modes_ = std::move(kept);
  Normalize();
  return removed;
}

int GaussianMixture::RemoveColliding(const CollisionMap& map, double robot_radius_m, double margin_sigmas,
                                     double min_margin_m) {
  auto impossible = [&](const Mode& m) {
    const double sigma = std::sqrt(std::max(0.0, MaxPositionVariance(m.g.cov)));
    const double radius = std::max(0.0, robot_radius_m - std::max(min_margin_m, margin_sigmas * sigma));
    return radius > 0.0 ? !map.IsDiskFree(Position(m.g.mean), radius) : map.IsPointBlocked(Position(m.g.mean));
  };
  bool any = false;
  for (std::size_t i = 0; i < modes_.size() && !any; ++i) any = impossible(modes_[i]);
  if (!any) return 0;
  std::vector<Mode> kept;
  for (const Mode& m : modes_)
    if (!impossible(m)) kept.push_back(m);
  const int removed = static_cast<int>(modes_.size() - kept.size());
  if (kept.empty()) return 0;
  modes_ = std::move(kept);
  Normalize();
  return removed;
}

namespace {

// How far the robot disk at x can drive straight along x's heading before it touches an obstacle:
// marched in 5 mm steps up to `reach` (reach: it does not touch within it), then bisected to 0.1 mm
// (a smooth function of x for the numerical Jacobian below).
double ContactDistance(const CollisionMap& map, const Pose& x, double radius, double reach) {
  const Vec2 d(std::cos(x[2]), std::sin(x[2]));
  const Vec2 p = Position(x);
  if (!map.IsDiskFree(p, radius)) return 0.0;
  for (double s = 0.005; s < reach + 0.005; s += 0.005) {
    if (map.IsDiskFree(p + s * d, radius)) continue;
    double free = s - 0.005, hit = s;
    while (hit - free > 1e-4) {
      const double mid = 0.5 * (free + hit);
      (map.IsDiskFree(p + mid * d, radius) ? free : hit) = mid;
    }
    return std::min(reach, 0.5 * (free + hit));
  }
  return reach;
}

// The contact as a measurement of the mode: the truth could drive less than one step, `step_m`, before it
// touched, so z = c(x) with c the contact distance, observed as step_m / 2 with a standard deviation of
// step_m / 2 (plus 1 cm), in one EKF update with c's numerical Jacobian (Joseph form). Moves the mean
// along the directions its covariance allows (rotation about a landmark the mode sees, say) rather
// than along its heading alone. No update when c is flat or out of reach, or when the result is not free.
void ContactUpdate(const CollisionMap& map, double radius, double step_m, double reach, Gaussian* g) {
  const double h0 = ContactDistance(map, g->mean, radius, reach);
  if (h0 >= reach) return;
  constexpr double kDelta = 0.005;
  Eigen::RowVector3d jac;
  for (int k = 0; k < 3; ++k) {
    Pose a = g->mean, b = g->mean;
    a[k] += kDelta;
    b[k] -= kDelta;
    jac[k] = (ContactDistance(map, a, radius, reach) - ContactDistance(map, b, radius, reach)) / (2.0 * kDelta);
  }
  if (!(jac.norm() > 1e-6)) return;
  const double sigma_z = 0.5 * step_m + 0.01;
  const double z = 0.5 * step_m;
  const double s = (jac * g->cov * jac.transpose())(0, 0) + sigma_z * sigma_z;
  const Eigen::Vector3d k = g->cov * jac.transpose() / s;
  Pose mean = g->mean + k * (z - h0);
  mean[2] = WrapAngle(mean[2]);
  if (!map.IsDiskFree(Position(mean), radius)) return;
  const Mat3 ikh = Mat3::Identity() - k * jac;
  Mat3 cov = ikh * g->cov * ikh.transpose() + k * (sigma_z * sigma_z) * k.transpose();
  Symmetrize(&cov);
  g->mean = mean;
  g->cov = cov;
}

}  // namespace

int GaussianMixture::ApplyBump(const CollisionMap& map, const UnicycleModel& model, const Control& u,
                               double robot_radius_m, double tolerance_sigmas, double min_tolerance_m,
                               double max_tolerance_m, bool contact_update) {
  std::vector<Mode> kept;
  kept.reserve(modes_.size());
  for (const Mode& m : modes_) {
    Gaussian predicted = m.g;
    EkfPredict(model, u, &predicted);
    const Pose& x = predicted.mean;
    const double sigma = std::sqrt(std::max(0.0, MaxPositionVariance(predicted.cov)));
    const double tol =
        std::clamp(tolerance_sigmas * sigma, min_tolerance_m, std::max(min_tolerance_m, max_tolerance_m));
    if (map.IsDiskFree(Position(x), robot_radius_m + tol)) continue;  // u would not have bumped here
    // It stays where it was: the robot did not move; the contact, as a measurement, moves it towards
    // where the bump says it is (contact_update).
    Mode out = m;
    if (contact_update && u[0] > 0.0)
      ContactUpdate(map, robot_radius_m, u[0] * model.params().dt_s, u[0] * model.params().dt_s + tol + 0.05, &out.g);
    kept.push_back(std::move(out));
  }
  const int removed = static_cast<int>(modes_.size() - kept.size());
  modes_ = std::move(kept);
  if (!modes_.empty()) Normalize();
  return removed;
}

int GaussianMixture::RemoveImpossibleWith(const CollisionMap& map, double robot_radius_m, const GmmParams& params) {
  if (params.impossible_rule == ImpossibleRule::kMeanInObstacle) return RemoveImpossible(map);
  return RemoveColliding(map, robot_radius_m, params.impossible_margin_sigmas, params.impossible_min_margin_m);
}

Mode MergeModes(const std::vector<const Mode*>& parts) {
  M3P_CHECK(!parts.empty(), "MergeModes: nothing to merge");
  const Mode* heaviest = parts.front();
  double wsum = 0.0;
  for (const Mode* m : parts) {
    wsum += m->weight;
    if (m->weight > heaviest->weight) heaviest = m;
  }
  const Pose ref = heaviest->g.mean;
  Pose mean = Pose::Zero();
  for (const Mode* m : parts) {
    Pose d = m->g.mean - ref;
    d[2] = WrapAngle(d[2]);
    mean += (m->weight / wsum) * d;
  }
  mean += ref;
  mean[2] = WrapAngle(mean[2]);
  Mat3 cov = Mat3::Zero();
  for (const Mode* m : parts) {
    Pose d = m->g.mean - mean;
    d[2] = WrapAngle(d[2]);
    cov += (m->weight / wsum) * (m->g.cov + d * d.transpose());
  }
  Symmetrize(&cov);
  Mode out = *heaviest;
  out.g.mean = mean;
  out.g.cov = cov;
  out.weight = wsum;
  // Merged modes are one hypothesis: it has explained everything if one of its parts has.
  for (const Mode* m : parts) out.unexplained = std::min(out.unexplained, m->unexplained);
  return out;
}

namespace {
bool CloseEnough(const Mode& a, const Mode& b, double d2, double angle_rad) {
  return (a.g.mean.head<2>() - b.g.mean.head<2>()).squaredNorm() <= d2 &&
         std::abs(WrapAngle(a.g.mean[2] - b.g.mean[2])) <= angle_rad;
}
}  // namespace

int GaussianMixture::Merge(double distance_m, double angle_rad) {
  if (modes_.size() <= 1) return 0;
  const double d2 = distance_m * distance_m;
  // The common case: no two modes are close and the modes are already in label order, so the
  // result is the belief as it is (the general path below would rebuild it identically).
  bool any = false;
  for (std::size_t i = 0; i < modes_.size() && !any; ++i)
    for (std::size_t j = i + 1; j < modes_.size() && !any; ++j) any = CloseEnough(modes_[i], modes_[j], d2, angle_rad);
  if (!any &&
      std::is_sorted(modes_.begin(), modes_.end(), [](const Mode& x, const Mode& y) { return x.label < y.label; })) {
    Normalize();
    return 0;
  }
  std::vector<std::size_t> order(modes_.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return modes_[a].weight > modes_[b].weight; });
  std::vector<char> used(modes_.size(), 0);
  std::vector<Mode> merged;
  int absorbed = 0;
  for (std::size_t oi = 0; oi < order.size(); ++oi) {
    const std::size_t a = order[oi];
    if (used[a]) continue;
    used[a] = 1;
    std::vector<const Mode*> group{&modes_[a]};
    for (std::size_t oj = oi + 1; oj < order.size(); ++oj) {
      const std::size_t b = order[oj];
      if (used[b]) continue;
      if (CloseEnough(modes_[a], modes_[b], d2, angle_rad)) {
        used[b] = 1;
        group.push_back(&modes_[b]);
      }
    }
    absorbed += static_cast<int>(group.size()) - 1;
    merged.push_back(group.size() == 1 ? modes_[a] : MergeModes(group));
  }
  // Keep the original relative order of the survivors (by the index of their heaviest part is
  // what `order` gives; restore index order for stable reporting).
  std::stable_sort(merged.begin(), merged.end(), [](const Mode& x, const Mode& y) { return x.label < y.label; });
  modes_ = std::move(merged);
  Normalize();
  return absorbed;
}

GmmUpdateStats GaussianMixture::Update(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                                       const GmmParams& params, double dt_s, const Executor& ex) {
  return UpdateImpl(sensor, z, params, dt_s, 0.0, 0.0, false, ex);
}

GmmUpdateStats GaussianMixture::UpdateRelative(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                                               const GmmParams& params, double dt_s, double relative_delta_w,
                                               double explained_relative_delta_w, const Executor& ex) {
  return UpdateImpl(sensor, z, params, dt_s, relative_delta_w, explained_relative_delta_w, true, ex);
}

GmmUpdateStats GaussianMixture::UpdateImpl(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                                           const GmmParams& params, double dt_s, double threshold,
                                           double explained_threshold, bool relative, const Executor& ex) {
  GmmUpdateStats stats;
  stats.modes_before = static_cast<int>(modes_.size());
  if (modes_.empty()) return stats;
  const std::size_t n = modes_.size();
  // Up to 16 modes (every belief NBM3P plans with) the scratch lives on the stack: no allocation
  // per update in the rollouts, which run this millions of times.
  boost::container::small_vector<MeasurementFit, 16> fits(n);
  ex.ForEach(n, params.parallel_grain,
             [&](std::size_t i) { fits[i] = UpdateWithObservations(sensor, z, params.measurement, &modes_[i].g); });

  // Eq. 2 in the log domain, then Algorithm 2's gamma.
  boost::container::small_vector<double, 16> logw(n);
  double max_logw = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i) {
    logw[i] = std::log(modes_[i].weight) - 0.5 * fits[i].mahalanobis_sq;
    max_logw = std::max(max_logw, logw[i]);
  }
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) sum += std::exp(logw[i] - max_logw);
  for (std::size_t i = 0; i < n; ++i) {
    double w = std::exp(logw[i] - max_logw) / sum;  // w'_{i,k+1}, normalised
    const MeasurementFit& f = fits[i];
    Mode& m = modes_[i];
    if (f.n_unexpected > 0 || f.n_missed > 0 || f.n_predicted != f.n_matched) ++m.unexplained;
    if (f.n_predicted != f.n_observed || f.n_predicted != f.n_matched) {
      const double alpha = std::max(1 + f.n_observed - f.n_matched, 1 + f.n_predicted - f.n_matched);
      m.beta += dt_s;
      w *= std::exp(-params.gamma_rate * alpha * m.beta);
    } else {
      m.beta = std::max(0.0, m.beta - 1.0);
    }
    m.weight = std::max(w, std::numeric_limits<double>::min());
  }
  Normalize();
  if (relative && params.prune_rule == PruneRule::kPaper) {
    double wmax = 0.0;
    for (const Mode& m : modes_) wmax = std::max(wmax, m.weight);
    stats.pruned = Prune(threshold * wmax);
  } else if (relative) {
    // kUnexplained: a mode that explained every observation goes only below explained_threshold (at or
    // above threshold that is every light mode, the rule of the other prune rules).
    stats.pruned = PruneNegligible(1.0, threshold, params.prune_mass_budget, &stats.pruned_mass,
                                   params.prune_rule == PruneRule::kUnexplained, explained_threshold);
  } else if (params.prune_rule != PruneRule::kPaper) {
    stats.pruned = PruneNegligible(params.delta_w, params.prune_relative, params.prune_mass_budget, &stats.pruned_mass,
                                   params.prune_rule == PruneRule::kUnexplained, params.prune_strong_relative);
  } else {
    stats.pruned = PruneWith(params);
  }
  stats.merged = Merge(params.merge_distance_m, params.merge_angle_rad);
  stats.modes_after = static_cast<int>(modes_.size());
  return stats;
}

const ParamDecls<GmmParams>& GmmParamDecls() {
  static const ParamDecls<GmmParams> decls = [] {
    ParamDecls<GmmParams> d;
    // --- Gaussian mixture (eq. 1-3, Algorithm 2) ---
    d.Real("delta_w", "", 0, 1, "modes below this normalised weight are removed", &GmmParams::delta_w).Probe("0");
    d.Real("gamma_rate", "", 0, 1e6, "c of Algorithm 2's gamma = exp(-c alpha beta)", &GmmParams::gamma_rate);
    d.Real("merge_distance_m", "m", 0, 100, "merge modes whose positions are closer than this ...",
           &GmmParams::merge_distance_m);
    d.Real("merge_angle_rad", "rad", 0, kPi, "... and whose headings differ by less than this",
           &GmmParams::merge_angle_rad).Probe("3");
    d.Size("parallel_grain", "modes", 1, 1e9, "modes per task when updating in parallel", &GmmParams::parallel_grain).ComputeOnly();
    d.Enum<PruneRule>(
        "prune_rule",
        {{"unexplained", PruneRule::kUnexplained},
         {"negligible", PruneRule::kNegligible},
         {"paper", PruneRule::kPaper}},
        "unexplained: as negligible, and only modes that have failed to explain a measurement (or are below "
        "prune_strong_relative); negligible: remove "
        "light modes only while their total stays within the mass budget (never equally likely ones); paper: every "
        "mode below delta_w",
        &GmmParams::prune_rule);
    d.Real("prune_relative", "", 0, 1, "negligible: a removed mode is also lighter than this x the heaviest",
           &GmmParams::prune_relative);
    d.Real("prune_mass_budget", "", 0, 1, "negligible: the removed modes together weigh at most this",
           &GmmParams::prune_mass_budget);
    d.Real("prune_strong_relative", "", 0, 1,
           "unexplained: a mode lighter than this x the heaviest may go although it explained everything",
           &GmmParams::prune_strong_relative).Probe("0.5");
    d.Enum<ImpossibleRule>(
        "impossible_rule",
        {{"robot_disk", ImpossibleRule::kRobotDisk}, {"mean_in_obstacle", ImpossibleRule::kMeanInObstacle}},
        "a mode is impossible when the robot disk at its mean (shrunk by its uncertainty) collides, or only when the "
        "mean is inside an obstacle",
        &GmmParams::impossible_rule);
    d.Real("impossible_margin_sigmas", "", 0, 100, "robot_disk: shrink the disk by this many sigma_p ...",
           &GmmParams::impossible_margin_sigmas);
    d.Real("impossible_min_margin_m", "m", 0, 10, "... and at least this much", &GmmParams::impossible_min_margin_m);
    return d;
  }();
  return decls;
}

}  // namespace m3p
