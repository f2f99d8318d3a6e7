// The particle filter's precomputed grids. The grid likelihood (pf.likelihood = grid): LandmarkSensor::BuildVisibilityGrid
// settles the occlusion rule per cell ahead of time, and PredictVisible through the grid gives the
// direct rule's predictions for every pose, on real worlds, omnidirectional and with a limited field
// of view; so ParticleLikelihood gives the same fit and the filter the same weights with either.
// The motion update's FreeDiskGrid: it says free only where CollisionMap::IsDiskFree does.

#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

#include "m3p/belief/measurement_update.hpp"
#include "m3p/belief/particle_filter.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/parallel/tbb_executor.hpp"
#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/params.hpp"
#include "m3p/sim/recovery.hpp"
#include "test_support.hpp"

namespace m3p {
namespace {

// Poses uniform over the bounds and, as many, within 2.5 m of a landmark (where the range and
// shadow boundaries are).
std::vector<Pose> TestPoses(const LandmarkSensor& sensor, int n, std::uint64_t stream) {
  const Bounds& b = sensor.map().bounds();
  Rng rng(StreamKey(stream, StreamPurpose::kMonteCarlo));
  std::vector<Pose> out;
  for (int k = 0; k < n; ++k) {
    Vec2 p(rng.Uniform(b.x_min, b.x_max), rng.Uniform(b.y_min, b.y_max));
    if (k % 2 == 1 && !sensor.landmarks().empty()) {
      const Vec2 l = sensor.landmarks()[rng.UniformInt(sensor.landmarks().size())].position;
      p = l + Vec2(rng.Uniform(-2.5, 2.5), rng.Uniform(-2.5, 2.5));
    }
    out.emplace_back(p.x(), p.y(), rng.Uniform(-kPi, kPi));
  }
  return out;
}

TEST(VisibilityGrid, PredictsWhatPredictVisiblePredicts) {
  long compared = 0, nonempty = 0, maybes = 0, clear = 0, certain = 0, entries = 0;
  for (const char* name : {"six_corridor", "rooms:8", "office:10001"}) {
    const Scenario sc = LoadScenario(name);
    const PlannerConfig config;
    const RecoveryWorld world(sc, config, 1);
    const LandmarkSensor& omni = *world.models().sensor;
    SensorParams limited_params = omni.params();
    limited_params.half_fov_rad = DegToRad(60);
    const LandmarkSensor limited(omni.landmarks(), limited_params, omni.map());
    for (const LandmarkSensor* sensor : {&omni, &limited}) {
      for (double margin_m : {0.0, 0.06, 0.3}) {
        for (double cell_m : {0.1, 0.37}) {
          const VisibilityGrid grid = sensor->BuildVisibilityGrid(margin_m, cell_m);
          entries += static_cast<long>(grid.entries());
          clear += static_cast<long>(grid.clear_entries());
          certain += static_cast<long>(grid.certain_entries());
          // Settled whole only for the omnidirectional sensor (a field of view is checked per pose).
          if (sensor == &limited) EXPECT_EQ(grid.certain_entries(), 0u) << name;
          std::vector<PredictedLandmark> direct, via_grid;
          for (const Pose& x : TestPoses(*sensor, 3000, 23)) {
            for (double margin_rad : {0.0, 0.02}) {
              sensor->PredictVisible(x, margin_m, margin_rad, &direct);
              sensor->PredictVisible(grid, x, margin_rad, &via_grid);
              ASSERT_EQ(direct.size(), via_grid.size())
                  << name << " at " << x.transpose() << " margin " << margin_m << " cell " << cell_m;
              for (std::size_t i = 0; i < direct.size(); ++i) {
                ASSERT_EQ(direct[i].landmark, via_grid[i].landmark) << name << " at " << x.transpose();
                EXPECT_EQ(direct[i].id, via_grid[i].id);
                ASSERT_EQ(direct[i].visibility, via_grid[i].visibility)
                    << name << " at " << x.transpose() << " landmark " << direct[i].landmark << " margin " << margin_m;
                maybes += direct[i].visibility == Visibility::kMaybe;
              }
              nonempty += !direct.empty();
              ++compared;
            }
          }
        }
      }
    }
  }
  std::printf("compared %ld, non-empty %ld, maybe entries %ld; grid entries %ld, clear %ld, certain %ld\n", compared,
              nonempty, maybes, entries, clear, certain);
  EXPECT_GT(nonempty, compared / 4);
  EXPECT_GT(maybes, 1000);
  // The grid settles most entries (else it would not be faster).
  EXPECT_GT(clear, entries / 2);
  // ... and settles many whole (the omnidirectional half of the grids).
  EXPECT_GT(certain, entries / 10);
}

TEST(VisibilityGrid, TheSameGridOnAnyExecutorAndBoundedCells) {
  const Scenario sc = LoadScenario("six_corridor");
  const PlannerConfig config;
  const RecoveryWorld world(sc, config, 1);
  const LandmarkSensor& sensor = *world.models().sensor;
  const VisibilityGrid a = sensor.BuildVisibilityGrid(0.06, 0.1);
  const VisibilityGrid b = sensor.BuildVisibilityGrid(0.06, 0.1, TbbExecutor(2));
  EXPECT_EQ(a.entries(), b.entries());
  EXPECT_EQ(a.clear_entries(), b.clear_entries());
  EXPECT_EQ(a.nx(), b.nx());
  // A cell bound grows the cells, never the grid.
  const VisibilityGrid small = sensor.BuildVisibilityGrid(0.06, 0.1, Serial(), 1000);
  EXPECT_LE(static_cast<long>(small.nx()) * small.ny(), 1000);
  EXPECT_GT(small.cell_m(), 0.1);
  EXPECT_THROW(sensor.BuildVisibilityGrid(0.06, 0.0), std::exception);
}

// The motion update's FreeDiskGrid: where it says a disk is certainly free, IsDiskFree agrees (so
// the filter's collision check gives the same answers), on real worlds, for several radii and cells,
// and it settles most of the free space; the same grid on any executor; the cell bound.
TEST(FreeDiskGrid, CertainlyFreeOnlyWhereTheDiskIsFree) {
  long points = 0, free = 0, certain = 0;
  for (const char* name : {"six_corridor", "rooms:8", "office:10001"}) {
    const Scenario sc = LoadScenario(name);
    const PlannerConfig config;
    const RecoveryWorld world(sc, config, 1);
    const CollisionMap& map = world.map();
    const Bounds& b = map.bounds();
    for (double radius : {0.0, sc.robot_radius_m, 0.5}) {
      for (double cell_m : {0.1, 0.37}) {
        const FreeDiskGrid grid = map.BuildFreeDiskGrid(radius, cell_m);
        EXPECT_GT(grid.free_cells(), 0u) << name;
        Rng rng(StreamKey(41, StreamPurpose::kMonteCarlo));
        for (int k = 0; k < 40000; ++k) {
          // Beyond the bounds by a little too (CertainlyFree must say no there).
          const Vec2 p(rng.Uniform(b.x_min - 0.3, b.x_max + 0.3), rng.Uniform(b.y_min - 0.3, b.y_max + 0.3));
          const bool is_free = map.IsDiskFree(p, radius), says = grid.CertainlyFree(p);
          if (says) ASSERT_TRUE(is_free) << name << " at " << p.transpose() << " radius " << radius << " cell " << cell_m;
          ++points;
          free += is_free;
          certain += says && cell_m == 0.1;
        }
      }
    }
  }
  std::printf("points %ld, free %ld, certainly free (0.1 m cells) %ld\n", points, free, certain);
  // Half the points are on 0.1 m grids: most of their free ones are settled.
  EXPECT_GT(certain, free / 2 * 6 / 10);
  const Scenario sc = LoadScenario("six_corridor");
  const PlannerConfig config;
  const RecoveryWorld world(sc, config, 1);
  const FreeDiskGrid a = world.map().BuildFreeDiskGrid(sc.robot_radius_m, 0.1);
  const FreeDiskGrid c = world.map().BuildFreeDiskGrid(sc.robot_radius_m, 0.1, TbbExecutor(2));
  EXPECT_EQ(a.free_cells(), c.free_cells());
  EXPECT_EQ(a.cells(), c.cells());
  const FreeDiskGrid small = world.map().BuildFreeDiskGrid(sc.robot_radius_m, 0.1, Serial(), 1000);
  EXPECT_LE(small.cells(), 1000u);
  EXPECT_GT(small.cell_m(), 0.1);
  // A radius whose grown disk exceeds the map's largest query radius settles nothing.
  EXPECT_EQ(world.map().BuildFreeDiskGrid(world.map().options().max_radius_m, 0.1).free_cells(), 0u);
  EXPECT_THROW(world.map().BuildFreeDiskGrid(0.2, 0.0), std::exception);
}

// The filter's weights are the same with either likelihood (bit for bit), over an episode's worth
// of motion and measurement updates with resampling, on two threads.
TEST(VisibilityGrid, TheFilterWeighsTheSameWithEitherLikelihood) {
  const Scenario sc = LoadScenario("six_corridor");
  const PlannerConfig config;
  const RecoveryWorld world(sc, config, 1);
  const LandmarkSensor& sensor = *world.models().sensor;
  ParticleFilterParams p = config.particle_filter;
  p.initial_particles = 20000;
  p.min_particles = 2000;
  std::vector<ParticleFilter> filters;
  for (ParticleLikelihoodKind kind : {ParticleLikelihoodKind::kExact, ParticleLikelihoodKind::kGrid}) {
    p.likelihood = kind;
    filters.emplace_back(world.map(), *world.models().motion, sensor, sc.robot_radius_m, p, 7);
  }
  const TbbExecutor ex(2);
  for (ParticleFilter& f : filters) f.InitializeGlobal(ex);
  Pose truth = *sc.kidnap;
  Rng rng(StreamKey(24, StreamPurpose::kMonteCarlo));
  std::vector<LandmarkObservation> z;
  for (int step = 0; step < 40; ++step) {
    const Control u(0.3, step % 10 < 5 ? 0.2 : -0.2);
    const Pose next = world.models().motion->Propagate(truth, u);
    if (world.map().IsDiskFree(Position(next), sc.robot_radius_m)) truth = next;
    sensor.ObserveNoisy(truth, rng, &z);
    for (ParticleFilter& f : filters) {
      f.Predict(u, ex);
      f.Update(z, config.gmm.measurement, ex);
    }
    ASSERT_EQ(filters[0].poses(), filters[1].poses()) << "step " << step;
    ASSERT_EQ(filters[0].log_weights(), filters[1].log_weights()) << "step " << step;
  }
  EXPECT_EQ(filters[0].visibility_grid(), nullptr);
  ASSERT_NE(filters[1].visibility_grid(), nullptr);
}

}  // namespace
}  // namespace m3p
