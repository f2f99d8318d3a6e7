#pragma once
// Data association and the measurement update of one Gaussian (one EKF, one GMM mode), and the
// same rules for one particle (FitParticle): both beliefs predict, associate, count and charge
// through the functions below, so the mixture and the particle filter cannot drift apart.
//
// Data association is by ID. The mode predicts which landmarks it should see (with margins that
// grow with its covariance, see LandmarkSensor::PredictVisible); each observation may pair with a
// predicted landmark of the same ID. When an ID occurs more than once among the predictions (look-
// alike landmarks within range), all same-ID pairs are ranked by their Mahalanobis distance at the
// prior and assigned greedily, cheapest first, each observation and each predicted landmark used at
// most once (ties broken by observation, then landmark index). Pairs beyond the gate are not
// associated: a wrong pairing would corrupt the filter.
//
// The fit of the mode to the observation is the D^2 of eq. 3: the sum of the normalised innovations
// of the associated pairs (with the innovation covariance S = H P H^T + R, computed sequentially so
// that it equals the joint innovation for linear models), plus `unmatched_mahalanobis_sq` for each
// observation without a partner and for each landmark the mode was certain to see but did not.
// The paper leaves the likelihood of unassociated measurements undefined; charging each one the
// gate-like value keeps a mode that explains fewer measurements from outscoring one that explains
// them all (without it, a mode that predicts nothing would never lose weight).

#include <algorithm>
#include <boost/container/small_vector.hpp>
#include <vector>

#include "m3p/belief/gaussian.hpp"
#include "m3p/common/param_decl.hpp"
#include "m3p/models/landmark_sensor.hpp"

