#pragma once
// Data association and the measurement update of one Gaussian (one EKF, one GMM mode).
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

#include <vector>

#include "m3p/belief/gaussian.hpp"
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
};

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
};

/// Associates z with the landmarks predicted for g (see the header comment).
void AssociateById(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                   const std::vector<PredictedLandmark>& predicted, const Gaussian& g, double gate_mahalanobis_sq,
                   std::vector<Association>* out);

/// Predicts, associates and (when `update_state`) updates g with z. Returns the fit.
MeasurementFit UpdateWithObservations(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                                      const MeasurementUpdateParams& params, Gaussian* g, bool update_state = true);

}  // namespace m3p
