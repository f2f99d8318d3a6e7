#include "m3p/belief/particle_filter.hpp"
#include "m3p/common/trace.hpp"

#include <algorithm>
#include <boost/container/small_vector.hpp>
#include <cmath>
#include <limits>
#include <numeric>

#include "m3p/common/error.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/common/statistics.hpp"

namespace m3p {

namespace {

constexpr double kNegInf = -std::numeric_limits<double>::infinity();

// Sub-streams of StreamPurpose::kParticleFilter (first stream index).
enum StreamKind : std::uint64_t { kInit = 1, kMotion = 2, kResample = 3, kInject = 4, kRoughen = 5 };

// Rejection draws per pose before the free space is declared too small to sample.
constexpr int kMaxDrawsPerPose = 1000000;

// Kernel generations beyond this share the floor kernel (decay 0.5 from 0.3 m reaches 1 mm in 8).
constexpr int kMaxGenerations = 15;

// A bin grid finer than this (cells) is refused: it would cost more memory than the particles.
constexpr std::size_t kMaxBins = std::size_t{1} << 27;

}  // namespace

void ValidateParticleFilterParams(const ParticleFilterParams& p, const std::string& source) {
  auto positive = [&](double v, const char* field) {
    if (!(v > 0.0) || !std::isfinite(v)) throw InputError(source, field, "a positive finite number");
  };
  if (p.initial_particles < 1) throw InputError(source, "initial_particles", "at least 1");
  if (p.min_particles < 1) throw InputError(source, "min_particles", "at least 1");
  if (p.max_particles < p.min_particles) throw InputError(source, "max_particles", "at least min_particles");
  if (p.block_size < 1) throw InputError(source, "block_size", "at least 1");
  if (!(p.resample_ess_fraction > 0.0 && p.resample_ess_fraction <= 1.0))
    throw InputError(source, "resample_ess_fraction", "a number in (0, 1]");
  positive(p.kld_epsilon, "kld_epsilon");
  if (!(p.kld_confidence > 0.0 && p.kld_confidence < 1.0))
    throw InputError(source, "kld_confidence", "a probability in (0, 1)");
  positive(p.bin_size_m, "bin_size_m");
  positive(p.bin_heading_rad, "bin_heading_rad");
  if (!(p.alpha_slow > 0.0 && p.alpha_slow <= 1.0)) throw InputError(source, "alpha_slow", "a number in (0, 1]");
  if (!(p.alpha_fast > 0.0 && p.alpha_fast <= 1.0)) throw InputError(source, "alpha_fast", "a number in (0, 1]");
  if (!(p.min_injection_fraction >= 0.0 && p.min_injection_fraction < 1.0))
    throw InputError(source, "min_injection_fraction", "a number in [0, 1)");
  if (!(p.kernel.sigma_m >= 0.0) || !std::isfinite(p.kernel.sigma_m))
    throw InputError(source, "kernel_sigma_m", "a non-negative finite number");
  if (!(p.kernel.sigma_rad >= 0.0) || !std::isfinite(p.kernel.sigma_rad))
    throw InputError(source, "kernel_sigma_rad", "a non-negative finite number");
  if (!(p.initial_kernel.sigma_m >= 0.0) || !std::isfinite(p.initial_kernel.sigma_m))
    throw InputError(source, "initial_kernel_sigma_m", "a non-negative finite number");
  if (!(p.initial_kernel.sigma_rad >= 0.0) || !std::isfinite(p.initial_kernel.sigma_rad))
    throw InputError(source, "initial_kernel_sigma_rad", "a non-negative finite number");
  if (!(p.kernel_decay > 0.0 && p.kernel_decay < 1.0)) throw InputError(source, "kernel_decay", "a number in (0, 1)");
  if (!(p.roughening_scale >= 0.0) || !std::isfinite(p.roughening_scale))
    throw InputError(source, "roughening_scale", "a non-negative finite number");
  positive(p.converged_radius_m, "converged_radius_m");
  if (!(p.grid_cell_m >= 0.01 && p.grid_cell_m <= 10.0)) throw InputError(source, "grid_cell_m", "a number in [0.01, 10] (m)");
  if (!(p.min_cluster_weight >= 0.0 && p.min_cluster_weight < 1.0))
    throw InputError(source, "min_cluster_weight", "a number in [0, 1)");
  positive(p.converged_heading_rad, "converged_heading_rad");
}

std::size_t KldSampleBound(std::size_t k, double epsilon, double z) {
  if (k <= 1) return 1;
  const double km1 = static_cast<double>(k - 1);
  const double b = 2.0 / (9.0 * km1);
  const double t = 1.0 - b + std::sqrt(b) * z;
  const double n = km1 / (2.0 * epsilon) * t * t * t;
  if (!(n < 1e18)) return static_cast<std::size_t>(1e18);
  return static_cast<std::size_t>(std::ceil(n));
}

void SystematicResample(const std::vector<double>& w, std::size_t n, double u0, std::vector<std::size_t>* out) {
  if (n == 0 || w.empty()) return;
  // The comb is laid over the actual total so that rounding in the weights' sum cannot leave the
  // last teeth without a particle.
  double total = 0.0;
  for (double x : w) total += x;
  M3P_CHECK(total > 0.0, "SystematicResample: weights sum to zero");
  const double step = total / static_cast<double>(n);
  double tooth = u0 * step;
  double cumulative = w[0];
  std::size_t i = 0;
  const std::size_t last = w.size() - 1;
  for (std::size_t j = 0; j < n; ++j) {
    while (cumulative <= tooth && i < last) cumulative += w[++i];
    // A zero-weight particle can only be reached at the very end through rounding; step back to
    // the last particle that carries weight.
    std::size_t pick = i;
    while (w[pick] <= 0.0 && pick > 0) --pick;
    out->push_back(pick);
    tooth += step;
  }
}

// ---------------------------------------------------------------------------------------------
// PoseBinGrid

PoseBinGrid::PoseBinGrid(const Bounds& bounds, double bin_size_m, double bin_heading_rad)
    : bounds_(bounds), cell_m_(bin_size_m), cell_rad_(bin_heading_rad) {
  nx_ = std::max(1, static_cast<int>(std::ceil(bounds.Width() / cell_m_ - 1e-9)));
  ny_ = std::max(1, static_cast<int>(std::ceil(bounds.Height() / cell_m_ - 1e-9)));
  nh_ = std::max(1, static_cast<int>(std::ceil(2.0 * kPi / cell_rad_ - 1e-9)));
  const std::size_t bins = static_cast<std::size_t>(nx_) * ny_ * nh_;
  if (bins > kMaxBins)
    throw InputError("particle filter", "bin_size_m", "bins coarse enough for at most 2^27 cells over the world");
  slot_.assign(bins, -1);
}

std::size_t PoseBinGrid::BinOf(const Pose& p) const {
  const int ix = std::clamp(static_cast<int>(std::floor((p[0] - bounds_.x_min) / cell_m_)), 0, nx_ - 1);
  const int iy = std::clamp(static_cast<int>(std::floor((p[1] - bounds_.y_min) / cell_m_)), 0, ny_ - 1);
  const int ih = std::clamp(static_cast<int>(std::floor((WrapAngle(p[2]) + kPi) / cell_rad_)), 0, nh_ - 1);
  return (static_cast<std::size_t>(ix) * ny_ + iy) * nh_ + ih;
}

void PoseBinGrid::Reset() {
  for (std::size_t b : occupied_) slot_[b] = -1;
  occupied_.clear();
}

std::size_t PoseBinGrid::CountOccupied(const std::vector<Pose>& poses, const std::vector<double>* weights) {
  Reset();
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (weights && !((*weights)[i] > 0.0)) continue;
    const std::size_t b = BinOf(poses[i]);
    if (slot_[b] < 0) {
      slot_[b] = static_cast<std::int32_t>(occupied_.size());
      occupied_.push_back(b);
    }
  }
  const std::size_t k = occupied_.size();
  Reset();
  return k;
}

