#include "m3p/planning/oracle.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <queue>
#include <unordered_map>

namespace m3p {

namespace {

constexpr int kHeadings = 8;
// The drives: the 8 neighbours in heading order (k pi / 4), then the 8 knight's moves that an
// omnidirectional lattice adds (16-connected: a path is at most 1.0275 times a straight line, against
// 1.0824 for 8-connected).
constexpr int kDirections = 16;
constexpr int kDx[kDirections] = {1, 1, 0, -1, -1, -1, 0, 1, 2, 1, -1, -2, -2, -1, 1, 2};
constexpr int kDy[kDirections] = {0, 1, 1, 1, 0, -1, -1, -1, 1, 2, 2, 1, -1, -2, -2, -1};
constexpr double kInf = std::numeric_limits<double>::infinity();

Pose Compose(const Pose& origin, const Pose& rel) {
  const double c = std::cos(origin[2]), s = std::sin(origin[2]);
  return Pose(origin[0] + c * rel[0] - s * rel[1], origin[1] + s * rel[0] + c * rel[1], WrapAngle(origin[2] + rel[2]));
}

// origin^-1 (+) x: x seen from origin.
Pose Between(const Pose& origin, const Pose& x) {
  const double c = std::cos(origin[2]), s = std::sin(origin[2]);
  const double dx = x[0] - origin[0], dy = x[1] - origin[1];
  return Pose(c * dx + s * dy, -s * dx + c * dy, WrapAngle(x[2] - origin[2]));
}

// The lattice of truth poses about the start (see the header comment): a state is a cell and, with a
// limited field of view, one of 8 headings. With a limited field of view the lattice is the truth's own
// frame (its start heading is a lattice heading); with an omnidirectional sensor it is aligned with the
// world's axes at the truth's position (most worlds' walls are, so straight runs stay straight).
class Lattice {
 public:
  Lattice(const Models& models, const OracleParams& p, const Pose& truth)
      : models_(models), p_(p), truth_(truth) {
    half_ = std::max(1, static_cast<int>(std::ceil(p.radius_m / p.step_m)));
    n_ = 2 * half_ + 1;
    omni_ = models.sensor->params().half_fov_rad >= kPi - 1e-12;
    headings_ = omni_ ? 1 : kHeadings;
    frame_ = omni_ ? Pose(truth[0], truth[1], 0.0) : truth;
    free_.assign(static_cast<std::size_t>(n_) * n_, -1);
  }
  bool omni() const { return omni_; }
  std::size_t size() const { return static_cast<std::size_t>(n_) * n_ * headings_; }
  int start() const { return Index(0, 0, 0); }
  int Index(int ix, int iy, int h) const { return ((iy + half_) * n_ + (ix + half_)) * headings_ + h; }
  void Cell(int s, int* ix, int* iy, int* h) const {
    *h = s % headings_;
    const int c = s / headings_;
    *ix = c % n_ - half_;
    *iy = c / n_ - half_;
  }
  // The state's pose relative to the truth's start pose.
  Pose Rel(int s) const {
    int ix, iy, h;
    Cell(s, &ix, &iy, &h);
    return Between(truth_, World(ix, iy, h * kPi / 4.0));
  }
  Pose World(int ix, int iy, double heading = 0.0) const {
    return Compose(frame_, Pose(ix * p_.step_m, iy * p_.step_m, heading));
  }
  bool InRadius(int ix, int iy) const {
    return std::abs(ix) <= half_ && std::abs(iy) <= half_ && std::hypot(ix * p_.step_m, iy * p_.step_m) <= p_.radius_m;
  }
  // The truth's disk is free at the cell (the start is free by definition).
  bool CellFree(int ix, int iy) {
    if (ix == 0 && iy == 0) return true;
    signed char& f = free_[static_cast<std::size_t>(iy + half_) * n_ + (ix + half_)];
    if (f < 0) f = models_.IsFree(World(ix, iy)) ? 1 : 0;
    return f == 1;
  }
  // A drive of the truth from (ix, iy) in direction d: the neighbour's state, or -1 when the move is
  // blocked (*blocked: by an obstacle, not by the radius).
  int Drive(int s, int d, bool* blocked) {
    int ix, iy, h;
    Cell(s, &ix, &iy, &h);
    *blocked = false;
    const int jx = ix + kDx[d], jy = iy + kDy[d];
    if (!InRadius(jx, jy)) return -1;
    const Vec2 a = Position(World(ix, iy));
    const Vec2 b = Position(World(jx, jy));
    if (!CellFree(jx, jy) || !models_.map->IsCapsuleFree(a, b, models_.robot_radius_m)) {
      *blocked = true;
      return -1;
    }
    return Index(jx, jy, omni_ ? 0 : d);
  }
  // The drive directions a state may take: every direction (omni), or its heading.
  void Directions(int s, std::vector<int>* out) const {
    out->clear();
    if (omni_) {
      for (int d = 0; d < kDirections; ++d) out->push_back(d);
    } else {
      out->push_back(s % headings_);
    }
  }
  int Turn(int s, int by) const {
    const int h = s % headings_;
    return s - h + (h + by + kHeadings) % kHeadings;
  }
  double StepLength(int d) const { return p_.step_m * std::hypot(kDx[d], kDy[d]); }
  // The relative pose one drive on from s in direction d (where a bump would be).
  Pose Ahead(int s, int d) const {
    int ix, iy, h;
    Cell(s, &ix, &iy, &h);
    return Between(truth_, World(ix + kDx[d], iy + kDy[d], std::atan2(kDy[d], kDx[d])));
  }

