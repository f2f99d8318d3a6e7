#pragma once
// Landmark observation model, eq. 11 of the paper: each visible landmark i yields
//   z_i = [ |d_i|, atan2(d_iy, d_ix) - theta ]^T + v_i,   d_i = L_i - p,
//   v_i ~ N(0, R_i),  R_i = diag((eta_r |d_i| + sigma_r)^2, (eta_theta |d_i| + sigma_theta)^2),
// together with the landmark's ID (IDs need not be unique). A landmark is visible when it lies within
// the sensor range, within the half field of view about the heading, and in clear line of sight
// (no obstacle edge crosses the segment robot -> landmark).
//
// Two kinds of visibility: the exact one, used for the true robot and for noise-free most-likely
// observations, and a margin-aware one used to predict what a belief mode should see. A mode is
// uncertain, so a landmark near the range limit, the edge of the field of view or a shadow boundary
// may or may not be seen; such landmarks are `kMaybe` and neither their presence nor their absence
// is held against the mode (see belief/association.hpp).
//
// Thread safety: all methods are const and touch only immutable data.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "m3p/common/executor.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/common/types.hpp"
#include "m3p/geometry/collision_map.hpp"

namespace m3p {

struct Landmark {
  int id = 0;     ///< appearance ID, shared by look-alike landmarks
  Vec2 position;  ///< [m]
};

struct SensorParams {
  double range_m = 2.0;                        ///< maximum range
  /// Minimum range: a landmark nearer than this is not sensed (it is under or beside the sensor, and
  /// its bearing is not defined at zero range). See ALGORITHMS.md, "The sensor's near limit".
  double min_range_m = 0.3;
  double half_fov_rad = kPi;                   ///< half field of view about the heading (pi = omnidirectional)
  double sigma_range_m = 0.05;                 ///< sigma_r of eq. 11
  double sigma_bearing_rad = 0.0174532925199;  ///< sigma_theta of eq. 11 (1 degree)
  double eta_range = 0.0;                      ///< eta_r of eq. 11 [m/m]
  double eta_bearing = 0.0;                    ///< eta_theta of eq. 11 [rad/m]

  /// A landmark at `distance_m` within `margin_m` of the near limit (on either side): seen from some
  /// position within the margin and not from another. Never with no near limit (min_range_m = 0).
  bool NearTheNearLimit(double distance_m, double margin_m) const {
    return min_range_m > 0.0 && distance_m < min_range_m + margin_m;
  }
};

/// One landmark measurement: what the robot senses (the physical landmark behind it is unknown).
struct LandmarkObservation {
  int id = 0;
  double range_m = 0.0;
  double bearing_rad = 0.0;
};

enum class Visibility : unsigned char { kNo = 0, kMaybe = 1, kYes = 2 };

/// A landmark a belief mode expects to see.
struct PredictedLandmark {
  int landmark = 0;  ///< index into the landmark list
  int id = 0;
  Visibility visibility = Visibility::kYes;
};

using Mat23 = Eigen::Matrix<double, 2, 3>;

/// PredictVisible's occlusion rule answered ahead of time for one position margin, on a grid of
/// square cells over the map's bounds (LandmarkSensor::BuildVisibilityGrid): each cell lists, in
/// ascending index, the landmarks within range + margin of some point of the cell, each either
/// `clear` (no sight line from within the margin of any point of the cell can be cut: the rule,
/// asked at the cell's centre with the margin grown by the cell's half diagonal, says certainly
/// visible) or to be checked exactly; landmarks the grown rule says are certainly hidden are left
/// out. Because the grown disk holds every particle's disk, the answers are the exact rule's
/// (PredictVisible(grid, ...) equals PredictVisible(mean, margin, ...): tested), only without the
/// segment tests for the clear ones. Immutable once built: share it between threads.
class VisibilityGrid {
 public:
  double margin_m() const { return margin_m_; }  ///< the position margin it answers (clamped)
  double cell_m() const { return cell_m_; }
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  std::size_t entries() const { return entries_.size(); }
  /// Entries whose occlusion is settled by the grid (the rest are checked per query).
  std::size_t clear_entries() const { return clear_; }
  /// Entries settled whole (kCertainBit: certainly visible from every point of their cell).
  std::size_t certain_entries() const { return certain_; }
  std::size_t bytes() const { return entries_.size() * sizeof(std::uint32_t) + begin_.size() * sizeof(std::uint32_t); }