std::vector<ParticleCluster> PoseBinGrid::Cluster(const std::vector<Pose>& poses, const std::vector<double>& weights,
                                                  std::vector<int>* particle_cluster) {
  M3P_CHECK(poses.size() == weights.size(), "PoseBinGrid::Cluster: poses and weights differ in size");
  Reset();
  std::vector<std::int32_t> particle_slot(poses.size(), -1);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (!(weights[i] > 0.0)) continue;
    const std::size_t b = BinOf(poses[i]);
    if (slot_[b] < 0) {
      slot_[b] = static_cast<std::int32_t>(occupied_.size());
      occupied_.push_back(b);
    }
    particle_slot[i] = slot_[b];
  }
  // Connected components by breadth-first search over the occupied bins, in order of first
  // occurrence (so component numbers follow the particle order).
  const std::size_t k = occupied_.size();
  std::vector<std::int32_t> component(k, -1);
  std::vector<std::size_t> bins_of_component;
  std::vector<std::int32_t> queue;
  queue.reserve(k);
  int n_components = 0;
  for (std::size_t s = 0; s < k; ++s) {
    if (component[s] >= 0) continue;
    component[s] = n_components;
    queue.clear();
    queue.push_back(static_cast<std::int32_t>(s));
    for (std::size_t head = 0; head < queue.size(); ++head) {
      const std::size_t b = occupied_[queue[head]];
      const int ih = static_cast<int>(b % nh_);
      const int iy = static_cast<int>((b / nh_) % ny_);
      const int ix = static_cast<int>(b / (static_cast<std::size_t>(nh_) * ny_));
      for (int dx = -1; dx <= 1; ++dx) {
        const int jx = ix + dx;
        if (jx < 0 || jx >= nx_) continue;
        for (int dy = -1; dy <= 1; ++dy) {
          const int jy = iy + dy;
          if (jy < 0 || jy >= ny_) continue;
          for (int dh = -1; dh <= 1; ++dh) {
            if (dx == 0 && dy == 0 && dh == 0) continue;
            const int jh = (ih + dh + nh_) % nh_;  // heading bins wrap around
            const std::int32_t t = slot_[(static_cast<std::size_t>(jx) * ny_ + jy) * nh_ + jh];
            if (t >= 0 && component[t] < 0) {
              component[t] = n_components;
              queue.push_back(t);
            }
          }
        }
      }
    }
    bins_of_component.push_back(queue.size());
    ++n_components;
  }

  // Weight, mean (circular for the heading), then the covariance about the mean.
  struct Acc {
    double w = 0.0, x = 0.0, y = 0.0, s = 0.0, c = 0.0;
    std::size_t n = 0, first = 0;
  };
  std::vector<Acc> acc(n_components);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (particle_slot[i] < 0) continue;
    Acc& a = acc[component[particle_slot[i]]];
    const double w = weights[i];
    if (a.n == 0) a.first = i;
    a.w += w;
    a.x += w * poses[i][0];
    a.y += w * poses[i][1];
    a.s += w * std::sin(poses[i][2]);
    a.c += w * std::cos(poses[i][2]);
    ++a.n;
  }
  std::vector<ParticleCluster> clusters(n_components);
  for (int c = 0; c < n_components; ++c) {
    ParticleCluster& out = clusters[c];
    out.weight = acc[c].w;
    out.mean = Pose(acc[c].x / acc[c].w, acc[c].y / acc[c].w, WrapAngle(std::atan2(acc[c].s, acc[c].c)));
    out.particles = acc[c].n;
    out.bins = bins_of_component[c];
  }
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (particle_slot[i] < 0) continue;
    const int c = component[particle_slot[i]];
    ParticleCluster& out = clusters[c];
    Pose d = poses[i] - out.mean;
    d[2] = WrapAngle(d[2]);
    out.cov += weights[i] * (d * d.transpose());
  }
  for (ParticleCluster& out : clusters) {
    out.cov /= out.weight;
    out.cov = (0.5 * (out.cov + out.cov.transpose())).eval();
  }
  // Heaviest first; ties by the component's first particle.
  std::vector<int> order(n_components);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return clusters[a].weight > clusters[b].weight; });
  std::vector<ParticleCluster> sorted;
  sorted.reserve(n_components);
  std::vector<int> rank(n_components);
  for (int r = 0; r < n_components; ++r) {
    sorted.push_back(clusters[order[r]]);
    rank[order[r]] = r;
  }
  if (particle_cluster) {
    particle_cluster->assign(poses.size(), -1);
    for (std::size_t i = 0; i < poses.size(); ++i)
      if (particle_slot[i] >= 0) (*particle_cluster)[i] = rank[component[particle_slot[i]]];
  }
  Reset();
  return sorted;
}

