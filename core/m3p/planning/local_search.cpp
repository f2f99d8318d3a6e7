#include "m3p/planning/local_search.hpp"
#include "m3p/common/trace.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <queue>
#include <tuple>
#include <utility>

#include "m3p/common/rng.hpp"
#include "m3p/models/landmark_sensor.hpp"

namespace m3p {

namespace {

constexpr int kHeadings = 8;
constexpr int kDx[kHeadings] = {1, 1, 0, -1, -1, -1, 0, 1};
constexpr int kDy[kHeadings] = {0, 1, 1, 1, 0, -1, -1, -1};

struct Cell {
  int ix = 0, iy = 0, ih = 0;
  bool operator<(const Cell& o) const { return std::tie(ix, iy, ih) < std::tie(o.ix, o.iy, o.ih); }
};

// Composition: the absolute pose of relative pose `rel` from `origin`.
Pose Compose(const Pose& origin, const Pose& rel) {
  const double c = std::cos(origin[2]), s = std::sin(origin[2]);
  return Pose(origin[0] + c * rel[0] - s * rel[1], origin[1] + s * rel[0] + c * rel[1], WrapAngle(origin[2] + rel[2]));
}

std::uint64_t HashVisible(std::uint64_t h, const std::vector<PredictedLandmark>& predicted, std::vector<int>* ids) {
  ids->clear();
  for (const PredictedLandmark& p : predicted)
    if (p.visibility == Visibility::kYes) ids->push_back(p.id);
  std::sort(ids->begin(), ids->end());
  h = Mix64(h ^ 0x10ca1u);
  for (int id : *ids) h = Mix64(h ^ static_cast<std::uint64_t>(id + 1));
  return h;
}

struct Entry {
  double length;
  int turns;
  std::size_t order;  // insertion order: the last tie-break, deterministic
  Cell cell;
  int parent;
  bool operator>(const Entry& o) const {
    if (length != o.length) return length > o.length;
    if (turns != o.turns) return turns > o.turns;
    return order > o.order;
  }
};

}  // namespace

const ParamDecls<LocalSearchParams>& LocalSearchParamDecls() {
  static const ParamDecls<LocalSearchParams> decls = [] {
    ParamDecls<LocalSearchParams> d;
    d.Real("step_m", "m", 0.05, 10, "lattice cell of the hypothesis-relative search", &LocalSearchParams::step_m);
    d.Real("radius_m", "m", 0.1, 1000, "search no farther than this from the robot", &LocalSearchParams::radius_m)
        .Probe("2");
    d.Real("clearance_m", "m", 0, 10, "added to the robot radius when a hypothesis' path is checked",
           &LocalSearchParams::clearance_m);
    d.Real("escape_radius_m", "m", 0, 100, "near the robot only the bare radius must be free",
           &LocalSearchParams::escape_radius_m)
        .Probe("0");
    d.Size("max_evaluations", "", 1, 1e12, "hypothesis x node evaluations per search at most",
           &LocalSearchParams::max_evaluations)
        .Probe("2000");
    return d;
  }();
  return decls;
}

std::vector<int> LocalSearchResult::CollidingLabels(const GaussianMixture& belief, int node) const {
  std::vector<int> out;
  for (std::size_t i = 0; i < belief.size(); ++i)
    if (collided[node][i]) out.push_back(belief[i].label);
  std::sort(out.begin(), out.end());
  return out;
}

LocalSearchResult SearchLocalPaths(const GaussianMixture& belief, const Models& models, const LocalSearchParams& p,
                                   const MeasurementUpdateParams& mp, double max_collision_risk, bool bump_sensing,
                                   const Executor& ex) {
  trace::Span span("local_search");
  span.Arg("hypotheses", static_cast<long long>(belief.size()));
  LocalSearchResult out;
  const std::size_t nm = belief.size();
  if (nm == 0) return out;
  double total = 0.0;
  for (const Mode& m : belief.modes()) total += m.weight;
  std::vector<double> w(nm);
  for (std::size_t i = 0; i < nm; ++i) {
    w[i] = belief[i].weight / total;
    if (w[i] > 0.0) out.entropy_now -= w[i] * std::log(w[i]);
  }
  // The filter's visibility margins per hypothesis (as NBM3P's exploration reads them).
  std::vector<double> margin_m(nm), margin_rad(nm);
  for (std::size_t i = 0; i < nm; ++i) {
    const Mat3& cov = belief[i].g.cov;
    margin_m[i] = std::clamp(mp.margin_sigmas * std::sqrt(std::max(0.0, MaxPositionVariance(cov))), mp.margin_min_m,
                             mp.margin_max_m);
    margin_rad[i] = std::max(mp.margin_min_rad, mp.margin_sigmas * std::sqrt(std::max(0.0, cov(2, 2))));
  }
  const double radius = models.robot_radius_m + p.clearance_m;
  // With an omnidirectional sensor a turn in place sees nothing new: its node keeps the signature.
  const bool omni = models.sensor->params().half_fov_rad >= kPi - 1e-12;
  std::vector<std::vector<std::uint64_t>> signature;  // per node, per hypothesis
  std::map<Cell, int> settled;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open;
  std::size_t order = 0;
  open.push({0.0, 0, order++, Cell{}, -1});
  std::vector<std::uint64_t> sig(nm);
  std::vector<char> hit(nm);
  const std::size_t max_nodes = std::max<std::size_t>(1, p.max_evaluations / nm);
  while (!open.empty() && out.nodes.size() < max_nodes) {
    const Entry e = open.top();
    open.pop();
    if (settled.count(e.cell)) continue;
    LocalNode node;
    node.rel = Pose(e.cell.ix * p.step_m, e.cell.iy * p.step_m, WrapAngle(e.cell.ih * kPi / 4.0));
    node.length_m = e.length;
    node.turns = e.turns;
    node.parent = e.parent;
    const bool drive =
        e.parent >= 0 && (out.nodes[e.parent].rel[0] != node.rel[0] || out.nodes[e.parent].rel[1] != node.rel[1]);
    // Every hypothesis along the move from the parent.
    auto evaluate = [&](std::size_t i) {
      thread_local std::vector<PredictedLandmark> visible;
      thread_local std::vector<int> ids;
      const std::uint64_t before = e.parent >= 0 ? signature[e.parent][i] : 0;
      const bool was_hit = e.parent >= 0 && out.collided[e.parent][i];
      if (was_hit) {
        sig[i] = before;
        hit[i] = 1;
        return;
      }
      if (e.parent < 0 || (!drive && omni)) {  // where the robot is, or a turn that sees nothing new
        hit[i] = 0;
        if (e.parent >= 0) {
          sig[i] = before;
          return;
        }
      }
      const Pose x = Compose(belief[i].g.mean, node.rel);
      bool collides = false;
      if (drive) {
        // Near the start only the bare radius must be free (a hypothesis near a wall can leave it).
        const bool near = std::hypot(node.rel[0], node.rel[1]) <= p.escape_radius_m;
        const double r = near ? models.robot_radius_m : radius;
        const Pose from = Compose(belief[i].g.mean, out.nodes[e.parent].rel);
        collides = !models.map->IsDiskFree(Position(x), r) || !models.map->IsCapsuleFree(Position(from), Position(x), r);
      }
      if (collides) {
        hit[i] = 1;
        // With a bumper, where the hypothesis bumps is what the robot would sense.
        sig[i] = bump_sensing ? Mix64(before ^ (0xb0b0ull + static_cast<std::uint64_t>(out.nodes.size()))) : before;
        return;
      }
      hit[i] = 0;
      models.sensor->PredictVisible(x, margin_m[i], margin_rad[i], &visible);
      sig[i] = HashVisible(before, visible, &ids);
    };
    if (nm >= 64) {
      ex.ForEach(nm, 64, evaluate);
    } else {
      for (std::size_t i = 0; i < nm; ++i) evaluate(i);
    }
    // The path's risk, and what it tells apart.
    double risk = 0.0;
    std::vector<std::pair<std::uint64_t, double>> groups;
    for (std::size_t i = 0; i < nm; ++i) {
      if (hit[i] && !bump_sensing) {
        risk += w[i];
        continue;
      }
      groups.emplace_back(hit[i] ? Mix64(sig[i] ^ 0xdeadull) : sig[i], w[i]);
    }
    if (risk > max_collision_risk + 1e-12) continue;  // not this way; another path may reach the cell
    // With a bumper a path ends at the first bump: the robot would stop there (and decide again).
    bool bumped_here = false;
    if (bump_sensing)
      for (std::size_t i = 0; i < nm; ++i) bumped_here = bumped_here || (hit[i] && !(e.parent >= 0 && out.collided[e.parent][i]));
    node.risk = risk;
    std::sort(groups.begin(), groups.end());
    double kept = 0.0;
    for (const auto& g : groups) kept += g.second;
    node.groups = 0;
    node.expected_entropy = 0.0;
    for (std::size_t a = 0; a < groups.size();) {
      std::size_t b = a;
      double mass = 0.0;
      while (b < groups.size() && groups[b].first == groups[a].first) mass += groups[b++].second;
      double h = 0.0;
      for (std::size_t k = a; k < b; ++k) {
        const double q = groups[k].second / mass;
        if (q > 0.0) h -= q * std::log(q);
      }
      node.expected_entropy += (kept > 0.0 ? mass / kept : 0.0) * h;
      ++node.groups;
      a = b;
    }
    const int index = static_cast<int>(out.nodes.size());
    settled[e.cell] = index;
    out.nodes.push_back(node);
    signature.push_back(sig);
    out.collided.emplace_back(hit.begin(), hit.end());
    if (bumped_here) continue;  // a leaf
    // Expand: turns in place (no distance) and the drive along the heading.
    for (int turn : {1, -1}) {
      Cell c = e.cell;
      c.ih = (c.ih + turn + kHeadings) % kHeadings;
      if (!settled.count(c)) open.push({e.length, e.turns + 1, order++, c, index});
    }
    Cell c = e.cell;
    c.ix += kDx[c.ih];
    c.iy += kDy[c.ih];
    const double step = p.step_m * ((kDx[c.ih] != 0 && kDy[c.ih] != 0) ? std::sqrt(2.0) : 1.0);
    if (std::hypot(c.ix * p.step_m, c.iy * p.step_m) <= p.radius_m && !settled.count(c))
      open.push({e.length + step, e.turns, order++, c, index});
  }
  out.truncated = !open.empty() && out.nodes.size() >= max_nodes;
  return out;
}

std::vector<Control> LocalPathControls(const LocalSearchResult& search, int node, const UnicycleParams& motion) {
  std::vector<int> chain;
  for (int n = node; n > 0; n = search.nodes[n].parent) chain.push_back(n);
  std::reverse(chain.begin(), chain.end());
  std::vector<Control> controls;
  int prev = 0;
  for (int n : chain) {
    const LocalNode& a = search.nodes[prev];
    const LocalNode& b = search.nodes[n];
    const double turn = WrapAngle(b.rel[2] - a.rel[2]);
    const double drive = std::hypot(b.rel[0] - a.rel[0], b.rel[1] - a.rel[1]);
    if (std::abs(turn) > 1e-9) {
      const int k = static_cast<int>(std::ceil(std::abs(turn) / (motion.omega_max_radps * motion.dt_s) - 1e-9));
      for (int s = 0; s < k; ++s) controls.emplace_back(0.0, turn / (k * motion.dt_s));
    }
    if (drive > 1e-9) {
      const int k = static_cast<int>(std::ceil(drive / (motion.v_max_mps * motion.dt_s) - 1e-9));
      for (int s = 0; s < k; ++s) controls.emplace_back(drive / (k * motion.dt_s), 0.0);
    }
    prev = n;
  }
  return controls;
}

}  // namespace m3p