 private:
  friend class LandmarkSensor;
  static constexpr std::uint32_t kClearBit = 0x80000000u;
  /// With kClearBit, for an omnidirectional sensor: every point of the cell sees the landmark
  /// certainly by the distance rules too (beyond the near limit's band and within range less the
  /// margin), so the query appends it as certainly visible without computing its distance.
  static constexpr std::uint32_t kCertainBit = 0x40000000u;
  static constexpr std::uint32_t kIndexMask = 0x3fffffffu;
  /// The cell of p, or -1 outside the grid.
  std::ptrdiff_t CellOf(const Vec2& p) const {
    const double fx = std::floor((p.x() - x0_) / cell_m_), fy = std::floor((p.y() - y0_) / cell_m_);
    if (!(fx >= 0.0 && fy >= 0.0 && fx < nx_ && fy < ny_)) return -1;
    return static_cast<std::ptrdiff_t>(fy) * nx_ + static_cast<std::ptrdiff_t>(fx);
  }
  double margin_m_ = 0.0, cell_m_ = 0.1;
  double x0_ = 0.0, y0_ = 0.0;
  int nx_ = 0, ny_ = 0;
  std::size_t clear_ = 0, certain_ = 0;
  std::vector<std::uint32_t> begin_;    // CSR offsets per cell
  std::vector<std::uint32_t> entries_;  // landmark index | kClearBit | kCertainBit
};

class LandmarkSensor {
 public:
  /// `max_margin_m` bounds the position margin of PredictVisible (it sizes the landmark-local
  /// occluder lists).
  LandmarkSensor(std::vector<Landmark> landmarks, SensorParams params, const CollisionMap& map,
                 double max_margin_m = 1.0);

  const std::vector<Landmark>& landmarks() const { return landmarks_; }
  const SensorParams& params() const { return p_; }
  const CollisionMap& map() const { return *map_; }
  /// A position margin as PredictVisible uses it: clamped to [0, max_margin_m] (the occluder lists'
  /// reach). A VisibilityGrid answers for the clamped margin it was built with.
  double ClampMargin(double margin_m) const { return std::clamp(margin_m, 0.0, max_margin_m_); }

  /// h(x, 0) for landmark position l: (range, wrapped bearing).
  static Vec2 Measure(const Pose& x, const Vec2& l) {
    const Vec2 d = l - Position(x);
    return Vec2(d.norm(), WrapAngle(std::atan2(d.y(), d.x()) - x[2]));
  }
  /// H = dh/dx at x for landmark l (requires l != position of x).
  static Mat23 Jacobian(const Pose& x, const Vec2& l);
  /// R_i for a landmark at distance d.
  Mat2 NoiseCovariance(double distance_m) const;

  /// Exact visibility of landmark `index` from x.
  bool IsVisible(const Pose& x, int index) const;

  /// Noise-free observation h(x, 0) of every visible landmark, ordered by landmark index.
  void Observe(const Pose& x, std::vector<LandmarkObservation>* out) const;
  /// A noisy observation h(x, v) of every visible landmark (visibility is decided at x).
  void ObserveNoisy(const Pose& x, Rng& rng, std::vector<LandmarkObservation>* out) const;

  /// Indices of the visible landmarks from x, ascending (exact visibility).
  void VisibleLandmarks(const Pose& x, std::vector<int>* out) const;

  /// True when a landmark with `id` lies within `radius` (<= range + max margin) of p.
  bool HasLandmarkNear(const Vec2& p, int id, double radius) const;