// ---------------------------------------------------------------------------------------------
// ParticleFilter

ParticleFilter::ParticleFilter(const CollisionMap& map, const UnicycleModel& motion, const LandmarkSensor& sensor,
                               double robot_radius_m, ParticleFilterParams params, std::uint64_t seed)
    : map_(&map),
      motion_(&motion),
      sensor_(&sensor),
      robot_radius_m_(robot_radius_m),
      p_((ValidateParticleFilterParams(params, "particle filter parameters"), params)),
      seed_(seed),
      kld_z_(NormalQuantile(p_.kld_confidence)),
      grid_(map.bounds(), p_.bin_size_m, p_.bin_heading_rad) {}

ParticleKernel ParticleFilter::KernelOfGeneration(int generation) const {
  const double shrink = std::pow(p_.kernel_decay, generation);
  return ParticleKernel{std::max(p_.kernel.sigma_m, p_.initial_kernel.sigma_m * shrink),
                        std::max(p_.kernel.sigma_rad, p_.initial_kernel.sigma_rad * shrink)};
}

int ParticleFilter::FloorGeneration() const {
  int g = 0;
  while (g < kMaxGenerations) {
    const ParticleKernel k = KernelOfGeneration(g);
    if (k.sigma_m <= p_.kernel.sigma_m && k.sigma_rad <= p_.kernel.sigma_rad) break;
    ++g;
  }
  return g;
}

void ParticleFilter::DrawFreePoses(std::uint64_t key_kind, std::uint64_t epoch, std::size_t n, std::vector<Pose>* out,
                                   const Executor& ex) const {
  out->resize(n);
  const Bounds& b = map_->bounds();
  ex.ForRange(NumBlocks(n), 1, [&](std::size_t b0, std::size_t b1) {
    for (std::size_t blk = b0; blk < b1; ++blk) {
      Rng rng(seed_, StreamPurpose::kParticleFilter, {key_kind, epoch, static_cast<std::uint64_t>(blk)});
      const std::size_t end = std::min(n, (blk + 1) * p_.block_size);
      for (std::size_t i = blk * p_.block_size; i < end; ++i) {
        for (int attempt = 0;; ++attempt) {
          if (attempt >= kMaxDrawsPerPose)
            throw InputError("particle filter", "free space", "a world whose free space can be sampled");
          const double x = rng.Uniform(b.x_min, b.x_max);  // one draw per statement: fixed order
          const double y = rng.Uniform(b.y_min, b.y_max);
          const double th = rng.Uniform(-kPi, kPi);
          if (map_->IsDiskFree(Vec2(x, y), robot_radius_m_)) {
            (*out)[i] = Pose(x, y, th);
            break;
          }
        }
      }
    }
  });
}