 private:
  const Models& models_;
  const OracleParams& p_;
  Pose truth_;
  Pose frame_;  // the lattice's axes (see the class comment)
  int half_ = 1, n_ = 3, headings_ = 1;
  bool omni_ = true;
  std::vector<signed char> free_;  // per cell: -1 unknown, 0 blocked, 1 free
};

// The contradiction tests of the header comment.
class Contradictions {
 public:
  Contradictions(const Models& models, const OracleRules& rules, const Pose& truth, const Gaussian& right,
                 const std::vector<Gaussian>& modes, Lattice* lattice)
      : models_(models), rules_(rules), truth_(truth), right_(right), modes_(modes), lattice_(lattice) {}

  // Tests the modes `which` at state s; contradicted[k] for which[k], and *bump_dir[k] the direction of
  // the bump that contradicts it (-1: the view or a collision does).
  void Evaluate(int s, const std::vector<int>& which, std::vector<char>* contradicted, std::vector<int>* bump_dir) {
    contradicted->assign(which.size(), 0);
    bump_dir->assign(which.size(), -1);
    const Pose rel = lattice_->Rel(s);
    const Pose x = Compose(truth_, rel);
    models_.sensor->Observe(x, &z_);
    // The blocked drives (bump sensing).
    blocked_.clear();
    if (rules_.bump_sensing && !(rules_.bumped_at_start && s == lattice_->start())) {
      lattice_->Directions(s, &dirs_);
      for (int d : dirs_) {
        bool blocked = false;
        (void)lattice_->Drive(s, d, &blocked);
        if (blocked) blocked_.push_back(d);
      }
    }
    const double r = models_.robot_radius_m;
    auto tolerance = [&](const Mat3& cov) {
      return std::clamp(rules_.bump_tolerance_sigmas * std::sqrt(std::max(0.0, MaxPositionVariance(cov))),
                        rules_.bump_tolerance_m, std::max(rules_.bump_tolerance_m, 0.5));
    };
    // What the right mode makes of the same evidence: only evidence it explains contradicts another.
    Gaussian right{Compose(right_.mean, rel), right_.cov};
    const double right_tol = tolerance(right_.cov);
    const bool right_free =
        !rules_.collisions_contradict || models_.map->IsDiskFree(Position(right.mean), std::max(0.0, r - right_tol));
    const MeasurementFit right_fit = UpdateWithObservations(*models_.sensor, z_, rules_.measurement, &right, false);
    const bool right_explains_view = right_fit.n_unexpected + right_fit.n_missed == 0;
    right_bumps_.clear();
    for (int d : blocked_)
      right_bumps_.push_back(!models_.map->IsCapsuleFree(
          Position(right.mean), Position(Compose(right_.mean, lattice_->Ahead(s, d))), r + right_tol));
    for (std::size_t k = 0; k < which.size(); ++k) {
      const Pose& mu = modes_[which[k]].mean;
      Gaussian gj{Compose(mu, rel), modes_[which[k]].cov};
      const Pose& xj = gj.mean;
      const double tol = tolerance(gj.cov);
      if (rules_.collisions_contradict && right_free && !models_.map->IsDiskFree(Position(xj), std::max(0.0, r - tol))) {
        (*contradicted)[k] = 1;
        continue;
      }
      if (right_explains_view) {
        const MeasurementFit fit = UpdateWithObservations(*models_.sensor, z_, rules_.measurement, &gj, false);
        if (fit.n_unexpected + fit.n_missed > 0) {
          (*contradicted)[k] = 1;
          continue;
        }
      }
      for (std::size_t b = 0; b < blocked_.size(); ++b) {
        const int d = blocked_[b];
        if (!right_bumps_[b]) continue;
        const Pose ahead = Compose(mu, lattice_->Ahead(s, d));
        if (models_.map->IsCapsuleFree(Position(xj), Position(ahead), r + tol)) {
          (*contradicted)[k] = 1;
          (*bump_dir)[k] = d;
          break;
        }
      }
    }
  }

