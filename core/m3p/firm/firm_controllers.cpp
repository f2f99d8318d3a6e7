// FIRM's two controllers: the edge TV-LQR that tracks a nominal trajectory and the node stabilizer
// that drives the belief into a node's funnel (contracts in firm.hpp, design in profiles/FIRM.md).

#include <Eigen/Dense>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <utility>

#include "m3p/firm/firm.hpp"
#include "m3p/planning/controls.hpp"

namespace m3p {

namespace {

Control Saturate(const Control& u, const UnicycleParams& p) {
  return Control(std::clamp(u[0], -p.v_max_mps, p.v_max_mps), std::clamp(u[1], -p.omega_max_radps, p.omega_max_radps));
}

}  // namespace

// Finite-horizon LQR on the error e_k = x_k - x_nom_k of the linearised unicycle,
//   e_{k+1} = A_k e_k + B_k du_k,  A_k = df/dx(x_nom_k, u_nom_k),  B_k = df/du = dt [cos th, 0; sin th, 0; 0, 1],
// minimising sum_k (e_k^T W e_k + du_k^T R du_k) + e_N^T W e_N with W = diag(w_pos, w_pos, w_heading) and
// R = w_control I (the terminal cost is the state cost at the target node). Backward recursion:
//   K_k = (R + B^T S B)^-1 B^T S A,  S <- W + A^T S (A - B K_k),  S_N = W.
EdgeController::EdgeController(const Models& models, const Pose& start, std::vector<Control> nominal,
                               const FirmParams& params)
    : models_(models), nominal_(std::move(nominal)) {
  const UnicycleModel& m = *models_.motion;
  const double dt = m.params().dt_s;
  trajectory_ = NominalTrajectory(m, start, nominal_);
  const Mat3 w =
      Eigen::Vector3d(params.lqr_position_weight, params.lqr_position_weight, params.lqr_heading_weight).asDiagonal();
  const Mat2 r = params.lqr_control_weight * Mat2::Identity();
  Mat3 s = w;
  gains_.resize(nominal_.size());
  for (std::size_t k = nominal_.size(); k-- > 0;) {
    const Mat3 a = m.StateJacobian(trajectory_[k], nominal_[k]);
    Mat32 b = Mat32::Zero();
    b(0, 0) = dt * std::cos(trajectory_[k][2]);
    b(1, 0) = dt * std::sin(trajectory_[k][2]);
    b(2, 1) = dt;
    const Eigen::Matrix<double, 2, 3> bts = b.transpose() * s;
    const Mat2 lhs = r + bts * b;
    const Eigen::Matrix<double, 2, 3> gain = lhs.llt().solve(bts * a);
    s = w + a.transpose() * s * (a - b * gain);
    Symmetrize(&s);
    gains_[k] = gain;
  }
}

Control EdgeController::Compute(std::size_t k, const Pose& estimate) const {
  assert(k < nominal_.size());
  Pose e = trajectory_[k] - estimate;
  e[2] = WrapAngle(e[2]);
  return Saturate(nominal_[k] + gains_[k] * e, models_.motion->params());
}

NodeStabilizer::NodeStabilizer(const Models& models, const FirmNode& node, const FirmParams& params)
    : models_(models), node_(node), params_(params) {}

// Far from the node (more than half the funnel's position bound): turn towards it at
// heading_gain x heading error and drive at min(v_max, position_gain x distance), scaled by the cosine
// of the heading error (no forward motion while facing more than 90 degrees away). Close: stand and
// turn to the node's heading at heading_gain x error. Both saturated to the velocity limits.
Control NodeStabilizer::Compute(const Pose& estimate) const {
  const UnicycleParams& p = models_.motion->params();
  const Vec2 d = Position(node_.pose) - Position(estimate);
  const double distance = d.norm();
  Control u;
  if (distance > 0.5 * params_.funnel_position_m) {
    const double heading_error = WrapAngle(std::atan2(d.y(), d.x()) - estimate[2]);
    const double speed = std::min(p.v_max_mps, params_.stabilizer_position_gain * distance);
    u = Control(speed * std::max(0.0, std::cos(heading_error)), params_.stabilizer_heading_gain * heading_error);
  } else {
    u = Control(0.0, params_.stabilizer_heading_gain * WrapAngle(node_.pose[2] - estimate[2]));
  }
  return Saturate(u, p);
}

bool NodeStabilizer::InFunnel(const Gaussian& belief) const {
  if ((Position(belief.mean) - Position(node_.pose)).norm() > params_.funnel_position_m) return false;
  if (std::abs(WrapAngle(belief.mean[2] - node_.pose[2])) > params_.funnel_heading_rad) return false;
  return belief.cov.trace() <= params_.funnel_covariance_factor * node_.stationary_cov.trace() + 1e-4;
}

}  // namespace m3p