void ParticleFilter::LatticePoses(std::uint64_t epoch, std::vector<Pose>* out) const {
  // The free area, from the free fraction of a 0.1 m grid of points over the bounds.
  const Bounds& b = map_->bounds();
  constexpr double kProbe = 0.1;
  std::size_t free_points = 0, points = 0;
  for (double y = b.y_min + 0.5 * kProbe; y < b.y_max; y += kProbe)
    for (double x = b.x_min + 0.5 * kProbe; x < b.x_max; x += kProbe) {
      ++points;
      free_points += map_->IsDiskFree(Vec2(x, y), robot_radius_m_) ? 1 : 0;
    }
  const double free_area = b.Width() * b.Height() * static_cast<double>(free_points) / static_cast<double>(points);
  // Cells of s x s x (aspect s), aspect = the bins' heading size per metre, holding one pose each:
  // free_area * 2 pi = n * aspect * s^3.
  const double aspect = p_.bin_heading_rad / p_.bin_size_m;
  const double n = static_cast<double>(p_.initial_particles);
  const double s = std::cbrt(std::max(free_area, 1e-6) * 2.0 * kPi / (aspect * n));
  const int headings = std::max(1, static_cast<int>(std::lround(2.0 * kPi / (aspect * s))));
  const double dth = 2.0 * kPi / headings;
  Rng rng(seed_, StreamPurpose::kParticleFilter, {kInit, epoch});
  const double ox = rng.Uniform(0.0, s);  // one draw per statement: fixed order
  const double oy = rng.Uniform(0.0, s);
  const double oth = rng.Uniform(0.0, dth);
  out->clear();
  for (double y = b.y_min + oy; y < b.y_max; y += s)
    for (double x = b.x_min + ox; x < b.x_max; x += s) {
      if (!map_->IsDiskFree(Vec2(x, y), robot_radius_m_)) continue;
      for (int h = 0; h < headings; ++h) out->emplace_back(x, y, WrapAngle(-kPi + oth + h * dth));
    }
  if (out->empty()) throw InputError("particle filter", "free space", "a world whose free space can be sampled");
}

void ParticleFilter::InitializeGlobal(const Executor& ex) {
  if (p_.lattice_initialization)
    LatticePoses(initializations_++, &poses_);
  else
    DrawFreePoses(kInit, initializations_++, p_.initial_particles, &poses_, ex);
  logw_.assign(poses_.size(), -std::log(static_cast<double>(poses_.size())));
  generation_.assign(poses_.size(), 0);
  w_slow_ = w_fast_ = injection_fraction_ = 0.0;
  pending_log_evidence_ = 0.0;
}

void ParticleFilter::SetParticles(std::vector<Pose> poses, std::vector<double> log_weights) {
  M3P_CHECK(poses.size() == log_weights.size(), "ParticleFilter::SetParticles: sizes differ");
  M3P_CHECK(!poses.empty(), "ParticleFilter::SetParticles: no particles");
  poses_ = std::move(poses);
  logw_ = std::move(log_weights);
  for (Pose& p : poses_) p[2] = WrapAngle(p[2]);
  generation_.assign(poses_.size(), static_cast<std::uint8_t>(FloorGeneration()));
  double log_total = 0.0, ess = 0.0;
  NormalizeLogWeights(Serial(), &log_total, &ess);
  M3P_CHECK(std::isfinite(log_total), "ParticleFilter::SetParticles: every weight is zero");
}

std::vector<double> ParticleFilter::Weights() const {
  std::vector<double> w(logw_.size());
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = std::exp(logw_[i]);
  return w;
}

void ParticleFilter::NormalizeLogWeights(const Executor& ex, double* log_total, double* ess) {
  const std::size_t n = logw_.size();
  const std::size_t blocks = NumBlocks(n);
  block_a_.assign(blocks, kNegInf);
  block_b_.assign(blocks, 0.0);
  block_c_.assign(blocks, 0.0);
  weights_.resize(n);
  ex.ForRange(blocks, 1, [&](std::size_t b0, std::size_t b1) {
    for (std::size_t blk = b0; blk < b1; ++blk) {
      double m = kNegInf;
      const std::size_t end = std::min(n, (blk + 1) * p_.block_size);
      for (std::size_t i = blk * p_.block_size; i < end; ++i) m = std::max(m, logw_[i]);
      block_a_[blk] = m;
    }
  });
  double max_logw = kNegInf;
  for (double m : block_a_) max_logw = std::max(max_logw, m);
  if (max_logw == kNegInf) {
    *log_total = kNegInf;
    *ess = 0.0;
    return;
  }
  ex.ForRange(blocks, 1, [&](std::size_t b0, std::size_t b1) {
    for (std::size_t blk = b0; blk < b1; ++blk) {
      double s = 0.0;
      const std::size_t end = std::min(n, (blk + 1) * p_.block_size);
      for (std::size_t i = blk * p_.block_size; i < end; ++i) {
        weights_[i] = std::exp(logw_[i] - max_logw);
        s += weights_[i];
      }
      block_b_[blk] = s;
    }
  });
  double total = 0.0;
  for (double s : block_b_) total += s;  // block order: independent of the thread count
  const double log_norm = max_logw + std::log(total);
  const double inv_total = 1.0 / total;
  ex.ForRange(blocks, 1, [&](std::size_t b0, std::size_t b1) {
    for (std::size_t blk = b0; blk < b1; ++blk) {
      double sq = 0.0;
      const std::size_t end = std::min(n, (blk + 1) * p_.block_size);
      for (std::size_t i = blk * p_.block_size; i < end; ++i) {
        weights_[i] *= inv_total;
        logw_[i] -= log_norm;
        sq += weights_[i] * weights_[i];
      }
      block_c_[blk] = sq;
    }
  });
  double sum_sq = 0.0;
  for (double s : block_c_) sum_sq += s;
  *log_total = log_norm;
  *ess = 1.0 / sum_sq;
}

