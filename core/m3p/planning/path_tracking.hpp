#pragma once
// Continuous unicycle controls that follow a path without stopping (the "track" controls), the
// counterpart of ControlsFromPath's turn-and-drive.
//
// Reference. The waypoints' polyline is cut at its corners, the vertices that turn by more than
// corner_turn_rad; each stretch between corners becomes a G1 curve: its straight segments, with every
// gentler vertex replaced by a circular fillet tangent to both of its segments. A fillet starts
// t = min(max_fillet_tangent_m, half of either segment) before its vertex, so its radius is
// t / tan(|delta| / 2) for a turn delta, and it passes t tan(|delta| / 4) from the vertex (under 8 mm
// for a Ceres path at 0.25 m spacing and curvature <= 1 /m). A dense smooth path is then a chain of arcs
// through its segment midpoints.
//
// Controller. The noise-free robot x_{k+1} = f(x_k, u_k, 0) is simulated while the controls are
// generated (feedback on the nominal state only: the result is an open-loop control sequence, which is
// all that Algorithm 6 and the execution use). At each period the robot's position is projected on the
// reference (progress only moves forward), giving the arc length s, the lateral offset d (left
// positive), the heading error e = theta - theta_ref(s) and the reference curvature kappa(s). The
// commanded path curvature is the classic kinematic path-following law
//   c = kappa cos(e) / (1 - d kappa) - k_d d sin(e) / e - k_theta e,
// for which V = k_d d^2 / 2 + e^2 / 2 decreases along the travelled distance (dV/ds = -k_theta e^2);
// its linearisation d'' + k_theta d' + k_d d = 0 is critically damped at the defaults (k_theta = 4 /m,
// k_d = 4 /m^2: errors settle within about 2 m of travel). The speed is v = v_max, lowered to
// omega_max / |c| where the curvature needs it, and omega = v c: saturation scales v and omega together
// and so keeps the path; (v, omega) always lie within v_max and omega_max. The last period of a
// stretch is shortened so the robot stops on its end.
//
// Corners and the start. Where a stretch begins with a heading error above turn_in_place_above_rad
// (the start, every corner) the robot first turns in place to the stretch's direction (whole periods,
// as ControlsFromPath does). A polyline whose every vertex is a corner therefore gives turn-and-drive.
//
// End. When the noise-free robot ends more than end_tolerance_m from the last waypoint, a straight
// correction (turn, drive, whole periods) takes it there exactly; with align_final_heading it then turns
// in place to the last waypoint's heading. Contract (tested): the noise-free robot ends within
// end_tolerance_m of the last waypoint (in practice within 1e-4 m), with its heading within 1e-9 rad
// when aligned. The caller checks the nominal trajectory for collisions (PlanCandidate does, and falls
// back to turn-and-drive); the tracker itself does not know the map.

#include <string>
#include <vector>

#include "m3p/common/param_decl.hpp"
#include "m3p/common/types.hpp"
#include "m3p/models/unicycle.hpp"

namespace m3p {

struct PathTrackingParams {
  double corner_turn_rad = 0.8;           ///< vertices turning more are corners: stop there and turn in place
  double max_fillet_tangent_m = 0.3;      ///< a fillet starts at most this far before its vertex
  double turn_in_place_above_rad = 0.35;  ///< heading error at a stretch's start above which the robot turns first
  double heading_gain_per_m = 4.0;        ///< k_theta
  double lateral_gain_per_m2 = 4.0;       ///< k_d
  double end_tolerance_m = 0.02;          ///< noise-free end error above which a straight correction is added

  /// Empty if valid; otherwise names the first offending field and what it expects.
  std::string Invalid() const;
};

/// The fields of PathTrackingParams as parameters (sim/params.cpp mounts them as "tracking.*").
const ParamDecls<PathTrackingParams>& PathTrackingParamDecls();

struct TrackedControls {
  std::vector<Control> controls;
  bool ok = false;                     ///< false: the step budget ran out (a bug or a degenerate path)
  double end_error_m = 0.0;            ///< noise-free distance from the last waypoint at the end
  double end_heading_error_rad = 0.0;  ///< ... and heading error (0 unless align_final_heading)
  int turns_in_place = 0;              ///< turns at the start and at corners
  bool corrected = false;              ///< the final straight correction was needed
};

/// Controls that take the noise-free robot from `start` along the waypoints' path (see above).
TrackedControls TrackPath(const Pose& start, const std::vector<Pose>& waypoints, const UnicycleModel& model,
                          const PathTrackingParams& params, bool align_final_heading);

}  // namespace m3p
