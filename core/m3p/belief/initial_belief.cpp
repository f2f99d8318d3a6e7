#include "m3p/belief/initial_belief.hpp"
#include "m3p/common/trace.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "m3p/belief/measurement_update.hpp"
#include "m3p/common/rng.hpp"

namespace m3p {

namespace {

// A lattice point whose robot disk collides may still own free poses in its cell (a pose hard by a
// wall). The free point of the cell's sub-lattice (wall_subcells x wall_subcells points, the cell
// being [c - s/2, c + s/2)^2) nearest to the cell's centre stands in for it, so that a pose near a
// wall has a sample in its own cell, not only in the next free cell inward.
bool FreePointInCell(const CollisionMap& map, double robot_radius_m, const InitialBeliefParams& params, Vec2* c) {
  const int n = params.wall_subcells;
  const double h = params.spacing_m / n;
  double best_d2 = std::numeric_limits<double>::infinity();
  Vec2 best = *c;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const Vec2 q((*c)[0] - 0.5 * params.spacing_m + (i + 0.5) * h, (*c)[1] - 0.5 * params.spacing_m + (j + 0.5) * h);
      const double d2 = (q - *c).squaredNorm();
      if (d2 >= best_d2) continue;
      if (!map.IsDiskFree(q, robot_radius_m)) continue;
      best_d2 = d2;
      best = q;
    }
  }
  if (!std::isfinite(best_d2)) return false;
  *c = best;
  return true;
}

}  // namespace

namespace {

// The valid lattice as cells: the free cell centres in lattice order and the headings every cell
// carries (pose i is (centres[i / nh], headings[i % nh])), so that Algorithm 1 never materialises the
// poses (at rooms:256, 12 MB whose page faults alone cost more than the collision checks).
struct LatticeCells {
  std::vector<Vec2> centres;
  std::vector<double> headings;
  std::size_t lattice_poses = 0;  ///< every lattice pose, valid or not
  std::size_t size() const { return centres.size() * headings.size(); }
  Pose pose(std::size_t i) const {
    const Vec2& c = centres[i / headings.size()];
    return Pose(c[0], c[1], headings[i % headings.size()]);
  }
};

LatticeCells BuildLatticeCells(const CollisionMap& map, double robot_radius_m, const InitialBeliefParams& params,
                               std::uint64_t seed, const Executor& ex) {
  Rng rng(seed, StreamPurpose::kLattice);
  const double ox = rng.Uniform(0.0, params.spacing_m);
  const double oy = rng.Uniform(0.0, params.spacing_m);
  const double oth = rng.Uniform(0.0, params.heading_step_rad);
  const Bounds& b = map.bounds();
  const int nh = std::max(1, static_cast<int>(std::round(2.0 * kPi / params.heading_step_rad)));
  LatticeCells cells;
  for (int k = 0; k < nh; ++k) cells.headings.push_back(WrapAngle(-kPi + oth + k * (2.0 * kPi / nh)));
  // The lattice's coordinates, by the same running sums as a row-by-row walk (so that the poses are
  // the same to the last bit); then, row by row in parallel, the free cell centres, joined in order.
  std::vector<double> xs, ys;
  for (double y = b.y_min + oy; y <= b.y_max; y += params.spacing_m) ys.push_back(y);
  for (double x = b.x_min + ox; x <= b.x_max; x += params.spacing_m) xs.push_back(x);
  trace::Span span("algorithm1.lattice");
  span.Arg("cells", static_cast<long long>(xs.size() * ys.size()));
  std::vector<std::vector<Vec2>> rows(ys.size());
  ex.ForEach(ys.size(), 1, [&](std::size_t r) {
    for (double x : xs) {
      Vec2 c(x, ys[r]);
      if (!map.IsDiskFree(c, robot_radius_m)) {
        if (params.wall_subcells <= 0 || !FreePointInCell(map, robot_radius_m, params, &c)) continue;
      }
      rows[r].push_back(c);
    }
  });
  for (const std::vector<Vec2>& row : rows) cells.centres.insert(cells.centres.end(), row.begin(), row.end());
  cells.lattice_poses = xs.size() * ys.size() * static_cast<std::size_t>(nh);
  return cells;
}

}  // namespace