namespace m3p {

struct MeasurementUpdateParams {
  double gate_mahalanobis_sq = 18.42;       ///< chi2(2 dof) 0.9999 quantile: association gate
  double unmatched_mahalanobis_sq = 13.82;  ///< chi2(2 dof) 0.999 quantile: D^2 per unexplained measurement
  double margin_sigmas = 3.0;               ///< visibility margin in standard deviations of the mode
  double margin_min_m = 0.05;               ///< smallest position margin
  double margin_max_m = 0.5;                ///< largest position margin
  double margin_min_rad = 0.02;             ///< smallest heading margin
  int iterations = 1;                       ///< > 1: iterated EKF (Gauss-Newton relinearisation)
  /// A hypothesis that associates one landmark only keeps its information about the rotation about
  /// that landmark (EkfUpdateLandmarkObservabilityConstrained; the plain EKF path, iterations 1).
  bool observability_constrained = false;
};

/// The fields of MeasurementUpdateParams as parameters (sim/params.cpp mounts them as "measurement.*").
const ParamDecls<MeasurementUpdateParams>& MeasurementUpdateParamDecls();

struct MeasurementFit {
  double mahalanobis_sq = 0.0;  ///< D^2 of eq. 3 including penalties
  double matched_nis = 0.0;     ///< sum of the associated pairs' NIS
  int n_observed = 0;           ///< n_z of Algorithm 2
  int n_predicted = 0;          ///< n_h: certain predictions plus associated uncertain ones
  int n_matched = 0;            ///< n_{z and h}
  int n_unexpected = 0;         ///< observations without a partner
  int n_missed = 0;             ///< certain predictions not observed
};

/// One association between observation `obs` and landmark index `landmark`.
struct Association {
  int obs = 0;
  int landmark = 0;
  double cost = 0.0;  ///< the pair's Mahalanobis distance squared at the prior (the ranking key)
};

/// The visibility margins of a hypothesis with pose covariance `cov`: `margin_sigmas` standard
/// deviations (largest eigenvalue of the position block; heading), clamped to the parameters' bounds.
/// A particle is a hypothesis with zero (or kernel) covariance and gets the smallest margins.
struct VisibilityMargins {
  double position_m = 0.0;
  double heading_rad = 0.0;
};
VisibilityMargins MarginsFor(const Mat3& cov, const MeasurementUpdateParams& params);

/// The association rule of the header comment over predictions already made, generic in the pair
/// cost: `pair_cost(observation_index, prediction_index)` (an index into `predicted`) returns the pair's Mahalanobis distance
/// squared at the prior of the hypothesis. Every belief (EKF modes, particles) associates through
/// this one function.
template <typename PairCost>
void AssociateByIdWith(const std::vector<LandmarkObservation>& z, const std::vector<PredictedLandmark>& predicted,
                       double gate_mahalanobis_sq, PairCost&& pair_cost, std::vector<Association>* out);

/// Associates z with the landmarks predicted for the EKF hypothesis g (pair cost: the innovation's
/// Mahalanobis distance with S = H P H^T + R).
void AssociateById(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                   const std::vector<PredictedLandmark>& predicted, const Gaussian& g, double gate_mahalanobis_sq,
                   std::vector<Association>* out);

/// The counting rule of eq. 3's charges: fills n_observed, n_matched, n_predicted (certain
/// predictions plus associated 'maybe' ones), n_unexpected and n_missed from the predictions and the
/// associations. matched_nis and mahalanobis_sq are left alone.
void CountAssociations(const std::vector<PredictedLandmark>& predicted, const std::vector<Association>& assoc,
                       int n_observed, MeasurementFit* fit);

/// D^2 of eq. 3 as every belief charges it: the matched NIS plus `unmatched_mahalanobis_sq` per
/// unexplained measurement (unexpected observations and missed certain landmarks).
inline double ChargedMahalanobisSq(const MeasurementFit& fit, const MeasurementUpdateParams& params) {
  return fit.matched_nis + params.unmatched_mahalanobis_sq * (fit.n_unexpected + fit.n_missed);
}

/// Predicts, associates and (when `update_state`) updates g with z. Returns the fit.
MeasurementFit UpdateWithObservations(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                                      const MeasurementUpdateParams& params, Gaussian* g, bool update_state = true);
/// UpdateWithObservations with the landmarks already predicted for g (PredictVisible with
/// MarginsFor(g->cov, params), or its two-stage form: LandmarkSensor::PredictVisibleAt).
MeasurementFit UpdateWithPredictions(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                                     const MeasurementUpdateParams& params,
                                     const std::vector<PredictedLandmark>& predicted, Gaussian* g,
                                     bool update_state = true);

/// Smoothing kernel of a particle's likelihood: the particle x stands for N(x, diag(sigma_m^2,
/// sigma_m^2, sigma_rad^2)). Zero is the textbook point particle.
struct ParticleKernel {
  double sigma_m = 0.0;
  double sigma_rad = 0.0;
};

/// The fit of eq. 3 for particles: the same rules as UpdateWithObservations for a hypothesis
/// N(x, K) with the kernel's covariance K, without a state to update: margins from K, association
/// by ID with the pair cost nu^T S^-1 nu at the prior, S = R + H K H^T (for the diagonal K here
/// H K H^T = diag(sigma_m^2, sigma_m^2 / d^2 + sigma_rad^2) in closed form, with the exact nonlinear
/// innovation nu at x), and the same charges. The matched NIS is the sum of the pairs' costs: exact
/// for the point particle (K = 0: the landmarks' noises are independent). For a kernel it counts the
/// kernel's error once per landmark rather than once (the joint S = H K H^T + R is not block
/// diagonal), which sharpens the smoothed likelihood; the joint form, linearised at x, was measured
/// to be far worse for the coarse kernels of a fresh global set (D^2 of 30-85 for a particle 0.2 m
/// from the truth with landmarks 0.5 m away, against about 10 here), because H changes too much
/// across the kernel for one linearisation.
/// Built once per (sensor, rules, kernel): the margins are the same for every particle.
/// With a VisibilityGrid built for its position margin (`grid`, optional: one whose margin_m() is
/// not this likelihood's margin is not used), the visibility prediction goes through the grid: the
/// same fit, without the occlusion tests the grid settles.
///
/// LinearizeAt(z) switches the pair cost to its linearisation at the observations (the particle
/// filter's `pf.likelihood = fast`; it changes results, so it is measured on results in
/// ALGORITHMS.md): observation o, seen at range r_o and bearing b_o, puts the landmark it saw at
/// the endpoint e_o = p + r_o u_o, u_o = (cos(theta + b_o), sin(theta + b_o)), of the particle
/// (p, theta). A landmark l of its ID at d = l - p is charged
///     ((d . u_o - r_o)^2 / s_range(r_o)) + ((u_o x d)^2 / (r_o^2 s_bearing(r_o))),
/// its offset from the endpoint along the ray (the range error, to first order) and across it
/// (r_o times the bearing error, to first order), with the noises (and the kernel's terms) taken at
/// the observed range r_o rather than the predicted |d|. Everything but u_o's rotation by theta is
/// computed once per scan, so a pair costs a few multiplies: no arctangent, square root or division.
/// Against the exact cost the differences are of second order in the errors (|d| phi^2 / 2 along the
/// ray for a bearing error phi, sin phi for phi across it) and the noise's range at r_o instead of
/// |d|: within the gate at the kernel floor of six_corridor's sensor, a few percent of the cost
/// (tests/fast_likelihood_test.cpp measures it). Association, charges and visibility are unchanged.
class ParticleLikelihood {
 public:
  ParticleLikelihood(const LandmarkSensor& sensor, const MeasurementUpdateParams& params, const ParticleKernel& kernel,
                     const VisibilityGrid* grid = nullptr);
  /// Fit's pair cost from now on is the linearisation at `z` (see above); Fit must be asked with
  /// this z (the same vector, unchanged) from then on.
  void LinearizeAt(const std::vector<LandmarkObservation>& z);
  bool linearized() const { return linearized_for_ != nullptr; }
  MeasurementFit Fit(const std::vector<LandmarkObservation>& z, const Pose& x) const;
  const VisibilityMargins& margins() const { return margins_; }