void ParticleFilter::Predict(const Control& u, const Executor& ex) {
  trace::Span span("pf.predict");
  const std::uint64_t step = motion_steps_++;
  const std::size_t n = poses_.size();
  const std::size_t blocks = NumBlocks(n);
  block_a_.assign(blocks, 0.0);
  if (!free_disk_) {
    // IsDiskFree's answer settled ahead of time where it is certain (the same answers).
    trace::Span grid_span("pf.free_disk_grid");
    free_disk_ = std::make_shared<const FreeDiskGrid>(map_->BuildFreeDiskGrid(robot_radius_m_, p_.grid_cell_m, ex));
    grid_span.Arg("free_cells", static_cast<long long>(free_disk_->free_cells()));
  }
  const FreeDiskGrid& free_disk = *free_disk_;
  ex.ForRange(blocks, 1, [&](std::size_t b0, std::size_t b1) {
    for (std::size_t blk = b0; blk < b1; ++blk) {
      Rng rng(seed_, StreamPurpose::kParticleFilter, {kMotion, step, static_cast<std::uint64_t>(blk)});
      const std::size_t end = std::min(n, (blk + 1) * p_.block_size);
      double ruled_out = 0.0;
      for (std::size_t i = blk * p_.block_size; i < end; ++i) {
        if (logw_[i] == kNegInf) continue;
        poses_[i] = motion_->Propagate(poses_[i], u, motion_->SampleNoiseFast(u, rng));
        const Vec2 q = Position(poses_[i]);
        if (!free_disk.CertainlyFree(q) && !map_->IsDiskFree(q, robot_radius_m_)) {
          logw_[i] = kNegInf;
          ruled_out += 1.0;
        }
      }
      block_a_[blk] = ruled_out;
    }
  });
  double ruled_out = 0.0;
  for (double r : block_a_) ruled_out += r;
  if (ruled_out > 0.0) {
    double log_total = 0.0, ess = 0.0;
    NormalizeLogWeights(ex, &log_total, &ess);
    pending_log_evidence_ += log_total;  // the weights were normalised: log of the mass left
    // Every particle collided: the next Update re-initialises (it sees log_total = -inf).
  }
}

void ParticleFilter::ApplyBump(const Control& u, double tolerance_m, const Executor& ex) {
  const std::uint64_t step = motion_steps_++;
  const std::size_t n = poses_.size();
  const std::size_t blocks = NumBlocks(n);
  block_a_.assign(blocks, 0.0);
  ex.ForRange(blocks, 1, [&](std::size_t b0, std::size_t b1) {
    for (std::size_t blk = b0; blk < b1; ++blk) {
      Rng rng(seed_, StreamPurpose::kParticleFilter, {kMotion, step, static_cast<std::uint64_t>(blk)});
      const std::size_t end = std::min(n, (blk + 1) * p_.block_size);
      double ruled_out = 0.0;
      for (std::size_t i = blk * p_.block_size; i < end; ++i) {
        if (logw_[i] == kNegInf) continue;
        const Pose moved = motion_->Propagate(poses_[i], u, motion_->SampleNoiseFast(u, rng));
        if (map_->IsDiskFree(Position(moved), robot_radius_m_ + tolerance_m)) {
          logw_[i] = kNegInf;
          ruled_out += 1.0;
        }
      }
      block_a_[blk] = ruled_out;
    }
  });
  double ruled_out = 0.0;
  for (double r : block_a_) ruled_out += r;
  if (ruled_out > 0.0) {
    double log_total = 0.0, ess = 0.0;
    NormalizeLogWeights(ex, &log_total, &ess);  // none explained the bump: the next Update re-initialises
    pending_log_evidence_ += log_total;
  }
}

