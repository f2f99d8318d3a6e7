#include "m3p/belief/measurement_update.hpp"

#include "m3p/common/error.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <boost/container/small_vector.hpp>
#include <cmath>

namespace m3p {

VisibilityMargins MarginsFor(const Mat3& cov, const MeasurementUpdateParams& params) {
  const double sigma_p = std::sqrt(std::max(0.0, MaxPositionVariance(cov)));
  const double sigma_th = std::sqrt(std::max(0.0, cov(2, 2)));
  VisibilityMargins m;
  m.position_m = std::clamp(params.margin_sigmas * sigma_p, params.margin_min_m, params.margin_max_m);
  m.heading_rad = std::max(params.margin_min_rad, params.margin_sigmas * sigma_th);
  return m;
}

void AssociateById(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                   const std::vector<PredictedLandmark>& predicted, const Gaussian& g, double gate_mahalanobis_sq,
                   std::vector<Association>* out) {
  AssociateByIdWith(
      z, predicted, gate_mahalanobis_sq,
      [&](int o, int k) {
        return InnovationMahalanobisSq(sensor, sensor.landmarks()[predicted[k].landmark].position,
                                       Vec2(z[o].range_m, z[o].bearing_rad), g);
      },
      out);
}

void CountAssociations(const std::vector<PredictedLandmark>& predicted, const std::vector<Association>& assoc,
                       int n_observed, MeasurementFit* fit) {
  fit->n_observed = n_observed;
  fit->n_matched = static_cast<int>(assoc.size());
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
  fit->n_predicted = certain + maybe_matched;
  fit->n_unexpected = fit->n_observed - fit->n_matched;
  fit->n_missed = certain - certain_matched;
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
  const VisibilityMargins margins = MarginsFor(g->cov, params);
  thread_local std::vector<PredictedLandmark> predicted;
  sensor.PredictVisible(g->mean, margins.position_m, margins.heading_rad, &predicted);
  return UpdateWithPredictions(sensor, z, params, predicted, g, update_state);
}

MeasurementFit UpdateWithPredictions(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                                     const MeasurementUpdateParams& params,
                                     const std::vector<PredictedLandmark>& predicted, Gaussian* g, bool update_state) {
  MeasurementFit fit;
  thread_local std::vector<Association> assoc;
  AssociateById(sensor, z, predicted, *g, params.gate_mahalanobis_sq, &assoc);
  CountAssociations(predicted, assoc, static_cast<int>(z.size()), &fit);

  if (params.iterations <= 1) {
    // Sequential updates (on a copy when the state is to be left alone): the summed NIS is the
    // joint innovation's, with the correlation through the shared prior accounted for.
    Gaussian scratch = *g;
    Gaussian* target = update_state ? g : &scratch;
    const bool constrained = params.observability_constrained && assoc.size() == 1;
    for (const Association& a : assoc) {
      const LandmarkObservation& o = z[a.obs];
      const Vec2& l = sensor.landmarks()[a.landmark].position;
      const Vec2 zo(o.range_m, o.bearing_rad);
      fit.matched_nis += constrained ? EkfUpdateLandmarkObservabilityConstrained(sensor, l, zo, target)
                                     : EkfUpdateLandmark(sensor, l, zo, target);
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
  fit.mahalanobis_sq = ChargedMahalanobisSq(fit, params);
  return fit;
}

ParticleLikelihood::ParticleLikelihood(const LandmarkSensor& sensor, const MeasurementUpdateParams& params,
                                       const ParticleKernel& kernel, const VisibilityGrid* grid)
    : sensor_(&sensor),
      params_(params),
      var_m_(kernel.sigma_m * kernel.sigma_m),
      var_rad_(kernel.sigma_rad * kernel.sigma_rad) {
  Mat3 kernel_cov = Mat3::Zero();
  kernel_cov.diagonal() << var_m_, var_m_, var_rad_;
  margins_ = MarginsFor(kernel_cov, params_);
  if (grid != nullptr && grid->margin_m() == sensor.ClampMargin(margins_.position_m)) grid_ = grid;
}

void ParticleLikelihood::LinearizeAt(const std::vector<LandmarkObservation>& z) {
  const SensorParams& sp = sensor_->params();
  linearized_.clear();
  for (const LandmarkObservation& o : z) {
    LinearizedObservation q;
    q.ux = std::cos(o.bearing_rad);
    q.uy = std::sin(o.bearing_rad);
    q.range = o.range_m;
    const double sr = sp.eta_range * o.range_m + sp.sigma_range_m;
    const double sb = sp.eta_bearing * o.range_m + sp.sigma_bearing_rad;
    // The exact S's terms (see Fit) at d = r_o; the bearing term times r_o^2, since the offset
    // across the ray is r_o times the bearing error.
    q.w_along = 1.0 / (sr * sr + var_m_);
    q.w_across = 1.0 / (o.range_m * o.range_m * (sb * sb + var_rad_) + var_m_);
    linearized_.push_back(q);
  }
  linearized_for_ = &z;
}

MeasurementFit ParticleLikelihood::Fit(const std::vector<LandmarkObservation>& z, const Pose& x) const {
  MeasurementFit fit;
  // One thread-local lookup per fit (in a shared library each costs a call).
  struct Scratch {
    std::vector<PredictedLandmark> predicted;
    std::vector<Association> assoc;
  };
  thread_local Scratch scratch;
  std::vector<PredictedLandmark>& predicted = scratch.predicted;
  std::vector<Association>& assoc = scratch.assoc;
  if (grid_ != nullptr) {
    sensor_->PredictVisible(*grid_, x, margins_.heading_rad, &predicted);
  } else {
    sensor_->PredictVisible(x, margins_.position_m, margins_.heading_rad, &predicted);
  }
  if (predicted.empty()) {
    // Nothing expected: every observation is unexplained (what CountAssociations gives for no
    // predictions, without the association pass).
    fit.n_observed = fit.n_unexpected = static_cast<int>(z.size());
    fit.mahalanobis_sq = ChargedMahalanobisSq(fit, params_);
    return fit;
  }
  const SensorParams& sp = sensor_->params();
  const std::vector<Landmark>& landmarks = sensor_->landmarks();
  if (linearized_for_ != nullptr) {
    M3P_CHECK(&z == linearized_for_ && z.size() == linearized_.size(),
              "ParticleLikelihood::Fit: asked with a scan other than the one it was linearised at");
    // The observations' directions in the world frame: u_o = R(theta) (cos b_o, sin b_o), with
    // theta's cosine and sine taken at the first same-ID pair (many particles have none).
    double c = 0.0, s = 0.0;
    bool rotation = false;
    const Vec2 p = Position(x);
    AssociateByIdWith(
        z, predicted, params_.gate_mahalanobis_sq,
        [&](int o, int k) {
          if (!rotation) {
            ApproxSinCos(x[2], &s, &c);
            rotation = true;
          }
          const LinearizedObservation& q = linearized_[static_cast<std::size_t>(o)];
          const double ux = c * q.ux - s * q.uy, uy = s * q.ux + c * q.uy;
          const Vec2 d = landmarks[predicted[k].landmark].position - p;
          const double along = ux * d.x() + uy * d.y() - q.range;
          const double across = ux * d.y() - uy * d.x();
          return along * along * q.w_along + across * across * q.w_across;
        },
        &assoc);
  } else {
    AssociateByIdWith(
        z, predicted, params_.gate_mahalanobis_sq,
        [&](int o, int k) {
          const Vec2 d = landmarks[predicted[k].landmark].position - Position(x);
          const double r2 = d.squaredNorm();
          const double r = std::sqrt(r2);
          const double sr = sp.eta_range * r + sp.sigma_range_m;
          const double sb = sp.eta_bearing * r + sp.sigma_bearing_rad;
          // The pair's S = R + H K H^T, diagonal for the diagonal kernel (see the header).
          const double s_range = sr * sr + var_m_;
          const double e_range = z[o].range_m - r;
          const double range_term = e_range * e_range / s_range;
          // Beyond the gate on range alone: the pair cannot be associated, whatever its bearing.
          if (range_term > params_.gate_mahalanobis_sq) return range_term;
          const double s_bearing = sb * sb + var_m_ / r2 + var_rad_;
          const double e_bearing = WrapAngle(z[o].bearing_rad - WrapAngle(std::atan2(d.y(), d.x()) - x[2]));
          return range_term + e_bearing * e_bearing / s_bearing;
        },
        &assoc);
  }
  CountAssociations(predicted, assoc, static_cast<int>(z.size()), &fit);
  // The pairs' NIS, each with its own S, summed (see the header for why not jointly).
  for (const Association& a : assoc) fit.matched_nis += a.cost;
  fit.mahalanobis_sq = ChargedMahalanobisSq(fit, params_);
  return fit;
}

MeasurementFit FitParticle(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                           const MeasurementUpdateParams& params, const Pose& x, const ParticleKernel& kernel) {
  return ParticleLikelihood(sensor, params, kernel).Fit(z, x);
}

const ParamDecls<MeasurementUpdateParams>& MeasurementUpdateParamDecls() {
  static const ParamDecls<MeasurementUpdateParams> decls = [] {
    ParamDecls<MeasurementUpdateParams> d;
    // --- Measurement update and data association ---
    d.Real("gate_mahalanobis_sq", "", 0, 1e9, "association gate on D^2 (chi2 2 dof 0.9999)",
           &MeasurementUpdateParams::gate_mahalanobis_sq);
    d.Real("unmatched_mahalanobis_sq", "", 0, 1e9, "D^2 charged per unexplained measurement (chi2 2 dof 0.999)",
           &MeasurementUpdateParams::unmatched_mahalanobis_sq);
    d.Real("margin_sigmas", "", 0, 100, "visibility margin in standard deviations of a mode",
           &MeasurementUpdateParams::margin_sigmas).Probe("0");
    d.Real("margin_min_m", "m", 0, 10, "smallest position margin", &MeasurementUpdateParams::margin_min_m).Probe("0.45");
    d.Real("margin_max_m", "m", 0, 10, "largest position margin", &MeasurementUpdateParams::margin_max_m);
    d.Real("margin_min_rad", "rad", 0, kPi, "smallest heading margin", &MeasurementUpdateParams::margin_min_rad).Probe("0.5");
    d.Int("iterations", "", 1, 100, "EKF update iterations (> 1: iterated EKF)", &MeasurementUpdateParams::iterations);
    d.Bool("observability_constrained",
           "a mode that associates one landmark only gains no information about the rotation about it (observability-constrained EKF)",
           &MeasurementUpdateParams::observability_constrained);
    return d;
  }();
  return decls;
}

}  // namespace m3p
