#pragma once
// Small statistical functions m3p implements itself (no library of ours provides them with a known
// algorithm): the standard normal quantile, used by KLD-sampling's bound and by the studies'
// confidence intervals.

namespace m3p {

/// Phi^{-1}(p), the standard normal quantile, for p in (0, 1); -inf at 0 and +inf at 1, NaN outside
/// [0, 1]. Acklam's rational approximation (relative error < 1.15e-9) followed by one Halley step
/// on Phi(x) - p computed with std::erfc, which brings it to a few ulp over the whole range.
/// Known answers: Phi^{-1}(0.5) = 0, Phi^{-1}(0.975) = 1.959963984540054, Phi^{-1}(0.99) =
/// 2.326347874040841.
double NormalQuantile(double p);

/// The standard normal cumulative distribution Phi(x) = erfc(-x / sqrt(2)) / 2.
double NormalCdf(double x);

}  // namespace m3p
