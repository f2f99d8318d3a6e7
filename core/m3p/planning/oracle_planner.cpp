#include "m3p/planning/oracle_planner.hpp"

#include <chrono>
#include <algorithm>
#include <cmath>
#include <limits>

#include "m3p/common/format.hpp"
#include "m3p/planning/controls.hpp"

namespace m3p {

namespace {

using Clock = std::chrono::steady_clock;

Pose Compose(const Pose& origin, const Pose& rel) {
  const double c = std::cos(origin[2]), s = std::sin(origin[2]);
  return Pose(origin[0] + c * rel[0] - s * rel[1], origin[1] + s * rel[0] + c * rel[1], WrapAngle(origin[2] + rel[2]));
}

}  // namespace

std::vector<Control> OraclePathControls(const Pose& start, const std::vector<OracleWaypoint>& path,
                                        const UnicycleParams& motion) {
  std::vector<Pose> points;  // world poses, collinear steps merged
  Vec2 at = Position(start);
  double direction = std::numeric_limits<double>::quiet_NaN();
  bool final_turn = false;
  for (const OracleWaypoint& w : path) {
    const Pose x = Compose(start, w.rel);
    const Vec2 d = Position(x) - at;
    if (d.norm() < 1e-9) {  // a turn in place (a limited field of view): turn, then decide again
      points.push_back(x);
      final_turn = true;
      break;
    }
    const double dir = std::atan2(d.y(), d.x());
    if (!points.empty() && !w.bump && std::abs(WrapAngle(dir - direction)) < 1e-9) {
      points.back() = x;  // on along the same line
    } else {
      points.push_back(x);
    }
    direction = dir;
    at = Position(x);
    if (w.bump) break;
  }
  return ControlsFromPath(start, points, motion, final_turn);
}

Decision OraclePlanner::DecideKnowingTruth(const Belief& beliefs, const PlanningContext& ctx,
                                           const DecisionState& state, const Pose& truth) const {
  const GaussianMixture& belief = beliefs.hypotheses();
  const Clock::time_point t0 = Clock::now();
  int right = -1;
  const std::vector<int> wrong = WrongModes(belief, truth, p_.correct_position_m, p_.correct_heading_rad, &right);
  std::vector<Gaussian> modes;
  for (int i : wrong) modes.push_back(belief[i].g);
  OracleRules rules = p_.rules;
  rules.bumped_at_start = state.last_step_bumped;
  const OracleResult r =
      ComputeOracle(ctx.models, p_.oracle, rules, truth, modes, right >= 0 ? &belief[right].g : nullptr);
  std::vector<Control> controls;
  if (!r.path.empty()) controls = OraclePathControls(truth, r.path, ctx.models.motion->params());
  if (controls.empty()) {
    Decision d = NearestInformativePlanner(p_.fallback).Decide(beliefs, ctx, state);
    d.record.kind = "oracle_fallback";
    d.record.targets_s = Seconds(t0, Clock::now());
    return d;
  }
  Decision d;
  d.record.kind = "oracle";
  // The truth's path: the witness plans in the true robot's frame.
  d.candidates.push_back(MotionPolicy(*ctx.models.motion, right >= 0 ? right : static_cast<int>(belief.MostLikely()),
                                      truth, std::move(controls), r.path_length_m));
  d.choice = SingleChoice(static_cast<int>(belief.size()), r.distance_m, static_cast<double>(wrong.size()), 0.0, true);
  for (int i : wrong) d.accepted.push_back(belief[i].label);
  std::sort(d.accepted.begin(), d.accepted.end());
  d.record.targets_s = Seconds(t0, Clock::now());
  return d;
}

}  // namespace m3p
