#include "mrpt_mcl.hpp"

#include <mrpt/bayes/CParticleFilter.h>
#include <mrpt/maps/CMetricMap.h>
#include <mrpt/obs/CActionCollection.h>
#include <mrpt/obs/CActionRobotMovement2D.h>
#include <mrpt/obs/CObservationBearingRange.h>
#include <mrpt/obs/CSensoryFrame.h>
#include <mrpt/poses/CPose2D.h>
#include <mrpt/poses/CPose3D.h>
#include <mrpt/random/RandomGenerators.h>
#include <mrpt/slam/CMonteCarloLocalization2D.h>

#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

#include "m3p/common/rng.hpp"

namespace m3p {

const char* MrptLikelihoodName(MrptLikelihood kind) {
  return kind == MrptLikelihood::kShared ? "shared" : "textbook";
}

double TextbookLandmarkLogLikelihood(const LandmarkSensor& sensor, const std::vector<LandmarkObservation>& z,
                                     const Pose& x) {
  const SensorParams& sp = sensor.params();
  const double log_outlier = -std::log(sp.range_m * 2.0 * kPi);
  double total = 0.0;
  for (const LandmarkObservation& o : z) {
    double best = log_outlier;
    for (const Landmark& l : sensor.landmarks()) {
      if (l.id != o.id) continue;
      const Vec2 h = LandmarkSensor::Measure(x, l.position);
      const double sr = sp.eta_range * h[0] + sp.sigma_range_m;
      const double sb = sp.eta_bearing * h[0] + sp.sigma_bearing_rad;
      const double er = (o.range_m - h[0]) / sr;
      const double eb = WrapAngle(o.bearing_rad - h[1]) / sb;
      const double log_p = -0.5 * (er * er + eb * eb) - std::log(2.0 * kPi * sr * sb);
      best = std::max(best, log_p);
    }
    total += best;
  }
  return total;
}

namespace {

// The metric map MRPT's filter asks for each particle's observation likelihood: it decodes the
// CObservationBearingRange back into m3p's observations and scores them with the configured model.
class LandmarkLikelihoodMap final : public mrpt::maps::CMetricMap {
 public:
  LandmarkLikelihoodMap(const LandmarkSensor& sensor, const MeasurementUpdateParams& rules, const ParticleKernel& kernel,
                        MrptLikelihood kind)
      : sensor_(&sensor), likelihood_(sensor, rules, kernel), kind_(kind) {}

  // The parts of CMetricMap's interface MRPT's filter does not use here.
  mrpt::rtti::CObject* clone() const override { return new LandmarkLikelihoodMap(*this); }
  uint8_t serializeGetVersion() const override { return 0; }
  void serializeTo(mrpt::serialization::CArchive&) const override {
    throw std::logic_error("LandmarkLikelihoodMap is not serialisable");
  }
  void serializeFrom(mrpt::serialization::CArchive&, uint8_t) override {
    throw std::logic_error("LandmarkLikelihoodMap is not serialisable");
  }
  std::string asString() const override { return "m3p landmark likelihood map"; }
  void getVisualizationInto(mrpt::opengl::CSetOfObjects&) const override {}
  bool isEmpty() const override { return false; }
  void saveMetricMapRepresentationToFile(const std::string&) const override {}

 private:
  void internal_clear() override {}
  bool internal_insertObservation(const mrpt::obs::CObservation&,
                                  const std::optional<const mrpt::poses::CPose3D>&) override {
    return false;
  }
  double internal_computeObservationLikelihood(const mrpt::obs::CObservation& obs,
                                               const mrpt::poses::CPose3D& taken_from) const override {
    const auto* br = dynamic_cast<const mrpt::obs::CObservationBearingRange*>(&obs);
    if (br == nullptr) return 0.0;
    thread_local std::vector<LandmarkObservation> z;
    z.clear();
    for (const auto& m : br->sensedData) z.push_back({m.landmarkID, m.range, m.yaw});
    const Pose x(taken_from.x(), taken_from.y(), taken_from.yaw());
    if (kind_ == MrptLikelihood::kShared) return -0.5 * likelihood_.Fit(z, x).mahalanobis_sq;
    return TextbookLandmarkLogLikelihood(*sensor_, z, x);
  }

  const LandmarkSensor* sensor_;
  ParticleLikelihood likelihood_;
  MrptLikelihood kind_;
};

}  // namespace

struct MrptMcl::Impl {
  const LandmarkSensor* sensor;
  const UnicycleModel* motion;
  ParticleFilterParams pf;
  std::shared_ptr<LandmarkLikelihoodMap> map;
  mrpt::slam::CMonteCarloLocalization2D mcl;
  mrpt::bayes::CParticleFilter filter;
  mrpt::obs::CActionRobotMovement2D::TMotionModelOptions motion_options;
  mrpt::obs::CSensoryFrame frame;
  mrpt::obs::CObservationBearingRange::Ptr observation;

