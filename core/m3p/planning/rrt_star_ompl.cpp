// OMPL's RRTstar backend of PlanRrtStar (rrt_star.hpp): one run, seeded from the stream key.
#include "m3p/planning/rrt_star.hpp"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateSampler.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/SE2StateSpace.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <mutex>

#include "m3p/common/error.hpp"
#include "m3p/common/rng.hpp"

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace m3p {

namespace {

Vec2 XY(const ob::State* s) {
  const auto* se2 = s->as<ob::SE2StateSpace::StateType>();
  return Vec2(se2->getX(), se2->getY());
}

class DiskValidityChecker final : public ob::StateValidityChecker {
 public:
  DiskValidityChecker(const ob::SpaceInformationPtr& si, PlanValidity v) : ob::StateValidityChecker(si), v_(v) {}
  bool isValid(const ob::State* s) const override { return si_->satisfiesBounds(s) && v_.StateValid(XY(s)); }

 private:
  PlanValidity v_;
};

// Exact motion check: the robot only translates between positions (heading is irrelevant to a
// disk), so the swept volume is a capsule.
class CapsuleMotionValidator final : public ob::MotionValidator {
 public:
  CapsuleMotionValidator(const ob::SpaceInformationPtr& si, PlanValidity v) : ob::MotionValidator(si), v_(v) {}
  bool checkMotion(const ob::State* a, const ob::State* b) const override {
    if (!si_->isValid(b)) {
      ++invalid_;
      return false;
    }
    if (!v_.MotionValid(XY(a), XY(b))) {
      ++invalid_;
      return false;
    }
    ++valid_;
    return true;
  }
  bool checkMotion(const ob::State* a, const ob::State* b, std::pair<ob::State*, double>& last_valid) const override {
    // Only used by planners that extend to the last valid state (not RRT*); report the start.
    if (checkMotion(a, b)) return true;
    if (last_valid.first) si_->copyState(last_valid.first, a);
    last_valid.second = 0.0;
    return false;
  }

 private:
  PlanValidity v_;
};

class SeededSE2Sampler final : public ob::StateSampler {
 public:
  SeededSE2Sampler(const ob::StateSpace* space, std::uint64_t key) : ob::StateSampler(space), rng_(key) {
    const auto* se2 = space->as<ob::SE2StateSpace>();
    const ob::RealVectorBounds& b = se2->getBounds();
    lo_ = Vec2(b.low[0], b.low[1]);
    hi_ = Vec2(b.high[0], b.high[1]);
  }
  // Each draw is its own statement: the evaluation order of function arguments is unspecified, and
  // the stream must be consumed in the same order by every compiler.
  void sampleUniform(ob::State* s) override {
    auto* se2 = s->as<ob::SE2StateSpace::StateType>();
    const double x = rng_.Uniform(lo_.x(), hi_.x());
    const double y = rng_.Uniform(lo_.y(), hi_.y());
    const double yaw = rng_.Uniform(-kPi, kPi);
    se2->setXY(x, y);
    se2->setYaw(yaw);
  }
  void sampleUniformNear(ob::State* s, const ob::State* near, double distance) override {
    const auto* n = near->as<ob::SE2StateSpace::StateType>();
    auto* se2 = s->as<ob::SE2StateSpace::StateType>();
    const double dx = rng_.Uniform(-distance, distance);
    const double dy = rng_.Uniform(-distance, distance);
    const double dyaw = rng_.Uniform(-distance, distance);
    se2->setXY(std::clamp(n->getX() + dx, lo_.x(), hi_.x()), std::clamp(n->getY() + dy, lo_.y(), hi_.y()));
    se2->setYaw(WrapAngle(n->getYaw() + dyaw));
  }
  void sampleGaussian(ob::State* s, const ob::State* mean, double stddev) override {
    const auto* n = mean->as<ob::SE2StateSpace::StateType>();
    auto* se2 = s->as<ob::SE2StateSpace::StateType>();
    const double dx = stddev * rng_.Normal();
    const double dy = stddev * rng_.Normal();
    const double dyaw = stddev * rng_.Normal();
    se2->setXY(std::clamp(n->getX() + dx, lo_.x(), hi_.x()), std::clamp(n->getY() + dy, lo_.y(), hi_.y()));
    se2->setYaw(WrapAngle(n->getYaw() + dyaw));
  }

 private:
  Rng rng_;
  Vec2 lo_, hi_;
};

// RRT* whose private RNG (goal biasing) is seeded from our stream.
class SeededRRTstar final : public og::RRTstar {
 public:
  SeededRRTstar(const ob::SpaceInformationPtr& si, std::uint64_t key) : og::RRTstar(si) {
    rng_.setLocalSeed(static_cast<std::uint_fast32_t>(Mix64(key) & 0xFFFFFFFFu));
  }
};

void QuietOmpl() {
  static std::once_flag once;
  std::call_once(once, [] { ompl::msg::setLogLevel(ompl::msg::LOG_WARN); });
}

}  // namespace

PlannedPath PlanRrtStarOmplOnce(const CollisionMap& map, double robot_radius_m, const Pose& start, const Pose& goal,
                                const RrtStarParams& params, int iterations, std::uint64_t stream_key) {
  QuietOmpl();
  PlannedPath out;
  const PlanValidity validity = MakePlanValidity(map, robot_radius_m, start, params);
  if (!validity.StateValid(Position(start)) || !validity.StateValid(Position(goal))) return out;

  auto space = std::make_shared<ob::SE2StateSpace>();
  ob::RealVectorBounds bounds(2);
  bounds.setLow(0, map.bounds().x_min);
  bounds.setHigh(0, map.bounds().x_max);
  bounds.setLow(1, map.bounds().y_min);
  bounds.setHigh(1, map.bounds().y_max);
  space->setBounds(bounds);
  space->setSubspaceWeight(1, params.heading_weight);
  auto sampler_count = std::make_shared<std::uint64_t>(0);
  space->setStateSamplerAllocator([stream_key, sampler_count](const ob::StateSpace* s) -> ob::StateSamplerPtr {
    return std::make_shared<SeededSE2Sampler>(s, Mix64(stream_key + (*sampler_count)++));
  });

  auto si = std::make_shared<ob::SpaceInformation>(space);
  si->setStateValidityChecker(std::make_shared<DiskValidityChecker>(si, validity));
  si->setMotionValidator(std::make_shared<CapsuleMotionValidator>(si, validity));
  si->setup();

  ob::ScopedState<ob::SE2StateSpace> s(space), g(space);
  s->setXY(start[0], start[1]);
  s->setYaw(start[2]);
  g->setXY(goal[0], goal[1]);
  g->setYaw(goal[2]);
  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  pdef->setStartAndGoalStates(s, g, params.goal_tolerance);
  pdef->setOptimizationObjective(std::make_shared<ob::PathLengthOptimizationObjective>(si));

  auto planner = std::make_shared<SeededRRTstar>(si, stream_key);
  if (params.range_m > 0.0) planner->setRange(params.range_m);
  planner->setGoalBias(params.goal_bias);
  planner->setRewireFactor(params.rewire_factor);
  planner->setProblemDefinition(pdef);
  planner->setup();

  ob::IterationTerminationCondition itc(static_cast<unsigned>(iterations));
  const ob::PlannerStatus status = planner->solve(itc);
  out.tree_size = static_cast<int>(planner->numIterations());
  if (status != ob::PlannerStatus::EXACT_SOLUTION || !pdef->hasExactSolution()) return out;
  auto* path = pdef->getSolutionPath()->as<og::PathGeometric>();
  out.solved = true;
  out.cost = path->length();
  for (const ob::State* st : path->getStates()) {
    const auto* se2 = st->as<ob::SE2StateSpace::StateType>();
    out.waypoints.emplace_back(se2->getX(), se2->getY(), WrapAngle(se2->getYaw()));
  }
  return out;
}

}  // namespace m3p
