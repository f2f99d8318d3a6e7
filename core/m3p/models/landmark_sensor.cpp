#include "m3p/models/landmark_sensor.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "m3p/common/error.hpp"

namespace m3p {

LandmarkSensor::LandmarkSensor(std::vector<Landmark> landmarks, SensorParams params, const CollisionMap& map,
                               double max_margin_m)
    : landmarks_(std::move(landmarks)), p_(params), map_(&map), max_margin_m_(max_margin_m) {
  M3P_CHECK(p_.range_m > 0.0, "LandmarkSensor: range must be positive");
  M3P_CHECK(p_.min_range_m >= 0.0 && p_.min_range_m < p_.range_m, "LandmarkSensor: minimum range must be in [0, range)");
  const Bounds& b = map.bounds();
  // Landmark lookup: a grid of kLookupCellM cells over the bounds grown by the largest query radius
  // (range + max margin); each cell lists, in ascending index, every landmark within that radius of
  // some point of the cell (centre distance <= radius + half diagonal), a superset that the query
  // then filters by exact distance.
  reach_m_ = p_.range_m + max_margin_m_;
  x0_ = b.x_min - reach_m_;
  y0_ = b.y_min - reach_m_;
  nx_ = static_cast<int>(std::ceil((b.Width() + 2 * reach_m_) / kLookupCellM)) + 1;
  ny_ = static_cast<int>(std::ceil((b.Height() + 2 * reach_m_) / kLookupCellM)) + 1;
  const double list_radius = reach_m_ + 0.5 * std::sqrt(2.0) * kLookupCellM;
  std::vector<std::vector<int>> cells(static_cast<std::size_t>(nx_) * ny_);
  occluders_.resize(landmarks_.size());
  for (std::size_t i = 0; i < landmarks_.size(); ++i) {
    const Vec2& l = landmarks_[i].position;
    const int ix0 = std::max(0, static_cast<int>(std::floor((l.x() - list_radius - x0_) / kLookupCellM)));
    const int ix1 = std::min(nx_ - 1, static_cast<int>(std::floor((l.x() + list_radius - x0_) / kLookupCellM)));
    const int iy0 = std::max(0, static_cast<int>(std::floor((l.y() - list_radius - y0_) / kLookupCellM)));
    const int iy1 = std::min(ny_ - 1, static_cast<int>(std::floor((l.y() + list_radius - y0_) / kLookupCellM)));
    for (int iy = iy0; iy <= iy1; ++iy)
      for (int ix = ix0; ix <= ix1; ++ix) {
        const Vec2 centre(x0_ + (ix + 0.5) * kLookupCellM, y0_ + (iy + 0.5) * kLookupCellM);
        if ((l - centre).norm() <= list_radius)
          cells[static_cast<std::size_t>(iy) * nx_ + ix].push_back(static_cast<int>(i));
      }
    for (int e : map.EdgesWithin(l, p_.range_m + 2.0 * max_margin_m_)) {
      const Segment& sg = map.edges()[e];
      occluders_[i].push_back({sg.a, sg.b, sg.a.cwiseMin(sg.b), sg.a.cwiseMax(sg.b)});
    }
  }
  cell_begin_.assign(cells.size() + 1, 0);
  for (std::size_t c = 0; c < cells.size(); ++c)
    cell_begin_[c + 1] = cell_begin_[c] + static_cast<std::uint32_t>(cells[c].size());
  cell_landmarks_.reserve(cell_begin_.back());
  for (const std::vector<int>& c : cells) cell_landmarks_.insert(cell_landmarks_.end(), c.begin(), c.end());
}

template <typename Fn>
void LandmarkSensor::ForEachNear(const Vec2& p, double radius, Fn&& fn) const {
  // radius <= reach_m_, so p's lookup cell lists every candidate, in ascending index.
  const double r2 = radius * radius;
  const double fx = std::floor((p.x() - x0_) / kLookupCellM);
  const double fy = std::floor((p.y() - y0_) / kLookupCellM);
  if (fx >= 0.0 && fx < nx_ && fy >= 0.0 && fy < ny_) {
    const std::size_t c = static_cast<std::size_t>(fy) * nx_ + static_cast<std::size_t>(fx);
    for (std::uint32_t k = cell_begin_[c]; k < cell_begin_[c + 1]; ++k) {
      const int i = static_cast<int>(cell_landmarks_[k]);
      const double d2 = (landmarks_[i].position - p).squaredNorm();
      if (d2 <= r2) fn(i, std::sqrt(d2));
    }
    return;
  }
  // Far outside the bounds (a diverged estimate): every landmark is a candidate.
  for (std::size_t i = 0; i < landmarks_.size(); ++i) {
    const double d2 = (landmarks_[i].position - p).squaredNorm();
    if (d2 <= r2) fn(static_cast<int>(i), std::sqrt(d2));
  }
}

Mat23 LandmarkSensor::Jacobian(const Pose& x, const Vec2& l) {
  const Vec2 d = l - Position(x);
  const double r2 = d.squaredNorm();
  const double r = std::sqrt(r2);
  Mat23 h;
  h << -d.x() / r, -d.y() / r, 0.0, d.y() / r2, -d.x() / r2, -1.0;
  return h;
}

Mat2 LandmarkSensor::NoiseCovariance(double distance_m) const {
  const double sr = p_.eta_range * distance_m + p_.sigma_range_m;
  const double sb = p_.eta_bearing * distance_m + p_.sigma_bearing_rad;
  Mat2 r = Mat2::Zero();
  r(0, 0) = sr * sr;
  r(1, 1) = sb * sb;
  return r;
}

namespace {
// The sight line stops 1 mm short of the landmark, so that a landmark mounted on a wall is visible
// from the wall's free side.
Vec2 SightEnd(const Vec2& p, const Vec2& l) {
  const Vec2 d = l - p;
  const double n = d.norm();
  return n > 2e-3 ? Vec2(l - d * (1e-3 / n)) : p;
}
}  // namespace

bool LandmarkSensor::CrossesAny(const Vec2& p, const Vec2& q, const std::vector<Occluder>& occ) const {
  const Vec2 lo = p.cwiseMin(q), hi = p.cwiseMax(q);
  for (const Occluder& o : occ) {
    if (o.hi.x() < lo.x() || o.lo.x() > hi.x() || o.hi.y() < lo.y() || o.lo.y() > hi.y()) continue;
    if (SegmentsIntersect(p, q, o.a, o.b)) return true;
  }
  return false;
}

bool LandmarkSensor::LineOfSight(const Vec2& p, int index) const {
  return !CrossesAny(p, SightEnd(p, landmarks_[index].position), occluders_[index]);
}

bool LandmarkSensor::IsVisible(const Pose& x, int index) const {
  const Vec2 p = Position(x);
  const Vec2 d = landmarks_[index].position - p;
  const double dist = d.norm();
  if (dist > p_.range_m || dist < p_.min_range_m || dist <= 0.0) return false;
  if (p_.half_fov_rad < kPi && std::abs(WrapAngle(std::atan2(d.y(), d.x()) - x[2])) > p_.half_fov_rad) return false;
  return LineOfSight(p, index);
}

bool LandmarkSensor::HasLandmarkNear(const Vec2& p, int id, double radius) const {
  bool found = false;
  ForEachNear(p, std::min(radius, reach_m_), [&](int i, double) { found = found || landmarks_[i].id == id; });
  return found;
}

void LandmarkSensor::VisibleLandmarks(const Pose& x, std::vector<int>* out) const {
  out->clear();
  ForEachNear(Position(x), p_.range_m, [&](int i, double) {
    if (IsVisible(x, i)) out->push_back(i);
  });
  // ForEachNear visits landmarks in ascending index: *out is sorted.
  assert(std::is_sorted(out->begin(), out->end()));
}

void LandmarkSensor::Observe(const Pose& x, std::vector<LandmarkObservation>* out) const {
  thread_local std::vector<int> visible;
  VisibleLandmarks(x, &visible);
  out->clear();
  for (int i : visible) {
    const Vec2 z = Measure(x, landmarks_[i].position);
    out->push_back({landmarks_[i].id, z[0], z[1]});
  }
}

void LandmarkSensor::ObserveNoisy(const Pose& x, Rng& rng, std::vector<LandmarkObservation>* out) const {
  thread_local std::vector<int> visible;
  VisibleLandmarks(x, &visible);
  out->clear();
  for (int i : visible) {
    const Vec2 z = Measure(x, landmarks_[i].position);
    const Mat2 r = NoiseCovariance(z[0]);
    const double nr = std::sqrt(r(0, 0)) * rng.Normal();
    const double nb = std::sqrt(r(1, 1)) * rng.Normal();
    out->push_back({landmarks_[i].id, z[0] + nr, WrapAngle(z[1] + nb)});
  }
}

bool LandmarkSensor::OcclusionAllows(const Vec2& p, int i, double margin_m, Visibility* vis_out) const {
  Visibility& vis = *vis_out;
  const Vec2 l = landmarks_[i].position;
  const std::vector<Occluder>& occ = occluders_[i];
  if (!occ.empty()) {
    const bool centre_clear = !CrossesAny(p, SightEnd(p, l), occ);
    if (margin_m <= 0.0) {
      if (!centre_clear) return false;
    } else if (centre_clear) {
      // Certain only if no occluder reaches into the cone of sight lines from the disk of radius
      // margin_m around p to l: at fraction t along the line the cone is margin_m * (1 - t) wide.
      // The line is cut into four pieces, each tested against the cone's width at its start.
      const Vec2 end = SightEnd(p, l);
      const Vec2 lo = p.cwiseMin(end).array() - margin_m, hi = p.cwiseMax(end).array() + margin_m;
      for (const Occluder& o : occ) {
        if (o.hi.x() < lo.x() || o.lo.x() > hi.x() || o.hi.y() < lo.y() || o.lo.y() > hi.y()) continue;
        if (SegmentSegmentDistance(p, end, o.a, o.b) >= margin_m) continue;
        for (int k = 0; k < 4 && vis == Visibility::kYes; ++k) {
          const double t0 = 0.25 * k, t1 = 0.25 * (k + 1);
          if (SegmentSegmentDistance(p + t0 * (end - p), p + t1 * (end - p), o.a, o.b) < margin_m * (1.0 - t0))
            vis = Visibility::kMaybe;
        }
        if (vis != Visibility::kYes) break;
      }
    } else {
      // Blocked at the mean. The boundary of the region from which l is visible consists of
      // pieces of occluder edges and of shadow rays (from each occluder vertex, pointing away
      // from l). If none of them comes within margin_m of p, the whole disk around p is in shadow.
      const double reach = p_.range_m + 2.0 * max_margin_m_;
      bool certain = true;
      for (const Occluder& o : occ) {
        if (PointSegmentDistance(p, o.a, o.b) < margin_m) {
          certain = false;
          break;
        }
        for (const Vec2& v : {o.a, o.b}) {
          const Vec2 away = v - l;
          const double n = away.norm();
          if (n <= 1e-12) continue;
          if (PointSegmentDistance(p, v, v + away * (reach / n)) < margin_m) {
            certain = false;
            break;
          }
        }
        if (!certain) break;
      }
      if (certain) return false;
      vis = Visibility::kMaybe;
    }
  }
  return true;
}

void LandmarkSensor::PreparePosition(const Vec2& p, double margin_m, PositionView* out) const {
  out->entries.clear();
  margin_m = ClampMargin(margin_m);
  out->p = p;
  out->margin_m = margin_m;
  ForEachNear(p, p_.range_m + margin_m, [&](int i, double dist) {
    if (dist <= 1e-9 || dist < p_.min_range_m - margin_m) return;
    Visibility vis =
        dist < p_.range_m - margin_m && !p_.NearTheNearLimit(dist, margin_m) ? Visibility::kYes : Visibility::kMaybe;
    if (!OcclusionAllows(p, i, margin_m, &vis)) return;
    const Vec2 d = landmarks_[i].position - p;
    out->entries.push_back({i, vis, dist, std::atan2(d.y(), d.x())});
  });
}

void LandmarkSensor::PredictVisibleAt(const PositionView& view, double heading, double margin_rad,
                                      std::vector<PredictedLandmark>* out) const {
  out->clear();
  const double margin_m = view.margin_m;
  for (const PositionView::Entry& e : view.entries) {
    Visibility vis = e.visibility;
    if (p_.half_fov_rad < kPi) {
      // PredictVisible's field-of-view rule (the same expressions, so the same decisions).
      if (margin_m >= e.dist) {
        vis = Visibility::kMaybe;
      } else {
        const double off = std::abs(WrapAngle(e.bearing - heading));
        const double slack = margin_rad + std::asin(margin_m / e.dist);
        if (off > p_.half_fov_rad + slack) continue;
        if (off > p_.half_fov_rad - slack) vis = Visibility::kMaybe;
      }
    }
    out->push_back({e.landmark, landmarks_[e.landmark].id, vis});
  }
}

inline void LandmarkSensor::PredictOne(const Vec2& p, double heading, int i, double dist, double margin_m,
                                       double margin_rad, bool occlusion_clear, std::vector<PredictedLandmark>* out) const {
  if (dist <= 1e-9 || dist < p_.min_range_m - margin_m) return;
  Visibility vis =
      dist < p_.range_m - margin_m && !p_.NearTheNearLimit(dist, margin_m) ? Visibility::kYes : Visibility::kMaybe;
  if (p_.half_fov_rad < kPi) {
    // From a point within margin_m the bearing of a landmark at distance dist turns by at most
    // asin(margin_m / dist), and by any angle once margin_m >= dist.
    if (margin_m >= dist) {
      vis = Visibility::kMaybe;
    } else {
      const Vec2 d = landmarks_[i].position - p;
      const double off = std::abs(WrapAngle(std::atan2(d.y(), d.x()) - heading));
      const double slack = margin_rad + std::asin(margin_m / dist);
      if (off > p_.half_fov_rad + slack) return;
      if (off > p_.half_fov_rad - slack) vis = Visibility::kMaybe;
    }
  }
  if (!occlusion_clear && !OcclusionAllows(p, i, margin_m, &vis)) return;
  out->push_back({i, landmarks_[i].id, vis});
}

void LandmarkSensor::PredictVisible(const Pose& mean, double margin_m, double margin_rad,
                                    std::vector<PredictedLandmark>* out) const {
  out->clear();
  margin_m = ClampMargin(margin_m);
  const Vec2 p = Position(mean);
  ForEachNear(p, p_.range_m + margin_m,
              [&](int i, double dist) { PredictOne(p, mean[2], i, dist, margin_m, margin_rad, false, out); });
  // ForEachNear visits landmarks in ascending index: *out is sorted by landmark.
  assert(std::is_sorted(out->begin(), out->end(), [](const PredictedLandmark& a, const PredictedLandmark& b) {
    return a.landmark < b.landmark;
  }));
}

VisibilityGrid LandmarkSensor::BuildVisibilityGrid(double margin_m, double cell_m, const Executor& ex,
                                                   std::size_t max_cells) const {
  M3P_CHECK(cell_m > 0.0 && max_cells > 0, "BuildVisibilityGrid: the cell size and the cell bound must be positive");
  VisibilityGrid g;
  g.margin_m_ = ClampMargin(margin_m);
  const CellGrid layout = FitCellGrid(map_->bounds(), cell_m, max_cells);
  g.cell_m_ = layout.cell_m;
  g.x0_ = layout.x0;
  g.y0_ = layout.y0;
  g.nx_ = layout.nx;
  g.ny_ = layout.ny;
  // Every point of a cell is within `half` of its centre (the half diagonal, and a little more so
  // that rounding and the sight line's 1 mm stop short of the landmark, which moves with the
  // viewpoint, cannot matter): a disk of margin_m about any such point lies in the disk of
  // margin_m + half about the centre, and so does every sight line from it.
  const double half = 0.5 * std::sqrt(2.0) * g.cell_m_ + 5e-3;
  const double grown = g.margin_m_ + half;
  const double list_radius = p_.range_m + g.margin_m_ + half;
  const bool omnidirectional = p_.half_fov_rad >= kPi;
  M3P_CHECK(landmarks_.size() <= VisibilityGrid::kIndexMask, "BuildVisibilityGrid: too many landmarks");
  std::vector<std::vector<std::uint32_t>> rows(static_cast<std::size_t>(g.ny_));
  std::vector<std::vector<std::uint32_t>> row_counts(static_cast<std::size_t>(g.ny_));
  std::vector<std::size_t> row_clear(static_cast<std::size_t>(g.ny_), 0), row_certain(row_clear);
  ex.ForRange(rows.size(), 1, [&](std::size_t r0, std::size_t r1) {
    for (std::size_t iy = r0; iy < r1; ++iy) {
      std::vector<std::uint32_t>& row = rows[iy];
      std::vector<std::uint32_t>& counts = row_counts[iy];
      counts.assign(static_cast<std::size_t>(g.nx_), 0);
      for (int ix = 0; ix < g.nx_; ++ix) {
        const Vec2 c(g.x0_ + (ix + 0.5) * g.cell_m_, g.y0_ + (static_cast<double>(iy) + 0.5) * g.cell_m_);
        const auto visit = [&](int i) {
          if ((landmarks_[i].position - c).norm() > list_radius) return;
          Visibility vis = Visibility::kYes;
          // Certainly hidden from the grown disk: hidden from every particle of the cell.
          if (!OcclusionAllows(c, i, grown, &vis)) return;
          const bool clear = vis == Visibility::kYes;
          // PredictOne's distance rules give kYes from every point of the cell (all within `half`
          // of c, whose 5 mm dwarf any rounding of the distance), and no field of view to check.
          const double dc = (landmarks_[i].position - c).norm();
          const bool certain = clear && omnidirectional && dc - half > 1e-9 && dc - half >= p_.min_range_m - g.margin_m_ &&
                               dc + half < p_.range_m - g.margin_m_ &&
                               (p_.min_range_m <= 0.0 || dc - half >= p_.min_range_m + g.margin_m_);
          row.push_back(static_cast<std::uint32_t>(i) | (clear ? VisibilityGrid::kClearBit : 0u) |
                        (certain ? VisibilityGrid::kCertainBit : 0u));
          row_clear[iy] += clear;
          row_certain[iy] += certain;
          ++counts[static_cast<std::size_t>(ix)];
        };
        if (list_radius <= reach_m_) {
          ForEachNear(c, list_radius, [&](int i, double) { visit(i); });
        } else {
          for (std::size_t i = 0; i < landmarks_.size(); ++i) visit(static_cast<int>(i));
        }
      }
    }
  });
  std::size_t total = 0;
  for (const auto& r : rows) total += r.size();
  M3P_CHECK(total < VisibilityGrid::kClearBit, "BuildVisibilityGrid: too many entries");
  g.begin_.assign(static_cast<std::size_t>(g.nx_) * g.ny_ + 1, 0);
  g.entries_.reserve(total);
  std::size_t cell = 0;
  for (std::size_t iy = 0; iy < rows.size(); ++iy) {
    g.entries_.insert(g.entries_.end(), rows[iy].begin(), rows[iy].end());
    for (std::uint32_t n : row_counts[iy]) {
      g.begin_[cell + 1] = g.begin_[cell] + n;
      ++cell;
    }
    g.clear_ += row_clear[iy];
    g.certain_ += row_certain[iy];
  }
  return g;
}

void LandmarkSensor::PredictVisible(const VisibilityGrid& grid, const Pose& mean, double margin_rad,
                                    std::vector<PredictedLandmark>* out) const {
  const Vec2 p = Position(mean);
  const std::ptrdiff_t cell = grid.CellOf(p);
  if (cell < 0) {
    PredictVisible(mean, grid.margin_m(), margin_rad, out);
    return;
  }
  out->clear();
  const double margin_m = grid.margin_m();
  const double radius = p_.range_m + margin_m;
  const double r2 = radius * radius;
  const std::uint32_t* e = grid.entries_.data() + grid.begin_[static_cast<std::size_t>(cell)];
  const std::uint32_t* end = grid.entries_.data() + grid.begin_[static_cast<std::size_t>(cell) + 1];
  for (; e != end; ++e) {
    const int i = static_cast<int>(*e & VisibilityGrid::kIndexMask);
    if ((*e & VisibilityGrid::kCertainBit) != 0) {
      out->push_back({i, landmarks_[i].id, Visibility::kYes});
      continue;
    }
    // ForEachNear's distance rule, the same expressions.
    const double d2 = (landmarks_[i].position - p).squaredNorm();
    if (!(d2 <= r2)) continue;
    PredictOne(p, mean[2], i, std::sqrt(d2), margin_m, margin_rad, (*e & VisibilityGrid::kClearBit) != 0, out);
  }
}

}  // namespace m3p