 private:
  const Models& models_;
  const OracleRules& rules_;
  Pose truth_;
  Gaussian right_;
  const std::vector<Gaussian>& modes_;
  Lattice* lattice_;
  std::vector<char> right_bumps_;
  std::vector<LandmarkObservation> z_;
  std::vector<int> dirs_, blocked_;
};

struct Open {
  double f;  // A*: g + h (the bound's Dijkstra: g)
  double g;
  std::uint64_t order;
  std::uint64_t key;
  bool operator>(const Open& o) const {
    if (f != o.f) return f > o.f;
    return order > o.order;
  }
};

// The path from the start to state `s` by parents, as waypoints (the start itself excluded).
std::vector<OracleWaypoint> PathTo(const Lattice& lattice, const std::vector<int>& parent, int s) {
  std::vector<int> chain;
  for (int v = s; v >= 0 && v != lattice.start(); v = parent[v]) chain.push_back(v);
  std::reverse(chain.begin(), chain.end());
  std::vector<OracleWaypoint> out;
  for (int v : chain) out.push_back({lattice.Rel(v), false});
  return out;
}

double PathLength(const std::vector<OracleWaypoint>& path) {
  double len = 0.0;
  Vec2 at(0.0, 0.0);
  for (const OracleWaypoint& w : path) {
    if (w.bump) continue;
    len += (Position(w.rel) - at).norm();
    at = Position(w.rel);
  }
  return len;
}

// In the omnidirectional lattice a cell has no heading of its own: a waypoint's heading is that of
// the drive that reached it.
void HeadingsAlongDrives(std::vector<OracleWaypoint>* path) {
  Vec2 at(0.0, 0.0);
  for (OracleWaypoint& w : *path) {
    const Vec2 d = Position(w.rel) - at;
    if (d.norm() > 1e-12) w.rel[2] = std::atan2(d.y(), d.x());
    if (!w.bump) at = Position(w.rel);
  }
}

}  // namespace

const ParamDecls<OracleParams>& OracleParamDecls() {
  static const ParamDecls<OracleParams> decls = [] {
    ParamDecls<OracleParams> d;
    d.Bool("enabled", "compute the optimal bound in every recovery (records: oracle_*, competitive_ratio*)",
           &OracleParams::enabled);
    d.Real("step_m", "m", 0.05, 5, "lattice cell of the oracle's search (its distance is a lattice distance)",
           &OracleParams::step_m)
        .Probe("0.5");
    d.Real("radius_m", "m", 0.5, 1000, "the oracle searches no farther than this from the start",
           &OracleParams::radius_m)
        .Probe("3");
    d.Int("max_exact_modes", "", 0, 20, "exact group Steiner path up to this many wrong modes (else the bound)",
          &OracleParams::max_exact_modes)
        .Probe("0");
    d.Size("max_states", "", 1, 1e9, "(lattice state x contradicted set) states the exact search settles at most",
           &OracleParams::max_states)
        .Probe("10");
    d.Size("max_evaluations", "", 1, 1e12, "mode x lattice-state contradiction tests of the bound at most",
           &OracleParams::max_evaluations)
        .Probe("20");
    return d;
  }();
  return decls;
}

std::vector<int> WrongModes(const GaussianMixture& belief, const Pose& truth, double position_m, double heading_rad,
                            int* right) {
  std::vector<int> wrong;
  int best = -1;
  double best_d = kInf;
  for (std::size_t i = 0; i < belief.size(); ++i) {
    const Pose& mu = belief[i].g.mean;
    const double d = (Position(mu) - Position(truth)).norm();
    if (d <= position_m && std::abs(WrapAngle(mu[2] - truth[2])) <= heading_rad) {
      if (d < best_d) {
        best_d = d;
        best = static_cast<int>(i);
      }
    } else {
      wrong.push_back(static_cast<int>(i));
    }
  }
  if (right) *right = best;
  return wrong;
}

OracleResult ComputeOracle(const Models& models, const OracleParams& p, const OracleRules& rules, const Pose& truth,
                           const std::vector<Gaussian>& wrong_modes, const Gaussian* right_mode) {
  OracleResult out;
  const int m = static_cast<int>(wrong_modes.size());
  out.wrong_modes = m;
  out.mode_distance_m.assign(m, kInf);
  if (m == 0) {
    out.status = "no_wrong_modes";
    out.exact = true;
    out.distance_m = 0.0;
    return out;
  }
  Lattice lattice(models, p, truth);
  // Without a right mode (Algorithm 1 has none at the truth), a hypothesis at the truth itself with the
  // first wrong mode's covariance stands in for it.
  const Gaussian right = right_mode ? *right_mode : Gaussian{truth, wrong_modes.front().cov};
  Contradictions test(models, rules, truth, right, wrong_modes, &lattice);
  const std::size_t n = lattice.size();

  // --- 1. The bound: Dijkstra from the start, each mode tested until contradicted ---
  std::vector<double> g(n, kInf);
  std::vector<int> parent(n, -1);
  std::vector<char> settled(n, 0);
  std::vector<int> mode_state(m, -1), mode_bump(m, -1);
  std::vector<int> standing(m);
  for (int j = 0; j < m; ++j) standing[j] = j;
  std::priority_queue<Open, std::vector<Open>, std::greater<Open>> open;
  std::uint64_t order = 0;
  g[lattice.start()] = 0.0;
  open.push({0.0, 0.0, order++, static_cast<std::uint64_t>(lattice.start())});
  std::vector<char> hit;
  std::vector<int> bump_dir, dirs;
  double reached = 0.0;
  bool truncated = false;
  while (!open.empty() && !standing.empty()) {
    const Open e = open.top();
    open.pop();
    const int s = static_cast<int>(e.key);
    if (settled[s]) continue;
    if (out.evaluations + standing.size() > p.max_evaluations) {
      truncated = true;
      break;
    }
    settled[s] = 1;
    ++out.lattice_states;
    reached = e.g;
    test.Evaluate(s, standing, &hit, &bump_dir);
    out.evaluations += standing.size();
    std::vector<int> still;
    for (std::size_t k = 0; k < standing.size(); ++k) {
      if (!hit[k]) {
        still.push_back(standing[k]);
        continue;
      }
      out.mode_distance_m[standing[k]] = e.g;
      mode_state[standing[k]] = s;
      mode_bump[standing[k]] = bump_dir[k];
    }
    standing.swap(still);
    if (standing.empty()) break;
    auto relax = [&](int v, double len) {
      if (v < 0 || settled[v] || !(e.g + len < g[v])) return;
      g[v] = e.g + len;
      parent[v] = s;
      open.push({g[v], g[v], order++, static_cast<std::uint64_t>(v)});
    };
    if (!lattice.omni()) {
      relax(lattice.Turn(s, 1), 0.0);
      relax(lattice.Turn(s, -1), 0.0);
    }
    lattice.Directions(s, &dirs);
    for (int d : dirs) {
      bool blocked = false;
      relax(lattice.Drive(s, d, &blocked), lattice.StepLength(d));
    }
  }
  double bound = 0.0;
  for (double d : out.mode_distance_m)
    if (std::isfinite(d)) bound = std::max(bound, d);
  // The path to the nearest contradiction beyond the start (the witness's step when there is no exact path).
  int nearest = -1;
  for (int j = 0; j < m; ++j)
    if (mode_state[j] >= 0 && (mode_state[j] != lattice.start() || mode_bump[j] >= 0) &&
        (nearest < 0 || out.mode_distance_m[j] < out.mode_distance_m[nearest]))
      nearest = j;
  if (nearest >= 0) {
    out.path = PathTo(lattice, parent, mode_state[nearest]);
    if (mode_bump[nearest] >= 0) out.path.push_back({lattice.Ahead(mode_state[nearest], mode_bump[nearest]), true});
  }
  if (!standing.empty()) {
    if (truncated) {
      out.status = "truncated";
      out.distance_m = std::max(bound, reached);  // the standing modes need at least the travel reached
    } else {
      out.status = "indistinguishable";  // the lattice within the radius is exhausted
    }
  } else if (m > p.max_exact_modes || m > 30) {
    out.status = "bound";
    out.distance_m = bound;
  } else {
    // --- 2. Exact: A* over (state, contradicted set) ---
    const std::uint32_t full = m >= 32 ? ~0u : ((1u << m) - 1u);
    std::vector<std::uint32_t> cmask(n, 0);
    std::vector<char> cknown(n, 0);
    std::vector<std::uint32_t> bmask(n, 0);  // the part of cmask only a bump at the state gives
    std::vector<int> all(m);
    for (int j = 0; j < m; ++j) all[j] = j;
    auto mask_of = [&](int s) {
      if (!cknown[s]) {
        test.Evaluate(s, all, &hit, &bump_dir);
        out.evaluations += all.size();
        std::uint32_t c = 0, b = 0;
        for (int j = 0; j < m; ++j) {
          if (hit[j]) c |= 1u << j;
          if (hit[j] && bump_dir[j] >= 0) b |= 1u << j;
        }
        cmask[s] = c;
        bmask[s] = b;
        cknown[s] = 1;
      }
      return cmask[s];
    };
    auto heuristic = [&](int s, std::uint32_t mask) {
      double h = 0.0;
      for (int j = 0; j < m; ++j)
        if (!(mask & (1u << j))) h = std::max(h, out.mode_distance_m[j] - (settled[s] ? g[s] : bound));
      return std::max(0.0, h);
    };
    struct Best {
      double g;
      std::uint64_t parent;  // key, ~0: none
      bool closed;
    };
    std::unordered_map<std::uint64_t, Best> best;
    auto key_of = [&](int s, std::uint32_t mask) { return (static_cast<std::uint64_t>(s) << 32) | mask; };
    std::priority_queue<Open, std::vector<Open>, std::greater<Open>> q;
    const std::uint32_t m0 = mask_of(lattice.start());
    const std::uint64_t k0 = key_of(lattice.start(), m0);
    best[k0] = {0.0, ~0ull, false};
    q.push({heuristic(lattice.start(), m0), 0.0, order++, k0});
    std::uint64_t goal = ~0ull;
    bool over_budget = false;
    while (!q.empty()) {
      const Open e = q.top();
      q.pop();
      Best& b = best[e.key];
      if (b.closed || e.g > b.g) continue;
      b.closed = true;
      const int s = static_cast<int>(e.key >> 32);
      const std::uint32_t mask = static_cast<std::uint32_t>(e.key & 0xffffffffu);
      if (mask == full) {
        goal = e.key;
        break;
      }
      if (++out.exact_states > p.max_states) {
        over_budget = true;
        break;
      }
      auto relax = [&](int v, double len) {
        if (v < 0) return;
        const std::uint32_t mv = mask | mask_of(v);
        const std::uint64_t kv = key_of(v, mv);
        const double gv = e.g + len;
        auto it = best.find(kv);
        if (it != best.end() && (it->second.closed || it->second.g <= gv)) return;
        best[kv] = {gv, e.key, false};
        q.push({gv + heuristic(v, mv), gv, order++, kv});
      };
      if (!lattice.omni()) {
        relax(lattice.Turn(s, 1), 0.0);
        relax(lattice.Turn(s, -1), 0.0);
      }
      lattice.Directions(s, &dirs);
      for (int d : dirs) {
        bool blocked = false;
        relax(lattice.Drive(s, d, &blocked), lattice.StepLength(d));
      }
    }
    if (goal == ~0ull || over_budget) {
      out.status = "bound";
      out.distance_m = bound;
    } else {
      out.status = "exact";
      out.exact = true;
      out.distance_m = best[goal].g;
      // The path; where a state's set grows by a bump only, the witness bumps there and decides again.
      std::vector<std::uint64_t> chain;
      for (std::uint64_t k = goal; k != ~0ull; k = best[k].parent) chain.push_back(k);
      std::reverse(chain.begin(), chain.end());
      out.path.clear();
      std::uint32_t before = 0;
      for (std::size_t i = 0; i < chain.size(); ++i) {
        const int s = static_cast<int>(chain[i] >> 32);
        const std::uint32_t mask = static_cast<std::uint32_t>(chain[i] & 0xffffffffu);
        if (i > 0) out.path.push_back({lattice.Rel(s), false});
        const std::uint32_t gained = mask & ~before;
        if (gained & bmask[s]) {  // a bump gives some of what this state adds: bump there, then decide again
          test.Evaluate(s, all, &hit, &bump_dir);
          for (int j = 0; j < m; ++j)
            if ((gained & (1u << j)) && bump_dir[j] >= 0) {
              out.path.push_back({lattice.Ahead(s, bump_dir[j]), true});
              break;
            }
          break;
        }
        before = mask;
      }
    }
  }
  if (lattice.omni()) HeadingsAlongDrives(&out.path);
  out.path_length_m = PathLength(out.path);
  return out;
}

}  // namespace m3p
