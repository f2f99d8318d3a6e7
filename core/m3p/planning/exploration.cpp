#include "m3p/planning/exploration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

#include "m3p/common/rng.hpp"
#include "m3p/common/trace.hpp"

namespace m3p {

std::vector<Control> PrimitiveControls(double turn_rad, double drive_m, const UnicycleParams& p) {
  std::vector<Control> out;
  const double turn = WrapAngle(turn_rad);
  if (std::abs(turn) > 1e-9) {
    const int n = static_cast<int>(std::ceil(std::abs(turn) / (p.omega_max_radps * p.dt_s) - 1e-9));
    for (int k = 0; k < n; ++k) out.emplace_back(0.0, turn / (n * p.dt_s));
  }
  if (drive_m > 1e-9) {
    const int n = static_cast<int>(std::ceil(drive_m / (p.v_max_mps * p.dt_s) - 1e-9));
    for (int k = 0; k < n; ++k) out.emplace_back(drive_m / (n * p.dt_s), 0.0);
  }
  return out;
}

std::vector<double> ExplorationDrives(const ExplorationParams& params) {
  std::vector<double> out;
  for (double d : params.drives_m)
    if (d <= params.max_drive_m + 1e-9) out.push_back(d);
  if (!out.empty() && out.back() > 1e-9)
    while (2.0 * out.back() <= params.max_drive_m + 1e-9) out.push_back(2.0 * out.back());
  return out;
}

namespace {

// Folds the IDs the mode is certain to see (the filter's own test: PredictVisible with the mode's
// margins; a "maybe" landmark tells nothing either way) into the signature.
std::uint64_t HashIds(std::uint64_t h, const std::vector<PredictedLandmark>& predicted, std::vector<int>* ids) {
  ids->clear();
  for (const PredictedLandmark& p : predicted)
    if (p.visibility == Visibility::kYes) ids->push_back(p.id);
  std::sort(ids->begin(), ids->end());
  h = Mix64(h ^ 0x5157u);  // a checkpoint separator, so that {a}{} and {}{a} differ
  for (int id : *ids) h = Mix64(h ^ static_cast<std::uint64_t>(id + 1));
  return h;
}

}  // namespace

std::vector<int> PrimitiveCheckSteps(const std::vector<Control>& controls, double drive_m, const UnicycleParams& up,
                                     const std::vector<double>& checkpoints) {
  const int total = static_cast<int>(controls.size());
  const int drive_steps = drive_m > 1e-9 ? std::min(total, static_cast<int>(std::ceil(drive_m / (up.v_max_mps * up.dt_s) - 1e-9))) : 0;
  const int turn_steps = total - drive_steps;
  std::vector<int> checks;
  for (double f : checkpoints)
    checks.push_back(turn_steps + std::clamp(static_cast<int>(std::lround(f * drive_steps)), 0, drive_steps));
  if (checks.empty() || checks.back() != total) checks.push_back(total);
  std::sort(checks.begin(), checks.end());
  return checks;
}

PrimitiveOutcome FollowPrimitive(const Models& models, const Pose& start, const VisibilityMargins& margins,
                                 const std::vector<Control>& controls, const std::vector<int>& checks, double radius,
                                 bool bump_sensing) {
  thread_local std::vector<PredictedLandmark> visible;
  thread_local std::vector<int> ids;
  PrimitiveOutcome out;
  Pose x = start;
  std::uint64_t h = 0;
  std::size_t next_check = 0;
  while (next_check < checks.size() && checks[next_check] == 0) {
    models.sensor->PredictVisible(x, margins.position_m, margins.heading_rad, &visible);
    h = HashIds(h, visible, &ids);
    ++next_check;
  }
  for (std::size_t k = 0; k < controls.size(); ++k) {
    const Pose next = models.motion->Propagate(x, controls[k]);
    if (!models.map->IsDiskFree(Position(next), radius)) {
      out.collides = true;
      out.contact_step = static_cast<int>(k);
      // With a bumper, where the mode bumps is what the robot will sense.
      if (bump_sensing) h = Mix64(h ^ (0xb0b0ull + static_cast<std::uint64_t>(k)));
      break;
    }
    x = next;
    while (next_check < checks.size() && checks[next_check] == static_cast<int>(k + 1)) {
      models.sensor->PredictVisible(x, margins.position_m, margins.heading_rad, &visible);
      h = HashIds(h, visible, &ids);
      ++next_check;
    }
  }
  out.signature = h;
  out.end = x;
  return out;
}

ExplorationChoice ChooseExplorationMotion(const GaussianMixture& belief, const Models& models,
                                          const ExplorationParams& params, const MeasurementUpdateParams& mp,
                                          const Executor& ex) {
  ExplorationChoice choice;
  const UnicycleParams& up = models.motion->params();
  for (double d : ExplorationDrives(params))
    for (double t : params.turns_rad) {
      ExplorationMotion m;
      m.turn_rad = t;
      m.drive_m = d;
      m.controls = PrimitiveControls(t, d, up);
      choice.motions.push_back(std::move(m));
    }
  const std::size_t np = choice.motions.size();
  const std::size_t nm = belief.size();
  if (np == 0 || nm == 0) return choice;

  // outcome[i * np + p]: mode i under primitive p.
  std::vector<PrimitiveOutcome> outcome(nm * np);
  std::vector<std::vector<int>> checks(np);
  for (std::size_t p = 0; p < np; ++p)
    checks[p] = PrimitiveCheckSteps(choice.motions[p].controls, choice.motions[p].drive_m, up, params.checkpoints);
  const double radius = models.robot_radius_m + params.clearance_m;
  ex.ForEach(nm, params.parallel_grain, [&](std::size_t i) {
    const VisibilityMargins margins = MarginsFor(belief[i].g.cov, mp);
    for (std::size_t p = 0; p < np; ++p)
      outcome[i * np + p] = FollowPrimitive(models, belief[i].g.mean, margins, choice.motions[p].controls, checks[p],
                                            radius, params.bump_sensing);
  });

  // Reductions in mode order.
  double total = 0.0;
  for (const Mode& m : belief.modes()) total += m.weight;
  std::vector<std::pair<std::uint64_t, double>> groups;
  for (std::size_t p = 0; p < np; ++p) {
    ExplorationMotion& motion = choice.motions[p];
    groups.clear();
    double risk = 0.0;
    double bump = 0.0;
    for (std::size_t i = 0; i < nm; ++i) {
      const PrimitiveOutcome& o = outcome[i * np + p];
      const double w = belief[i].weight / total;
      if (o.collides && !params.bump_sensing) {
        risk += w;
      } else {
        if (o.collides) bump += w;
        groups.emplace_back(o.signature, w);
      }
    }
    motion.risk = risk;
    motion.bump = bump;
    double survive = 1.0 - risk;
    double info = 0.0;
    if (survive > 0.0 && !groups.empty()) {
      std::sort(groups.begin(), groups.end());
      for (std::size_t a = 0; a < groups.size();) {
        double mass = 0.0;
        std::size_t b = a;
        for (; b < groups.size() && groups[b].first == groups[a].first; ++b) mass += groups[b].second;
        const double q = mass / survive;
        if (q > 0.0) info -= q * std::log(q);
        a = b;
      }
    }
    motion.information = std::max(0.0, info);
  }

  // The choice (see the header): the most informative admissible primitive, preferring (within
  // info_tolerance of the best) the smaller turn, then the longer drive; none informative: straight on,
  // as far as admissible, else the smallest turn that allows a drive.
  auto turn_of = [&](std::size_t p) { return std::abs(WrapAngle(choice.motions[p].turn_rad)); };
  for (const ExplorationMotion& m : choice.motions)
    if (m.information > 1e-9) choice.min_informative_risk = std::min(choice.min_informative_risk, m.risk);
  auto excluded = [&](std::size_t p) {
    return choice.motions[p].risk > params.max_collision_risk ||
           (params.blocked_ahead && turn_of(p) < 1e-9 && choice.motions[p].drive_m > 0.0);
  };
  double best_info = 0.0;
  for (std::size_t p = 0; p < np; ++p) {
    const ExplorationMotion& m = choice.motions[p];
    if (excluded(p)) continue;
    choice.admissible = true;
    best_info = std::max(best_info, m.information);
  }
  constexpr double kTie = 1e-9;
  int best = -1;
  const bool informative = best_info > kTie;
  for (std::size_t p = 0; p < np; ++p) {
    const ExplorationMotion& m = choice.motions[p];
    if (excluded(p)) continue;
    if (informative && m.information < (1.0 - params.info_tolerance) * best_info - kTie) continue;
    if (best < 0) {
      best = static_cast<int>(p);
      continue;
    }
    const ExplorationMotion& b = choice.motions[best];
    const double tp = turn_of(p), tb = turn_of(best);
    if (tp < tb - kTie || (std::abs(tp - tb) <= kTie && m.drive_m > b.drive_m + kTie)) best = static_cast<int>(p);
  }
  choice.best = best;
  return choice;
}

const ParamDecls<ExplorationParams>& ExplorationParamDecls() {
  static const ParamDecls<ExplorationParams> decls = [] {
    ParamDecls<ExplorationParams> d;
    // --- Information first (planning/exploration.hpp) ---
    d.Int("max_planning_modes", "modes", 1, 1000000000,
          "NBM3P plans for beliefs of at most this many modes; larger ones explore first",
          &ExplorationParams::max_planning_modes).Probe("4");
    d.Bool("plan_large_when_stuck",
           "a belief of more than max_planning_modes that no exploratory motion can move within the risk bound is "
           "planned for by NBM3P (fast rollouts) instead of ending unsolvable",
           &ExplorationParams::plan_large_when_stuck);
    d.Int("plan_large_max_modes", "modes", 1, 1000000000,
          "plan_large_when_stuck applies to beliefs of at most this many modes",
          &ExplorationParams::plan_large_max_modes);
    d.Real("max_collision_risk", "", 0, 1, "largest weight of modes an exploratory motion may drive into an obstacle",
           &ExplorationParams::max_collision_risk);
    d.Real("max_drive_m", "m", 0.25, 1000,
           "longest drive of an exploratory primitive (0.25, 0.5, 1 m, then doubling up to this)",
           &ExplorationParams::max_drive_m);
    d.Real("clearance_m", "m", 0, 10, "extra clearance when a mode's exploratory path is checked",
           &ExplorationParams::clearance_m);
    d.Real("constraint_margin_m", "m", 0, 10,
           "while exploring, remove modes whose robot disk, shrunk by this, collides",
           &ExplorationParams::constraint_margin_m).Probe("0.3");
    d.Real("info_tolerance", "", 0, 1,
           "primitives within this fraction of the most informative count as equally informative",
           &ExplorationParams::info_tolerance).Probe("1");
    d.Int("max_motions", "motions", 0, 1000000, "exploratory motions per recovery at most",
          &ExplorationParams::max_motions).Probe("1");
    d.Int("max_uninformative_motions", "motions", 0, 1000000,
          "... and at most this many in a row that are expected to learn nothing",
          &ExplorationParams::max_uninformative_motions).Probe("3");
    d.Real("bump_max_drive_m", "m", 0.25, 1000, "with a bumper: the longest exploratory drive (instead of max_drive_m)",
           &ExplorationParams::bump_max_drive_m);
    d.Int("bump_max_uninformative_motions", "motions", 0, 1000000,
          "with a bumper: uninformative exploratory motions in a row (instead of max_uninformative_motions)",
          &ExplorationParams::bump_max_uninformative_motions).Probe("0");
    return d;
  }();
  return decls;
}

}  // namespace m3p