std::vector<Pose> SampleLatticePoses(const CollisionMap& map, double robot_radius_m, const InitialBeliefParams& params,
                                     std::uint64_t seed, std::size_t* lattice_poses, const Executor& ex) {
  const LatticeCells cells = BuildLatticeCells(map, robot_radius_m, params, seed, ex);
  std::vector<Pose> out;
  out.reserve(cells.size());
  for (std::size_t i = 0; i < cells.size(); ++i) out.push_back(cells.pose(i));
  if (lattice_poses) *lattice_poses = cells.lattice_poses;
  return out;
}

InitialBeliefResult GenerateInitialBelief(const CollisionMap& map, double robot_radius_m, const LandmarkSensor& sensor,
                                          const UnicycleModel& motion, const GmmParams& gmm,
                                          const InitialBeliefParams& params, std::uint64_t seed, const SenseFn& sense,
                                          const Executor& ex) {
  InitialBeliefResult result;
  const LatticeCells cells = BuildLatticeCells(map, robot_radius_m, params, seed, ex);
  result.lattice_poses = cells.lattice_poses;
  const std::size_t n_samples = cells.size();
  result.samples = n_samples;

  Mat3 sigma0 = Mat3::Zero();
  sigma0(0, 0) = sigma0(1, 1) = params.sigma_position_m * params.sigma_position_m;
  sigma0(2, 2) = params.sigma_heading_rad * params.sigma_heading_rad;

  std::vector<LandmarkObservation> z;
  {
    trace::Span sense_span("algorithm1.sense");
    sense(0, &z);
  }
  std::vector<std::vector<LandmarkObservation>> looks;  // every look, for the batch fit
  if (params.batch_refit_iterations > 0) looks.push_back(z);

  // Prefilter: the likelihood at each sample's prior, without updating it.
  // Left uninitialised (every slot is written below): zeroing half a million doubles first cost 9 ms
  // of page faults on one thread at rooms:256; the prefilter's threads now take them.
  const std::unique_ptr<double[]> score(new double[n_samples]);
  {
    trace::Span prefilter_span("algorithm1.prefilter");
    prefilter_span.Arg("samples", static_cast<long long>(n_samples));
    // What the prediction of visible landmarks does not owe to the heading (reach, distance and
    // occlusion rules) is done once per cell (LandmarkSensor::PreparePosition), the field of view per
    // heading: the same predictions as UpdateWithObservations makes, so the same scores.
    const VisibilityMargins margins = MarginsFor(sigma0, gmm.measurement);
    MeasurementUpdateParams fit_params = gmm.measurement;
    fit_params.iterations = std::max(1, params.prefilter_iterations);
    const std::size_t nh = cells.headings.size();
    const std::size_t grain = std::max<std::size_t>(1, static_cast<std::size_t>(params.parallel_grain) / nh);
    ex.ForRange(cells.centres.size(), grain, [&](std::size_t begin, std::size_t end) {
      LandmarkSensor::PositionView view;
      std::vector<PredictedLandmark> predicted;
      for (std::size_t c = begin; c < end; ++c) {
        sensor.PreparePosition(cells.centres[c], margins.position_m, &view);
        for (std::size_t k = 0; k < nh; ++k) {
          const std::size_t i = c * nh + k;
          sensor.PredictVisibleAt(view, cells.headings[k], margins.heading_rad, &predicted);
          Gaussian g{cells.pose(i), sigma0};
          score[i] = -0.5 * UpdateWithPredictions(sensor, z, fit_params, predicted, &g, /*update_state=*/false)
                                .mahalanobis_sq;
        }
      }
    });
  }
  // The prefilter's survivors, each a mode with the prior covariance.
  GaussianMixture belief = [&] {
    trace::Span select_span("algorithm1.select");
    double best = -std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < n_samples; ++i) best = std::max(best, score[i]);
    std::size_t survivors = 0;
    for (std::size_t i = 0; i < n_samples; ++i) survivors += score[i] >= best - params.prefilter_log_ratio;
    std::vector<Mode> modes;
    modes.reserve(survivors);
    for (std::size_t i = 0; i < n_samples; ++i) {
      if (score[i] < best - params.prefilter_log_ratio) continue;
      Mode m;
      m.g = Gaussian{cells.pose(i), sigma0};
      m.weight = 1.0;
      m.label = static_cast<int>(i);
      modes.push_back(m);
    }
    result.prefilter_survivors = modes.size();
    return GaussianMixture(std::move(modes));
  }();

  GmmParams inner = gmm;
  inner.measurement.iterations = std::max(1, params.iekf_iterations);
  const Control stay(0.0, 0.0);
  int stable = 0;
  int last_count = -1;
  for (int it = 0; it < params.max_iterations; ++it) {
    trace::Span update_span("algorithm1.update");
    update_span.Arg("iteration", it).Arg("modes", static_cast<long long>(belief.size()));
    if (it > 0) {
      sense(it, &z);
      if (params.batch_refit_iterations > 0) looks.push_back(z);
      belief.Predict(motion, stay, ex);
    }
    belief.UpdateRelative(sensor, z, inner, motion.params().dt_s, params.relative_delta_w,
                          params.explained_relative_delta_w, ex);
    const int count = static_cast<int>(belief.size());
    result.modes_per_iteration.push_back(count);
    result.iterations = it + 1;
    stable = (count == last_count) ? stable + 1 : 1;
    last_count = count;
    if (stable >= params.stable_iterations) {
      result.converged = true;
      break;
    }
  }
  belief.PruneWith(gmm);
  if (params.batch_refit_iterations > 0) {
    trace::Span refit_span("algorithm1.batch_refit");
    const Mat3 prior_info = sigma0.inverse();
    auto& modes = belief.mutable_modes();
    ex.ForRange(modes.size(), 8, [&](std::size_t begin, std::size_t end) {
      std::vector<PredictedLandmark> predicted;
      std::vector<Association> assoc;
      for (std::size_t mi = begin; mi < end; ++mi) {
        Mode& m = modes[mi];
        // Every mode of Algorithm 1 comes from one lattice sample (its label, until relabelled below).
        const Pose x0 = cells.pose(static_cast<std::size_t>(m.label));
        // The pairs of each look, associated once at the sequential estimate. (A mode that merged
        // others keeps its own sample's prior: the merges of Algorithm 1 are within 5 cm / 3 degrees.)
        std::vector<std::pair<int, int>> pairs;  // (look, observation); its landmark in `pair_landmark`
        std::vector<int> pair_landmark;
        const VisibilityMargins margins = MarginsFor(m.g.cov, gmm.measurement);
        sensor.PredictVisible(m.g.mean, margins.position_m, margins.heading_rad, &predicted);
        for (std::size_t k = 0; k < looks.size(); ++k) {
          AssociateById(sensor, looks[k], predicted, m.g, gmm.measurement.gate_mahalanobis_sq, &assoc);
          for (const Association& a : assoc) {
            pairs.emplace_back(static_cast<int>(k), a.obs);
            pair_landmark.push_back(a.landmark);
          }
        }
        // The information of the prior and the looks at x, and (with b) the Gauss-Newton gradient.
        const auto linearise = [&](const Pose& x, Mat3* info, Pose* b) {
          *info = prior_info;
          if (b != nullptr) {
            Pose dx0 = x0 - x;
            dx0[2] = WrapAngle(dx0[2]);
            *b = prior_info * dx0;
          }
          for (std::size_t j = 0; j < pairs.size(); ++j) {
            const Vec2& l = sensor.landmarks()[pair_landmark[j]].position;
            const Vec2 h = LandmarkSensor::Measure(x, l);
            const Mat23 hj = LandmarkSensor::Jacobian(x, l);
            const Mat2 r_inv = sensor.NoiseCovariance(h[0]).inverse();
            *info += hj.transpose() * r_inv * hj;
            if (b != nullptr) {
              const LandmarkObservation& o = looks[pairs[j].first][pairs[j].second];
              *b += hj.transpose() * r_inv * Vec2(o.range_m - h[0], WrapAngle(o.bearing_rad - h[1]));
            }
          }
        };
        Pose x = m.g.mean;
        Mat3 info;
        Pose b;
        for (int it = 0; it < params.batch_refit_iterations; ++it) {
          linearise(x, &info, &b);
          const Pose step = info.ldlt().solve(b);
          x += step;
          x[2] = WrapAngle(x[2]);
          if (step.head<2>().norm() < 1e-6 && std::abs(step[2]) < 1e-7) break;
        }
        linearise(x, &info, nullptr);  // the information at the final estimate
        m.g.mean = x;
        m.g.cov = info.inverse();
        Symmetrize(&m.g.cov);
      }
    });
  }
  // Stable, readable labels: modes numbered 0.. in order of their position (x, then y).
  auto& ms = belief.mutable_modes();
  std::sort(ms.begin(), ms.end(), [](const Mode& a, const Mode& b) {
    if (a.g.mean[0] != b.g.mean[0]) return a.g.mean[0] < b.g.mean[0];
    return a.g.mean[1] < b.g.mean[1];
  });
  for (std::size_t i = 0; i < ms.size(); ++i) ms[i].label = static_cast<int>(i);
  for (Mode& m : ms) m.beta = 0.0;
  belief.Normalize();
  result.belief = std::move(belief);
  return result;
}