ParticleUpdateStats ParticleFilter::Update(const std::vector<LandmarkObservation>& z,
                                           const MeasurementUpdateParams& rules, const Executor& ex) {
  trace::Span span("pf.update");
  span.Arg("particles", static_cast<long long>(poses_.size()));
  ParticleUpdateStats st;
  const std::uint64_t update = updates_++;
  st.particles_before = poses_.size();
  const std::size_t n = poses_.size();
  // One likelihood per kernel generation (the margins and kernel variances are per generation).
  const int floor_generation = FloorGeneration();
  boost::container::small_vector<ParticleLikelihood, 16> likelihoods;
  for (int g = 0; g <= floor_generation; ++g) likelihoods.emplace_back(*sensor_, rules, KernelOfGeneration(g));
  if (p_.likelihood == ParticleLikelihoodKind::kGrid || p_.likelihood == ParticleLikelihoodKind::kFast) {
    // The particles at the kernel floor (after a few resamplings, nearly all) predict through the
    // grid of the floor's margin; coarser generations, few and short-lived, take the direct path.
    const double margin = sensor_->ClampMargin(likelihoods[floor_generation].margins().position_m);
    if (!visibility_ || visibility_->margin_m() != margin) {
      trace::Span grid_span("pf.visibility_grid");
      visibility_ = std::make_shared<const VisibilityGrid>(sensor_->BuildVisibilityGrid(margin, p_.grid_cell_m, ex));
      grid_span.Arg("entries", static_cast<long long>(visibility_->entries()));
    }
    likelihoods[floor_generation] =
        ParticleLikelihood(*sensor_, rules, KernelOfGeneration(floor_generation), visibility_.get());
    if (p_.likelihood == ParticleLikelihoodKind::kFast) likelihoods[floor_generation].LinearizeAt(z);
  }
  ex.ForRange(NumBlocks(n), 1, [&](std::size_t b0, std::size_t b1) {
    const std::size_t end = std::min(n, b1 * p_.block_size);
    for (std::size_t i = b0 * p_.block_size; i < end; ++i) {
      if (logw_[i] == kNegInf) continue;
      const ParticleLikelihood& likelihood = likelihoods[generation_[i]];
      logw_[i] -= 0.5 * likelihood.Fit(z, poses_[i]).mahalanobis_sq;
    }
  });
  double log_total = 0.0, ess = 0.0;
  NormalizeLogWeights(ex, &log_total, &ess);
  if (log_total == kNegInf) {
    // Every particle was ruled out (collisions): nothing is left of the belief, start again.
    InitializeGlobal(ex);
    st.reinitialized = true;
    st.particles_after = poses_.size();
    st.log_predictive_likelihood = kNegInf;
    return st;
  }
  st.log_predictive_likelihood = log_total;
  st.log_motion_evidence = pending_log_evidence_;
  st.effective_sample_size = ess;

  // Augmented MCL. The predictive likelihood is put on a scale that does not depend on the number
  // of landmarks seen: a correct hypothesis matching m landmarks has E[exp(-D^2/2)] = 2^-m
  // (D^2 ~ chi^2 with 2m degrees of freedom), so w_avg = 2^{n_z} sum_i w_i exp(-D_i^2 / 2) is about
  // 1 for a filter that explains what it sees, however many landmarks are in view.
  if (p_.augmented) {
    // The collision and bump evidence is part of what the weights were told since the last update.
    const double w_avg =
        std::exp(pending_log_evidence_ + log_total + static_cast<double>(z.size()) * std::log(2.0));
    if (w_slow_ == 0.0) {
      w_slow_ = w_avg;
      w_fast_ = w_avg;
    } else {
      w_slow_ += p_.alpha_slow * (w_avg - w_slow_);
      w_fast_ += p_.alpha_fast * (w_avg - w_fast_);
    }
    const double raw = w_slow_ > 0.0 ? std::max(0.0, 1.0 - w_fast_ / w_slow_) : 0.0;
    // Below the threshold the dip of w_fast is read as the observation noise of a healthy filter
    // (see ParticleFilterParams::min_injection_fraction).
    injection_fraction_ = raw > p_.min_injection_fraction ? raw : 0.0;
  }
  pending_log_evidence_ = 0.0;
  st.w_slow = w_slow_;
  st.w_fast = w_fast_;
  st.injection_fraction = injection_fraction_;

  if (ess < p_.resample_ess_fraction * static_cast<double>(n) || injection_fraction_ > 0.0) {
    st.particles_after = ResampleImpl(injection_fraction_, update, ex, &st.occupied_bins, &st.injected);
    st.resampled = true;
  } else {
    st.particles_after = n;
  }
  return st;
}

std::size_t ParticleFilter::Resample(const Executor& ex) {
  trace::Span span("pf.resample");
  std::size_t occupied = 0, injected = 0;
  double log_total = 0.0, ess = 0.0;
  NormalizeLogWeights(ex, &log_total, &ess);
  M3P_CHECK(std::isfinite(log_total), "ParticleFilter::Resample: every weight is zero");
  return ResampleImpl(injection_fraction_, updates_++, ex, &occupied, &injected);
}