  /// Landmarks a mode at `mean` should see, with margins: `margin_m` on position and
  /// `margin_rad` on heading. Landmarks that are certainly invisible are omitted.
  void PredictVisible(const Pose& mean, double margin_m, double margin_rad, std::vector<PredictedLandmark>* out) const;

  /// PredictVisible in two stages, for many headings at one position (Algorithm 1's lattice has a
  /// cell's headings in a row): what does not depend on the heading (the landmarks in reach, their
  /// distance rule and their occlusion with the margin), once per position; then the field-of-view
  /// rule per heading. PredictVisibleAt(view, heading, margin_rad) equals PredictVisible((p, heading),
  /// margin_m, margin_rad) for the view of (p, margin_m) (tested).
  struct PositionView {
    struct Entry {
      int landmark = 0;
      Visibility visibility = Visibility::kYes;  ///< by distance and occlusion
      double dist = 0.0;
      double bearing = 0.0;  ///< atan2 of the landmark from p (world frame)
    };
    Vec2 p = Vec2::Zero();
    double margin_m = 0.0;  ///< clamped as PredictVisible clamps it
    std::vector<Entry> entries;  ///< ascending landmark index
  };
  void PreparePosition(const Vec2& p, double margin_m, PositionView* out) const;
  void PredictVisibleAt(const PositionView& view, double heading, double margin_rad,
                        std::vector<PredictedLandmark>* out) const;

  /// The grid of PredictVisible's occlusion rule for position margin `margin_m` (clamped as
  /// PredictVisible clamps it), with cells of `cell_m` (grown, if need be, so that the grid has at
  /// most `max_cells` cells). Rows are built through `ex`; the grid is the same with any executor.
  VisibilityGrid BuildVisibilityGrid(double margin_m, double cell_m, const Executor& ex = Serial(),
                                     std::size_t max_cells = std::size_t{1} << 22) const;
  /// PredictVisible(mean, grid.margin_m(), margin_rad, out) through the grid (the same result; a
  /// position outside the grid takes the direct path).
  void PredictVisible(const VisibilityGrid& grid, const Pose& mean, double margin_rad,
                      std::vector<PredictedLandmark>* out) const;

 private:
  /// The occlusion rule of PredictVisible for landmark i from p with position margin `margin_m`:
  /// false when the landmark is certainly hidden; otherwise *vis is lowered to kMaybe where a sight
  /// line from within the margin may be cut (never raised).
  bool OcclusionAllows(const Vec2& p, int i, double margin_m, Visibility* vis) const;
  /// PredictVisible's rules for landmark i at distance `dist` (> 0, within range + margin) from p:
  /// appends it to *out unless it is certainly invisible. `occlusion_clear`: the occlusion rule is
  /// known to leave it visible (a VisibilityGrid's clear entry), so it is not asked.
  inline void PredictOne(const Vec2& p, double heading, int i, double dist, double margin_m, double margin_rad,
                  bool occlusion_clear, std::vector<PredictedLandmark>* out) const;
  template <typename Fn>
  void ForEachNear(const Vec2& p, double radius, Fn&& fn) const;
  bool LineOfSight(const Vec2& p, int index) const;

  std::vector<Landmark> landmarks_;
  SensorParams p_;
  const CollisionMap* map_;
  double max_margin_m_;
  // Landmark lookup grid (see the constructor): CSR lists of the landmarks within reach of each cell.
  static constexpr double kLookupCellM = 0.5;
  double reach_m_ = 1.0;
  int nx_ = 1, ny_ = 1;
  double x0_ = 0.0, y0_ = 0.0;
  std::vector<std::uint32_t> cell_begin_;
  std::vector<std::uint32_t> cell_landmarks_;
  // Obstacle edges that can occlude each landmark (within range + 2 x max margin of it), with their
  // bounding boxes for quick rejection.
  struct Occluder {
    Vec2 a, b, lo, hi;
  };
  bool CrossesAny(const Vec2& p, const Vec2& q, const std::vector<Occluder>& occ) const;
  std::vector<std::vector<Occluder>> occluders_;
};

}  // namespace m3p