const ParamDecls<InitialBeliefParams>& InitialBeliefParamDecls() {
  static const ParamDecls<InitialBeliefParams> decls = [] {
    ParamDecls<InitialBeliefParams> d;
    // --- Algorithm 1 ---
    d.Real("spacing_m", "m", 0.05, 100, "lattice spacing in x and y", &InitialBeliefParams::spacing_m);
    d.Real("heading_step_rad", "rad", 0.01, 2 * kPi, "lattice spacing in heading",
           &InitialBeliefParams::heading_step_rad);
    d.Real("sigma_position_m", "m", 1e-4, 100, "Sigma_0 position standard deviation",
           &InitialBeliefParams::sigma_position_m);
    d.Real("sigma_heading_rad", "rad", 1e-4, 2 * kPi, "Sigma_0 heading standard deviation",
           &InitialBeliefParams::sigma_heading_rad);
    d.Int("wall_subcells", "", 0, 64,
          "a lattice point whose robot disk collides is replaced by the free point of its cell nearest to it, "
          "searched on this n x n sub-lattice (0: the point is dropped)",
          &InitialBeliefParams::wall_subcells);
    d.Real("prefilter_log_ratio", "", 0, 1e9, "drop samples whose log-likelihood is this far below the best",
           &InitialBeliefParams::prefilter_log_ratio);
    d.Int("prefilter_iterations", "", 1, 100,
          "iterated-EKF iterations of the prefilter's fit (1: the plain EKF's sequential linearised fit)",
          &InitialBeliefParams::prefilter_iterations);
    d.Real("relative_delta_w", "", 0, 1, "while thousands of modes remain, prune below this fraction of the heaviest",
           &InitialBeliefParams::relative_delta_w).Probe("1e-8");
    d.Real("explained_relative_delta_w", "", 0, 1,
           "with gmm.prune_rule unexplained, a mode that has explained every observation is pruned only below this "
           "fraction of the heaviest (relative_delta_w: the same rule for every mode)",
           &InitialBeliefParams::explained_relative_delta_w).Probe("1e-4");
    d.Int("iekf_iterations", "", 1, 100, "iterated-EKF iterations inside Algorithm 1",
          &InitialBeliefParams::iekf_iterations);
    d.Int("max_iterations", "observations", 1, 10000, "observations Algorithm 1 may use",
          &InitialBeliefParams::max_iterations).Probe("1");
    d.Int("batch_refit_iterations", "", 0, 100,
          "Gauss-Newton iterations of Algorithm 1's final batch fit of each mode to all its looks (0: off, the "
          "sequential fit's modes as they are)",
          &InitialBeliefParams::batch_refit_iterations)
        .Probe("0");
    d.Int("stable_iterations", "observations", 1, 10000,
          "converged = the same mode count this many observations in a row", &InitialBeliefParams::stable_iterations);
    return d;
  }();
  return decls;
}

}  // namespace m3p