std::size_t ParticleFilter::ResampleImpl(double injection_fraction, std::uint64_t update, const Executor& ex,
                                         std::size_t* occupied, std::size_t* injected) {
  // weights_ holds the normalised linear weights (NormalizeLogWeights ran last).
  Rng rng(seed_, StreamPurpose::kParticleFilter, {kResample, update});
  const double u0 = rng.Uniform01();
  const double u_round = rng.Uniform01();
  auto injected_count = [&](std::size_t total) {
    const double expected = injection_fraction * static_cast<double>(total);
    return std::min(total, static_cast<std::size_t>(std::floor(expected + u_round)));
  };
  // Lays the new set for a count n: the systematic comb of n - n_inj teeth, then n_inj injected
  // poses (from the stream (seed, kInject, update, block): the same poses for every n).
  std::size_t laid = 0, laid_injected = 0;
  auto lay = [&](std::size_t n) {
    laid_injected = injected_count(n);
    ancestors_.clear();
    SystematicResample(weights_, n - laid_injected, u0, &ancestors_);
    new_poses_.resize(ancestors_.size());
    for (std::size_t j = 0; j < ancestors_.size(); ++j) new_poses_[j] = poses_[ancestors_[j]];
    DrawFreePoses(kInject, update, laid_injected, &injected_poses_, ex);
    new_poses_.insert(new_poses_.end(), injected_poses_.begin(), injected_poses_.end());
    laid = n;
  };
  std::size_t n = poses_.size();
  // KLD-sampling: k counts the bins that the new set occupies. When the bound asks for more
  // particles than were laid, the set is laid again at the larger count (more teeth can reach more
  // bins), at most a few times; when it asks for fewer, the final set is laid at that count.
  if (p_.kld_sampling) {
    // The hypotheses of the weighted set, each to be kept dense (particles_per_hypothesis).
    std::size_t dense_floor = 0;
    if (p_.particles_per_hypothesis > 0) {
      std::size_t hypotheses = 0;
      for (const ParticleCluster& c : grid_.Cluster(poses_, weights_)) hypotheses += c.weight >= p_.min_cluster_weight;
      dense_floor = p_.particles_per_hypothesis * std::max<std::size_t>(hypotheses, 1);
    }
    for (int round = 0; round < 4; ++round) {
      lay(n);
      const std::size_t k = grid_.CountOccupied(new_poses_);
      *occupied = k;
      const std::size_t wanted = std::clamp(std::max(KldSampleBound(k, p_.kld_epsilon, kld_z_), dense_floor),
                                            p_.min_particles, p_.max_particles);
      const bool done = wanted <= n;
      n = wanted;
      if (done) break;
    }
  }
  if (laid != n) lay(n);
  const std::size_t n_inj = laid_injected;
  // A copy is one generation finer than its ancestor (down to the floor); injected poses start
  // at generation 0 like the global initialisation.
  const std::size_t n_res = new_poses_.size() - n_inj;
  const int floor_generation = FloorGeneration();
  new_generation_.resize(new_poses_.size());
  for (std::size_t j = 0; j < n_res; ++j)
    new_generation_[j] = static_cast<std::uint8_t>(std::min<int>(generation_[ancestors_[j]] + 1, floor_generation));
  std::fill(new_generation_.begin() + static_cast<std::ptrdiff_t>(n_res), new_generation_.end(), 0);
  if (p_.roughen) {
    // Draw from the kernel density estimate sum_i w_i N(x_i, K) rather than from the particles
    // themselves: every copy of an ancestor moves by a draw of the kernel (a copy that would collide
    // stays at its ancestor). Without it, copies of one ancestor stay identical while the robot stands
    // still or moves with little noise, and the filter degenerates.
    ex.ForRange(NumBlocks(n_res), 1, [&](std::size_t b0, std::size_t b1) {
      for (std::size_t blk = b0; blk < b1; ++blk) {
        Rng jitter(seed_, StreamPurpose::kParticleFilter, {kRoughen, update, static_cast<std::uint64_t>(blk)});
        const std::size_t end = std::min(n_res, (blk + 1) * p_.block_size);
        for (std::size_t j = blk * p_.block_size; j < end; ++j) {
          // While annealing, a copy is drawn from its ancestor's kernel density at the copy's (finer)
          // kernel; at the floor the jitter is roughening_scale times the floor kernel.
          const ParticleKernel k = KernelOfGeneration(new_generation_[j]);
          const double scale = generation_[ancestors_[j]] < floor_generation ? 1.0 : p_.roughening_scale;
          double gx, gy;
          jitter.NormalPair(&gx, &gy);
          const double dx = scale * k.sigma_m * gx;
          const double dy = scale * k.sigma_m * gy;
          const double dth = scale * k.sigma_rad * jitter.Normal();
          const Pose moved(new_poses_[j][0] + dx, new_poses_[j][1] + dy, WrapAngle(new_poses_[j][2] + dth));
          if (map_->IsDiskFree(Position(moved), robot_radius_m_)) new_poses_[j] = moved;
        }
      }
    });
  }
  poses_.swap(new_poses_);
  generation_.swap(new_generation_);
  logw_.assign(poses_.size(), -std::log(static_cast<double>(poses_.size())));
  weights_.assign(poses_.size(), 1.0 / static_cast<double>(poses_.size()));
  *injected = n_inj;
  return poses_.size();
}

std::size_t ParticleFilter::KldBound(const std::vector<ParticleCluster>& clusters) const {
  std::size_t occupied = 0;
  for (const ParticleCluster& c : clusters) occupied += c.bins;
  return KldSampleBound(occupied, p_.kld_epsilon, kld_z_);
}

std::vector<ParticleCluster> ParticleFilter::Clusters() {
  const std::vector<double> w = Weights();
  return grid_.Cluster(poses_, w);
}

Pose ParticleFilter::Mean() const {
  double w = 0.0, x = 0.0, y = 0.0, s = 0.0, c = 0.0;
  for (std::size_t i = 0; i < poses_.size(); ++i) {
    const double wi = std::exp(logw_[i]);
    if (!(wi > 0.0)) continue;
    w += wi;
    x += wi * poses_[i][0];
    y += wi * poses_[i][1];
    s += wi * std::sin(poses_[i][2]);
    c += wi * std::cos(poses_[i][2]);
  }
  if (!(w > 0.0)) return Pose::Zero();
  return Pose(x / w, y / w, WrapAngle(std::atan2(s, c)));
}

bool ParticleFilter::Converged() {
  // The particles that carry the belief: members of clusters of at least min_cluster_weight (the
  // mixture's delta_w: a lighter hypothesis would be pruned there). Lighter clusters are the dying
  // remains of rejected hypotheses (and injected samples) that linger until the next resampling,
  // which N_eff-triggered resampling may not do for many steps.
  const std::vector<double> w = Weights();
  std::vector<int> member;
  const std::vector<ParticleCluster> clusters = grid_.Cluster(poses_, w, &member);
  double wsum = 0.0, x = 0.0, y = 0.0, s = 0.0, c = 0.0;
  for (std::size_t i = 0; i < poses_.size(); ++i) {
    if (member[i] < 0 || clusters[member[i]].weight < p_.min_cluster_weight) continue;
    wsum += w[i];
    x += w[i] * poses_[i][0];
    y += w[i] * poses_[i][1];
    s += w[i] * std::sin(poses_[i][2]);
    c += w[i] * std::cos(poses_[i][2]);
  }
  if (!(wsum > 0.0)) return false;
  const Pose mean(x / wsum, y / wsum, WrapAngle(std::atan2(s, c)));
  const double r2 = p_.converged_radius_m * p_.converged_radius_m;
  for (std::size_t i = 0; i < poses_.size(); ++i) {
    if (member[i] < 0 || clusters[member[i]].weight < p_.min_cluster_weight) continue;
    if ((Position(poses_[i]) - Position(mean)).squaredNorm() > r2) return false;
    if (std::abs(WrapAngle(poses_[i][2] - mean[2])) > p_.converged_heading_rad) return false;
  }
  return true;
}

