#include "m3p/belief/lost_detector.hpp"

#include <boost/math/distributions/chi_squared.hpp>
#include <limits>

namespace m3p {

double ChiSquareQuantile(double probability, int dof) {
  if (dof <= 0) return std::numeric_limits<double>::infinity();
  return boost::math::quantile(boost::math::chi_squared(static_cast<double>(dof)), probability);
}

bool LostDetector::Add(const MeasurementFit& fit) {
  const int unexplained = fit.n_unexpected + fit.n_missed;
  window_.push_back({fit.matched_nis + p_.unmatched_mahalanobis_sq * unexplained, 2 * (fit.n_matched + unexplained)});
  while (static_cast<int>(window_.size()) > p_.window) window_.pop_front();
  return Lost();
}

double LostDetector::WindowStatistic() const {
  double s = 0.0;
  for (const Entry& e : window_) s += e.statistic;
  return s;
}

int LostDetector::WindowDof() const {
  int d = 0;
  for (const Entry& e : window_) d += e.dof;
  return d;
}

double LostDetector::Threshold() const { return ChiSquareQuantile(1.0 - p_.false_alarm_probability, WindowDof()); }

bool LostDetector::Lost() const {
  if (static_cast<int>(window_.size()) < p_.window) return false;
  const int dof = WindowDof();
  return dof > 0 && WindowStatistic() > Threshold();
}

const ParamDecls<LostDetectorParams>& LostDetectorParamDecls() {
  static const ParamDecls<LostDetectorParams> decls = [] {
    ParamDecls<LostDetectorParams> d;
    // --- Lost detection ---
    d.Int("window", "steps", 1, 100000, "innovation window", &LostDetectorParams::window).Probe("1000");
    d.Real("false_alarm_probability", "", 1e-300, 1, "false alarm probability per window",
           &LostDetectorParams::false_alarm_probability).Probe("0.5");
    d.Real("unmatched_mahalanobis_sq", "", 0, 1e9, "statistic per unexplained measurement",
           &LostDetectorParams::unmatched_mahalanobis_sq).Probe("0");
    return d;
  }();
  return decls;
}

}  // namespace m3p
