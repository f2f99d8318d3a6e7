#include "m3p/belief/measurement_update.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace m3p {

void AssociateById(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                   const std::vector<PredictedLandmark>& predicted, const Gaussian& g, double gate_mahalanobis_sq,
                   std::vector<Association>* out) {
  out->clear();
  struct Pair {
    double cost;
    int obs, pred;
  };
  thread_local std::vector<Pair> pairs;
  pairs.clear();
  bool duplicates = false;
  for (std::size_t o = 0; o < z.size(); ++o) {
    int same_id = 0;
    for (std::size_t p = 0; p < predicted.size(); ++p) {
      if (predicted[p].id != z[o].id) continue;
      ++same_id;
      const Vec2 zz(z[o].range_m, z[o].bearing_rad);
      const double c = InnovationMahalanobisSq(sensor, sensor.landmarks()[predicted[p].landmark].position, zz, g);
      if (c <= gate_mahalanobis_sq) pairs.push_back({c, static_cast<int>(o), static_cast<int>(p)});
    }
    duplicates |= same_id > 1;
  }
  if (duplicates || pairs.size() > 1) {
    std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
      if (a.cost != b.cost) return a.cost < b.cost;
      if (a.obs != b.obs) return a.obs < b.obs;
      return a.pred < b.pred;
    });
  }
  thread_local std::vector<char> obs_used, pred_used;
  obs_used.assign(z.size(), 0);
  pred_used.assign(predicted.size(), 0);
  for (const Pair& pr : pairs) {
    if (obs_used[pr.obs] || pred_used[pr.pred]) continue;
    obs_used[pr.obs] = pred_used[pr.pred] = 1;
    out->push_back({pr.obs, predicted[pr.pred].landmark});
  }
  // Update in observation order so the result does not depend on the cost ranking's ties.
  std::sort(out->begin(), out->end(), [](const Association& a, const Association& b) { return a.obs < b.obs; });
}

namespace {

constexpr int kMaxBatchRows = 32;
using BatchH = Eigen::Matrix<double, Eigen::Dynamic, 3, 0, kMaxBatchRows, 3>;
using BatchVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxBatchRows, 1>;
using BatchSq = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxBatchRows, kMaxBatchRows>;

// Iterated EKF over a batch of associations (Gauss-Newton on the MAP); returns the NIS of the
// linearisation at the final iterate.
double IteratedBatchUpdate(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                           const Association* begin, int count, int iterations, Gaussian* g) {
  const int m = 2 * count;
  const Pose x0 = g->mean;
  const Mat3 p0 = g->cov;
  Pose xi = x0;
  BatchH h(m, 3);
  BatchVec nu(m);
  BatchSq r = BatchSq::Zero(m, m);
  Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxBatchRows> k(3, m);
  BatchSq s(m, m);
  for (int it = 0; it < iterations; ++it) {
    for (int j = 0; j < count; ++j) {
      const Vec2& l = sensor.landmarks()[begin[j].landmark].position;
      const Vec2 hx = LandmarkSensor::Measure(xi, l);
      const Mat23 hj = LandmarkSensor::Jacobian(xi, l);
      const LandmarkObservation& o = z[begin[j].obs];
      h.block<2, 3>(2 * j, 0) = hj;
      // Linearised innovation about x_i, expressed relative to the prior mean.
      Pose dx = x0 - xi;
      dx[2] = WrapAngle(dx[2]);
      const Vec2 lin = hj * dx;
      nu[2 * j] = o.range_m - hx[0] - lin[0];
      nu[2 * j + 1] = WrapAngle(o.bearing_rad - hx[1]) - lin[1];
      r.block<2, 2>(2 * j, 2 * j) = sensor.NoiseCovariance(hx[0]);
    }
    s = h * p0 * h.transpose() + r;
    k = p0 * h.transpose() * s.inverse();
    Pose next = x0 + k * nu;
    next[2] = WrapAngle(next[2]);
    Pose step = next - xi;
    step[2] = WrapAngle(step[2]);
    xi = next;
    if (step.head<2>().norm() < 1e-6 && std::abs(step[2]) < 1e-7) break;
  }
  const Mat3 ikh = Mat3::Identity() - k * h;
  g->mean = xi;
  g->cov = ikh * p0 * ikh.transpose() + k * r * k.transpose();
  Symmetrize(&g->cov);
  return nu.dot(s.ldlt().solve(nu));
}

}  // namespace

MeasurementFit UpdateWithObservations(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                                      const MeasurementUpdateParams& params, Gaussian* g, bool update_state) {
  MeasurementFit fit;
  const double sigma_p = std::sqrt(std::max(0.0, MaxPositionVariance(g->cov)));
  const double sigma_th = std::sqrt(std::max(0.0, g->cov(2, 2)));
  const double margin_m = std::clamp(params.margin_sigmas * sigma_p, params.margin_min_m, params.margin_max_m);
  const double margin_rad = std::max(params.margin_min_rad, params.margin_sigmas * sigma_th);

  thread_local std::vector<PredictedLandmark> predicted;
  thread_local std::vector<Association> assoc;
  sensor.PredictVisible(g->mean, margin_m, margin_rad, &predicted);
  AssociateById(sensor, z, predicted, *g, params.gate_mahalanobis_sq, &assoc);

  fit.n_observed = static_cast<int>(z.size());
  fit.n_matched = static_cast<int>(assoc.size());
  int certain = 0, certain_matched = 0, maybe_matched = 0;
  for (const PredictedLandmark& p : predicted) {
    const bool matched =
        std::any_of(assoc.begin(), assoc.end(), [&](const Association& a) { return a.landmark == p.landmark; });
    if (p.visibility == Visibility::kYes) {
      ++certain;
      certain_matched += matched;
    } else {
      maybe_matched += matched;
    }
  }
  fit.n_predicted = certain + maybe_matched;
  fit.n_unexpected = fit.n_observed - fit.n_matched;
  fit.n_missed = certain - certain_matched;

  if (params.iterations <= 1) {
    // Sequential updates (on a copy when the state is to be left alone): the summed NIS is the
    // joint innovation's, with the correlation through the shared prior accounted for.
    Gaussian scratch = *g;
    Gaussian* target = update_state ? g : &scratch;
    for (const Association& a : assoc) {
      const LandmarkObservation& o = z[a.obs];
      fit.matched_nis +=
          EkfUpdateLandmark(sensor, sensor.landmarks()[a.landmark].position, Vec2(o.range_m, o.bearing_rad), target);
    }
  } else {
    Gaussian scratch = *g;
    Gaussian* target = update_state ? g : &scratch;
    constexpr int kMaxPerBatch = kMaxBatchRows / 2;
    for (std::size_t b = 0; b < assoc.size(); b += kMaxPerBatch) {
      const int count = static_cast<int>(std::min<std::size_t>(kMaxPerBatch, assoc.size() - b));
      fit.matched_nis += IteratedBatchUpdate(sensor, z, assoc.data() + b, count, params.iterations, target);
    }
  }
  fit.mahalanobis_sq = fit.matched_nis + params.unmatched_mahalanobis_sq * (fit.n_unexpected + fit.n_missed);
  return fit;
}

}  // namespace m3p