  void SetObservation(const std::vector<LandmarkObservation>& z) {
    observation->sensedData.clear();
    for (const LandmarkObservation& o : z) {
      mrpt::obs::CObservationBearingRange::TMeasurement m;
      m.range = static_cast<float>(o.range_m);
      m.yaw = static_cast<float>(o.bearing_rad);
      m.pitch = 0.0f;
      m.landmarkID = o.id;
      observation->sensedData.push_back(m);
    }
  }
};

MrptMcl::MrptMcl(const LandmarkSensor& sensor, const UnicycleModel& motion, const ParticleFilterParams& pf,
                 const MeasurementUpdateParams& rules, MrptLikelihood likelihood, std::uint64_t seed)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.sensor = &sensor;
  m.motion = &motion;
  m.pf = pf;
  m.map = std::make_shared<LandmarkLikelihoodMap>(sensor, rules, pf.kernel, likelihood);
  m.mcl.options.metricMap = m.map;
  // KLD-sampling with m3p's budget and bins (MRPT's own defaults are 0.2 m / 5 deg, delta 0.01,
  // epsilon 0.02, 250-100,000 particles).
  m.mcl.options.KLD_params.KLD_binSize_XY = pf.bin_size_m;
  m.mcl.options.KLD_params.KLD_binSize_PHI = pf.bin_heading_rad;
  m.mcl.options.KLD_params.KLD_delta = 1.0 - pf.kld_confidence;
  m.mcl.options.KLD_params.KLD_epsilon = pf.kld_epsilon;
  m.mcl.options.KLD_params.KLD_minSampleSize = static_cast<unsigned>(pf.min_particles);
  m.mcl.options.KLD_params.KLD_maxSampleSize = static_cast<unsigned>(pf.max_particles);
  m.filter.m_options.PF_algorithm = mrpt::bayes::CParticleFilter::pfStandardProposal;
  // MRPT's KLD-sampling draws multinomially (it refuses any other resampler with a dynamic count);
  // with a fixed count, systematic resampling as m3p's.
  m.filter.m_options.resamplingMethod =
      pf.kld_sampling ? mrpt::bayes::CParticleFilter::prMultinomial : mrpt::bayes::CParticleFilter::prSystematic;
  m.filter.m_options.adaptiveSampleSize = pf.kld_sampling;
  m.filter.m_options.BETA = pf.resample_ess_fraction;
  m.filter.setVerbosityLevel(mrpt::system::LVL_ERROR);
  // The unicycle's noise as MRPT's Gaussian odometry model: per step the standard deviation of the
  // travelled distance is eta_v |v| dt + sigma_v dt, of the turn eta_omega |omega| dt + sigma_omega dt
  // (MRPT applies the distance's to both x and y of the increment: lateral noise ours has not).
  const UnicycleParams& up = motion.params();
  m.motion_options.modelSelection = mrpt::obs::CActionRobotMovement2D::mmGaussian;
  m.motion_options.gaussianModel.a1 = up.eta_v;
  m.motion_options.gaussianModel.a2 = 0.0;
  m.motion_options.gaussianModel.a3 = 0.0;
  m.motion_options.gaussianModel.a4 = up.eta_omega;
  m.motion_options.gaussianModel.minStdXY = up.sigma_v_mps * up.dt_s;
  m.motion_options.gaussianModel.minStdPHI = up.sigma_omega_radps * up.dt_s;
  m.observation = mrpt::obs::CObservationBearingRange::Create();
  m.observation->minSensorDistance = static_cast<float>(sensor.params().min_range_m);
  m.observation->maxSensorDistance = static_cast<float>(sensor.params().range_m);
  m.observation->fieldOfView_yaw = static_cast<float>(2.0 * sensor.params().half_fov_rad);
  m.frame.insert(m.observation);
  // A fresh generator, not randomize(seed): that reseeds the engine only, and the generator's
  // std::normal_distribution keeps the spare value of its last pair, so the same seed would not give
  // the same draws twice in one process (measured: a replay and its repeat diverged).
  mrpt::random::getRandomGenerator() = mrpt::random::CRandomGenerator(
      static_cast<uint32_t>(StreamKey(seed, StreamPurpose::kParticleFilter, {0x4D525054}) & 0xFFFFFFFFu));
}

MrptMcl::~MrptMcl() = default;

void MrptMcl::SetParticles(const std::vector<Pose>& poses, const std::vector<double>& log_weights) {
  auto& particles = impl_->mcl.m_particles;
  particles.resize(poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    particles[i].d = mrpt::math::TPose2D(poses[i][0], poses[i][1], poses[i][2]);
    // MRPT's log weights must be finite: a ruled-out particle gets a weight far below any other.
    particles[i].log_w = std::isfinite(log_weights[i]) ? log_weights[i] : -1e300;
  }
}

void MrptMcl::Step(const Control* control, const std::vector<LandmarkObservation>& z) {
  Impl& m = *impl_;
  m.SetObservation(z);
  // Standing still is a zero increment (MRPT's filter needs an action; the model's floors still jitter).
  const Control u = control != nullptr ? *control : Control::Zero();
  const double dt = m.motion->params().dt_s;
  mrpt::obs::CActionRobotMovement2D move;
  move.computeFromOdometry(mrpt::poses::CPose2D(u[0] * dt, 0.0, u[1] * dt), m.motion_options);
  mrpt::obs::CActionCollection actions;
  actions.insert(move);
  m.filter.executeOn(m.mcl, &actions, &m.frame);
}

void MrptMcl::WeighOnly(const std::vector<LandmarkObservation>& z) {
  Impl& m = *impl_;
  m.SetObservation(z);
  for (auto& p : m.mcl.m_particles)
    p.log_w += m.map->computeObservationLikelihood(*m.observation, mrpt::poses::CPose3D(mrpt::poses::CPose2D(p.d)));
}

std::size_t MrptMcl::size() const { return impl_->mcl.m_particles.size(); }

std::vector<Pose> MrptMcl::poses() const {
  std::vector<Pose> out;
  out.reserve(size());
  for (const auto& p : impl_->mcl.m_particles) out.emplace_back(p.d.x, p.d.y, WrapAngle(p.d.phi));
  return out;
}

std::vector<double> MrptMcl::log_weights() const {
  std::vector<double> out;
  out.reserve(size());
  for (const auto& p : impl_->mcl.m_particles) out.push_back(p.log_w);
  return out;
}

}  // namespace m3p
