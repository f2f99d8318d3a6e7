#pragma once
// Lost detection from the innovation of the single-Gaussian estimator.
//
// Each step contributes its normalised innovation squared (the matched pairs' NIS) plus
// `unmatched_mahalanobis_sq` for every unexplained measurement (an observation the estimator cannot
// associate, or a landmark it was certain to see and did not), with 2 degrees of freedom per
// measurement. Over a sliding window of `window` steps the sum is tested against the chi-square
// quantile 1 - false_alarm_probability with the window's degrees of freedom; the robot is lost when
// the window is full and the statistic exceeds the bound. A consistent filter raises a false alarm
// with probability about false_alarm_probability per full window, and the test runs at every step:
// a 2,000-step mission makes about 2,000 tests. At 1e-4 that was a false alarm in about one mission
// in six (the paper's mission, seeds 1-26: 4 ended "lost_again" after a correct recovery, on a
// 4.5-sigma range outlier at a landmark's first sighting or a window NIS of 14.35); at 1e-7 none did,
// and every kidnapping was still detected at the step it happened (an unexplained measurement
// contributes 13.82, a kidnapping several at once).

#include <deque>

#include "m3p/belief/measurement_update.hpp"
#include "m3p/common/param_decl.hpp"

namespace m3p {

struct LostDetectorParams {
  int window = 5;                           ///< steps
  double false_alarm_probability = 1e-7;    ///< per window test (one test per step; see above)
  double unmatched_mahalanobis_sq = 13.82;  ///< contribution of one unexplained measurement
};

/// The fields of LostDetectorParams as parameters (sim/params.cpp mounts them as "lost_detector.*").
const ParamDecls<LostDetectorParams>& LostDetectorParamDecls();

class LostDetector {
 public:
  explicit LostDetector(LostDetectorParams params = {}) : p_(params) {}

  /// Adds one step's fit; returns true when the robot is declared lost.
  bool Add(const MeasurementFit& fit);
  void Reset() { window_.clear(); }

  double WindowStatistic() const;
  int WindowDof() const;
  /// The chi-square bound for the current window's degrees of freedom (0 dof: +inf).
  double Threshold() const;
  bool Lost() const;

 private:
  struct Entry {
    double statistic;
    int dof;
  };
  LostDetectorParams p_;
  std::deque<Entry> window_;
};

/// Quantile of the chi-square distribution with `dof` degrees of freedom.
double ChiSquareQuantile(double probability, int dof);

}  // namespace m3p