const ParamDecls<ParticleFilterParams>& ParticleFilterParamDecls() {
  static const ParamDecls<ParticleFilterParams> decls = [] {
    ParamDecls<ParticleFilterParams> d;
    d.Size("initial_particles", "particles", 1, 1e8, "particles of the global initialisation (about)",
           &ParticleFilterParams::initial_particles);
    d.Bool("lattice_initialization", "initialise on a shifted lattice (false: independent draws)",
           &ParticleFilterParams::lattice_initialization);
    d.Size("particles_min", "particles", 1, 1e8, "KLD-sampling's lower clamp (the particle budget)",
           &ParticleFilterParams::min_particles);
    d.Size("particles_max", "particles", 1, 1e8, "KLD-sampling's upper clamp", &ParticleFilterParams::max_particles).Probe("4000");
    d.Size("particles_per_hypothesis", "particles", 0, 1e8,
           "KLD-sampling keeps at least this many per hypothesis (cluster of at least min_cluster_weight; 0: Fox's "
           "bound alone)",
           &ParticleFilterParams::particles_per_hypothesis)
        .Probe("20000");
    d.Size("block_size", "particles", 1, 1e8, "particles per random stream and parallel task",
           &ParticleFilterParams::block_size);
    d.Real("resample_ess_fraction", "", 1e-9, 1, "resample when N_eff falls below this fraction of N",
           &ParticleFilterParams::resample_ess_fraction);
    d.Bool("kld_sampling", "adapt the particle count by Fox's KLD bound", &ParticleFilterParams::kld_sampling);
    d.Real("kld_epsilon", "", 1e-6, 10, "KLD bound's epsilon (AMCL pf_err)", &ParticleFilterParams::kld_epsilon);
    d.Real("kld_confidence", "", 1e-6, 1 - 1e-12, "KLD bound's 1 - delta; z = its normal quantile",
           &ParticleFilterParams::kld_confidence);
    d.Real("bin_size_m", "m", 1e-3, 100, "KLD and cluster bins in x and y", &ParticleFilterParams::bin_size_m);
    d.Real("bin_heading_rad", "rad", 1e-3, 2 * kPi, "KLD and cluster bins in heading",
           &ParticleFilterParams::bin_heading_rad);
    d.Bool("augmented", "augmented MCL's random injection", &ParticleFilterParams::augmented);
    d.Real("alpha_slow", "", 1e-9, 1, "w_slow's smoothing rate", &ParticleFilterParams::alpha_slow);
    d.Real("alpha_fast", "", 1e-9, 1, "w_fast's smoothing rate", &ParticleFilterParams::alpha_fast);
    d.Real("min_injection_fraction", "", 0, 0.999999, "inject only above this fraction (0: Thrun's rule)",
           &ParticleFilterParams::min_injection_fraction);
    d.Real("initial_kernel_m", "m", 0, 100, "likelihood kernel of a globally drawn particle (position)",
           [](ParticleFilterParams& s) -> double& { return s.initial_kernel.sigma_m; });
    d.Real("initial_kernel_rad", "rad", 0, 2 * kPi, "... (heading)",
           [](ParticleFilterParams& s) -> double& { return s.initial_kernel.sigma_rad; });
    d.Real("kernel_decay", "", 1e-6, 0.999999, "kernel shrink factor per resampling generation",
           &ParticleFilterParams::kernel_decay);
    d.Real("kernel_m", "m", 0, 100, "the kernels' floor (position; 0: point particles)",
           [](ParticleFilterParams& s) -> double& { return s.kernel.sigma_m; });
    d.Real("kernel_rad", "rad", 0, 2 * kPi, "the kernels' floor (heading)",
           [](ParticleFilterParams& s) -> double& { return s.kernel.sigma_rad; });
    d.Bool("roughen", "jitter resampled copies by their kernel", &ParticleFilterParams::roughen);
    d.Real("roughening_scale", "", 0, 100, "jitter at the floor = this x the floor kernel",
           &ParticleFilterParams::roughening_scale);
    d.Real("min_cluster_weight", "", 0, 0.999999, "lighter clusters are not hypotheses (modes)",
           &ParticleFilterParams::min_cluster_weight);
    d.Real("converged_radius_m", "m", 1e-6, 1e6, "converged: every hypothesis particle this close ...",
           &ParticleFilterParams::converged_radius_m).Probe("0.05");
    d.Real("converged_heading_rad", "rad", 1e-6, kPi, "... and within this heading of their mean",
           &ParticleFilterParams::converged_heading_rad).Probe("0.01");
    d.Enum<ParticleLikelihoodKind>(
         "likelihood",
         {{"grid", ParticleLikelihoodKind::kGrid},
          {"exact", ParticleLikelihoodKind::kExact},
          {"fast", ParticleLikelihoodKind::kFast}},
         "grid: the particles at the kernel floor predict their landmarks through a precomputed visibility grid "
         "(the same predictions and weights as exact, faster); exact: the occlusion rule per particle (the "
         "reference); fast: grid, and at the kernel floor each pair's cost linearised at the observation "
         "(changes results)",
         &ParticleFilterParams::likelihood)
        .Probe("fast");
    d.Real("grid_cell_m", "m", 0.01, 10, "the cell of the visibility grid (grid and fast likelihoods) and of the motion update's free-disk grid",
           &ParticleFilterParams::grid_cell_m)
        .ComputeOnly();
    return d;
  }();
  return decls;
}

}  // namespace m3p
