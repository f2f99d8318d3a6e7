// One suite for every registered belief (sim/registry.hpp): the Belief seam's contract
// (belief/belief.hpp), checked the same way for the Gaussian mixture and the particle filter on the
// real world, from the paper's kidnap pose, with the recovery's own data streams.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <map>
#include <memory>
#include <set>

#include "m3p/common/error.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/sim/params.hpp"
#include "m3p/sim/recovery.hpp"
#include "m3p/sim/registry.hpp"
#include "test_support.hpp"

namespace m3p {
namespace {

PlannerConfig ConfigFor(const std::string& belief) {
  // A smaller particle set keeps the suite quick; the properties do not depend on its size.
  std::vector<std::pair<std::string, std::string>> set{{"belief", belief}};
  if (belief == "particles") set.push_back({"pf.initial_particles", "30000"});
  return MakePlannerConfig("nbm3p", set, "belief_test");
}

// The properties every belief keeps after every public mutation.
void ExpectWellFormed(const Belief& b, const std::string& when) {
  const GaussianMixture& h = b.hypotheses();
  ASSERT_FALSE(h.empty()) << when;
  double sum = 0.0;
  std::set<int> labels;
  for (const Mode& m : h.modes()) {
    EXPECT_GT(m.weight, 0.0) << when;
    sum += m.weight;
    EXPECT_TRUE(labels.insert(m.label).second) << when << ": label " << m.label << " twice";
    EXPECT_LE(std::abs(m.g.mean[2]), kPi + 1e-12) << when << ": heading not wrapped";
    EXPECT_LT((m.g.cov - m.g.cov.transpose()).cwiseAbs().maxCoeff(), 1e-12) << when << ": covariance not symmetric";
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Mat3>(m.g.cov).eigenvalues().minCoeff(), 0.0)
        << when << ": covariance not positive definite";
  }
  EXPECT_NEAR(sum, 1.0, 1e-9) << when;
  if (std::string(b.kind()) == "gmm") {
    EXPECT_EQ(b.Localized(), h.size() == 1) << when;
  }
}

struct DriveRun {
  std::vector<std::vector<std::pair<int, Pose>>> history;  // (label, mean) after each step
  bool localized = false;
};

// Generates the belief at the kidnap pose and drives a fixed control sequence along corridor C2
// (the paper's pose faces up it), with the recovery's sensing streams; checks the contract on the way.
DriveRun Drive(const std::string& kind, const Executor& ex, bool check) {
  const Scenario& sc = test::SixCorridor();
  const PlannerConfig config = ConfigFor(kind);
  const std::uint64_t seed = 3;
  const RecoveryWorld world(sc, config, seed);
  std::unique_ptr<Belief> belief = FindRegisteredBelief(kind)->make(world, config, seed);
  EXPECT_STREQ(belief->kind(), kind.c_str());
  RobotState robot{*sc.kidnap, 0};
  const SenseFn sense = [&](int iteration, std::vector<LandmarkObservation>* z) {
    Rng rng(seed, StreamPurpose::kInitialSensing, {0, static_cast<std::uint64_t>(iteration)});
    world.sensor().ObserveNoisy(robot.truth, rng, z);
  };
  const BeliefGenerationStats g = belief->Generate(sense, ex);
  EXPECT_GT(g.samples, 0u);
  EXPECT_GE(g.iterations, 1);
  DriveRun run;
  if (check) ExpectWellFormed(*belief, "after generation");
  RecoveryRecord rec;
  std::vector<LandmarkObservation> z;
  const Control forward{0.5, 0.0};
  for (int k = 0; k < 60; ++k) {
    const StepOutcome out = ExecuteOnTrueRobot(world, seed, forward, &robot, &rec, &z, /*bump_sensing=*/true);
    if (out == StepOutcome::kBumped) {
      BumpEvidence e;
      e.robot_radius_m = sc.robot_radius_m;
      belief->Bump(forward, e, ex);
    } else {
      belief->Move(forward, ex);
    }
    belief->Observe(z, ex);
    if (out != StepOutcome::kBumped)
      belief->ApplyFreeSpace({FreeSpaceEvidence::Rule::kConfigured, sc.robot_radius_m, 0.0, 0.0});
    if (check) ExpectWellFormed(*belief, "after step " + std::to_string(k));
    std::vector<std::pair<int, Pose>> now;
    for (const Mode& m : belief->hypotheses().modes()) now.emplace_back(m.label, m.g.mean);
    run.history.push_back(now);
  }
  run.localized = belief->Localized();
  return run;
}

class BeliefContract : public ::testing::TestWithParam<std::string> {};

TEST_P(BeliefContract, WellFormedThroughGenerationMotionAndObservation) { (void)Drive(GetParam(), Serial(), true); }

// A label names one hypothesis: from one step to the next its mean moves by at most a step's motion
// (0.05 m) plus what one update can shift it.
TEST_P(BeliefContract, LabelsAreStable) {
  const DriveRun run = Drive(GetParam(), Serial(), false);
  int continued = 0;
  for (std::size_t k = 1; k < run.history.size(); ++k) {
    std::map<int, Pose> before(run.history[k - 1].begin(), run.history[k - 1].end());
    for (const auto& [label, mean] : run.history[k]) {
      const auto it = before.find(label);
      if (it == before.end()) continue;
      ++continued;
      EXPECT_LT((Position(mean) - Position(it->second)).norm(), 1.0) << "label " << label << " jumped at step " << k;
    }
  }
  EXPECT_GT(continued, 100);  // hypotheses do carry their labels on
}

TEST_P(BeliefContract, SameResultWithAnyThreadCount) {
  const DriveRun one = Drive(GetParam(), Serial(), false);
  const TbbExecutor four(4);
  const DriveRun many = Drive(GetParam(), four, false);
  ASSERT_EQ(one.history.size(), many.history.size());
  for (std::size_t k = 0; k < one.history.size(); ++k) {
    ASSERT_EQ(one.history[k].size(), many.history[k].size()) << "step " << k;
    for (std::size_t i = 0; i < one.history[k].size(); ++i) {
      EXPECT_EQ(one.history[k][i].first, many.history[k][i].first);
      EXPECT_EQ(one.history[k][i].second, many.history[k][i].second);
    }
  }
}

// The bump measurement keeps only hypotheses that explain it: a robot facing a wall bumps, and every
// surviving hypothesis has an obstacle within reach ahead.
TEST_P(BeliefContract, BumpKeepsOnlyHypothesesThatExplainIt) {
  const Scenario& sc = test::SixCorridor();
  const PlannerConfig config = ConfigFor(GetParam());
  const RecoveryWorld world(sc, config, 5);
  std::unique_ptr<Belief> belief = FindRegisteredBelief(GetParam())->make(world, config, 5);
  RobotState robot{*sc.kidnap, 0};
  const SenseFn sense = [&](int iteration, std::vector<LandmarkObservation>* z) {
    Rng rng(5, StreamPurpose::kInitialSensing, {0, static_cast<std::uint64_t>(iteration)});
    world.sensor().ObserveNoisy(robot.truth, rng, z);
  };
  belief->Generate(sense, Serial());
  RecoveryRecord rec;
  std::vector<LandmarkObservation> z;
  const Control forward{0.5, 0.0};
  int bumps = 0;
  for (int k = 0; k < 400 && bumps == 0; ++k) {
    const StepOutcome out = ExecuteOnTrueRobot(world, 5, forward, &robot, &rec, &z, true);
    BumpEvidence e;
    e.robot_radius_m = sc.robot_radius_m;
    if (out == StepOutcome::kBumped) {
      ++bumps;
      belief->Bump(forward, e, Serial());
    } else {
      belief->Move(forward, Serial());
    }
    belief->Observe(z, Serial());
  }
  ASSERT_EQ(bumps, 1) << "the robot drove up corridor C2 into its end wall";
  ExpectWellFormed(*belief, "after the bump");
  for (const Mode& m : belief->hypotheses().modes()) {
    const Pose ahead = world.motion().Propagate(m.g.mean, forward);
    EXPECT_FALSE(world.map().IsDiskFree(Position(ahead), sc.robot_radius_m + 0.6))
        << "hypothesis " << m.label << " at (" << m.g.mean.transpose() << ") does not explain the bump";
  }
}

TEST(BeliefRegistry, EveryRegisteredBeliefIsNamedDocumentedAndBuilt) {
  ASSERT_GE(RegisteredBeliefs().size(), 2u);
  for (const BeliefRegistration& b : RegisteredBeliefs()) {
    EXPECT_FALSE(b.doc.empty()) << b.name;
    EXPECT_FALSE(b.reads.empty()) << b.name;
    EXPECT_EQ(FindRegisteredBelief(b.name), &b);
  }
  EXPECT_EQ(FindRegisteredBelief("no_such_belief"), nullptr);
}

TEST(BeliefRegistry, OnlyTheMixtureStartsFromAGivenMixture) {
  const Scenario& sc = test::SixCorridor();
  Mode m;
  m.g = Gaussian{*sc.kidnap, Mat3::Identity() * 0.01};
  m.weight = 1.0;
  const GaussianMixture given({m});
  for (const std::string& kind : RegisteredBeliefNames()) {
    const PlannerConfig config = ConfigFor(kind);
    const RecoveryWorld world(sc, config, 1);
    std::unique_ptr<Belief> belief = FindRegisteredBelief(kind)->make(world, config, 1);
    if (kind == "gmm") {
      belief->StartFrom(given);
      EXPECT_EQ(belief->size(), 1u);
      EXPECT_TRUE(belief->Localized());
    } else {
      EXPECT_THROW(belief->StartFrom(given), InputError) << kind;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Registered, BeliefContract, ::testing::ValuesIn(RegisteredBeliefNames()),
                         [](const auto& info) { return info.param; });

}  // namespace
}  // namespace m3p