 private:
  // One observation's terms of the linearised pair cost (body frame: the bearing's unit vector).
  struct LinearizedObservation {
    double ux = 1.0, uy = 0.0;     // (cos b_o, sin b_o)
    double range = 0.0;            // r_o
    double w_along = 0.0;          // 1 / s_range(r_o)
    double w_across = 0.0;         // 1 / (r_o^2 s_bearing(r_o))
  };
  const LandmarkSensor* sensor_;
  MeasurementUpdateParams params_;
  double var_m_, var_rad_;
  VisibilityMargins margins_;
  const VisibilityGrid* grid_ = nullptr;
  const std::vector<LandmarkObservation>* linearized_for_ = nullptr;
  std::vector<LinearizedObservation> linearized_;
};

/// Convenience: ParticleLikelihood(sensor, params, kernel).Fit(z, x).
MeasurementFit FitParticle(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                           const MeasurementUpdateParams& params, const Pose& x, const ParticleKernel& kernel);

// ---- implementation of the template ----

template <typename PairCost>
void AssociateByIdWith(const std::vector<LandmarkObservation>& z, const std::vector<PredictedLandmark>& predicted,
                       double gate_mahalanobis_sq, PairCost&& pair_cost, std::vector<Association>* out) {
  out->clear();
  // Stack scratch for the usual handful of landmarks (no allocation, no thread-local lookup).
  boost::container::small_vector<Association, 16> pairs;
  // The sizes and elements read through locals: the pushes below could otherwise alias them, and
  // the compiler would reload (and re-divide) the sizes on every pair.
  const std::size_t n_z = z.size(), n_predicted = predicted.size();
  const LandmarkObservation* const zs = z.data();
  const PredictedLandmark* const ps = predicted.data();
  boost::container::small_vector<unsigned char, 32> pairs_of_prediction(n_predicted, 0);
  bool conflict = false;  // some observation or prediction is in more than one gated pair
  for (std::size_t o = 0; o < n_z; ++o) {
    int pairs_of_observation = 0;
    const int id = zs[o].id;
    for (std::size_t p = 0; p < n_predicted; ++p) {
      if (ps[p].id != id) continue;
      const double c = pair_cost(static_cast<int>(o), static_cast<int>(p));
      if (!(c <= gate_mahalanobis_sq)) continue;
      // `landmark` holds the prediction's index until the greedy pass below.
      pairs.push_back({static_cast<int>(o), static_cast<int>(p), c});
      conflict |= ++pairs_of_observation > 1;
      conflict |= ++pairs_of_prediction[p] > 1;
    }
  }
  if (!conflict) {
    // Every gated pair is the only one of its observation and of its prediction: the greedy pass
    // would accept them all, and they are already in observation order.
    for (const Association& pr : pairs) out->push_back({pr.obs, ps[pr.landmark].landmark, pr.cost});
    return;
  }
  std::sort(pairs.begin(), pairs.end(), [](const Association& a, const Association& b) {
    if (a.cost != b.cost) return a.cost < b.cost;
    if (a.obs != b.obs) return a.obs < b.obs;
    return a.landmark < b.landmark;
  });
  boost::container::small_vector<char, 32> obs_used(z.size(), 0), pred_used(predicted.size(), 0);
  for (const Association& pr : pairs) {
    if (obs_used[pr.obs] || pred_used[pr.landmark]) continue;
    obs_used[pr.obs] = pred_used[pr.landmark] = 1;
    out->push_back({pr.obs, predicted[pr.landmark].landmark, pr.cost});
  }
  // Update in observation order so the result does not depend on the cost ranking's ties.
  std::sort(out->begin(), out->end(), [](const Association& a, const Association& b) { return a.obs < b.obs; });
}

}  // namespace m3p
