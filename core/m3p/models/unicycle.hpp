#pragma once
// Unicycle motion model, eq. 10 of the paper:
//   x_{k+1} = x_k + (V_k + n_v) dt cos(theta_k)
//   y_{k+1} = y_k + (V_k + n_v) dt sin(theta_k)
//   theta_{k+1} = theta_k + (omega_k + n_omega) dt
// with w_k = (n_v, n_omega) ~ N(0, Q(u)), Q(u) = diag((eta_v |V| + sigma_v)^2, (eta_omega |omega| + sigma_omega)^2).

#include <Eigen/Core>

#include "m3p/common/rng.hpp"
#include "m3p/common/types.hpp"

namespace m3p {

struct UnicycleParams {
  double dt_s = 0.1;                 ///< control period [s]
  double v_max_mps = 0.5;            ///< |V| limit [m/s]
  double omega_max_radps = 0.6;      ///< |omega| limit [rad/s]
  double sigma_v_mps = 0.006;        ///< speed-independent std of n_v [m/s]
  double eta_v = 0.01;               ///< std of n_v per unit |V| [-]
  double sigma_omega_radps = 0.005;  ///< speed-independent std of n_omega [rad/s]
  double eta_omega = 0.01;           ///< std of n_omega per unit |omega| [-]
};

using Mat32 = Eigen::Matrix<double, 3, 2>;

class UnicycleModel {
 public:
  explicit UnicycleModel(const UnicycleParams& params) : p_(params) {}
  const UnicycleParams& params() const { return p_; }

  /// f(x, u, w) with the heading wrapped.
  Pose Propagate(const Pose& x, const Control& u, const Vec2& w = Vec2::Zero()) const {
    const double v = u[0] + w[0];
    const double om = u[1] + w[1];
    return Pose(x[0] + v * p_.dt_s * std::cos(x[2]), x[1] + v * p_.dt_s * std::sin(x[2]),
                WrapAngle(x[2] + om * p_.dt_s));
  }

  /// A = df/dx at (x, u, 0).
  Mat3 StateJacobian(const Pose& x, const Control& u) const {
    Mat3 a = Mat3::Identity();
    a(0, 2) = -u[0] * p_.dt_s * std::sin(x[2]);
    a(1, 2) = u[0] * p_.dt_s * std::cos(x[2]);
    return a;
  }

  /// G = df/dw at x.
  Mat32 NoiseJacobian(const Pose& x) const {
    Mat32 g = Mat32::Zero();
    g(0, 0) = p_.dt_s * std::cos(x[2]);
    g(1, 0) = p_.dt_s * std::sin(x[2]);
    g(2, 1) = p_.dt_s;
    return g;
  }

  /// Q(u), the covariance of w.
  Mat2 NoiseCovariance(const Control& u) const {
    const double sv = p_.eta_v * std::abs(u[0]) + p_.sigma_v_mps;
    const double so = p_.eta_omega * std::abs(u[1]) + p_.sigma_omega_radps;
    Mat2 q = Mat2::Zero();
    q(0, 0) = sv * sv;
    q(1, 1) = so * so;
    return q;
  }

  /// A draw of w ~ N(0, Q(u)).
  Vec2 SampleNoise(const Control& u, Rng& rng) const {
    const double sv = p_.eta_v * std::abs(u[0]) + p_.sigma_v_mps;
    const double so = p_.eta_omega * std::abs(u[1]) + p_.sigma_omega_radps;
    const double nv = sv * rng.Normal();
    const double no = so * rng.Normal();
    return Vec2(nv, no);
  }

  /// Another draw of w ~ N(0, Q(u)), from one polar-method pair (Rng::NormalPair): the same
  /// distribution as SampleNoise at half the logarithms, for the particle filter's many draws.
  Vec2 SampleNoiseFast(const Control& u, Rng& rng) const {
    const double sv = p_.eta_v * std::abs(u[0]) + p_.sigma_v_mps;
    const double so = p_.eta_omega * std::abs(u[1]) + p_.sigma_omega_radps;
    double a, b;
    rng.NormalPair(&a, &b);
    return Vec2(sv * a, so * b);
  }

  /// True when u respects the velocity limits (with a tolerance for rounding).
  bool WithinLimits(const Control& u) const {
    return std::abs(u[0]) <= p_.v_max_mps * (1 + 1e-9) && std::abs(u[1]) <= p_.omega_max_radps * (1 + 1e-9);
  }

 private:
  UnicycleParams p_;
};

}  // namespace m3p
