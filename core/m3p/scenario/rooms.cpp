// The generated look-alike rooms world (`rooms:K[,key=value...]`), documented in
// profiles/SCENARIOS.md ("Generated worlds").
//
// Geometry (world frame, metres; W = room_m, t = wall_m, C = corridor_m, D = door_m):
//   x: a west spine corridor [0, C], then `cols` room cells of width W + t that share their side
//      walls, then an east spine corridor of width C.
//   y: rows of rooms from the bottom; rows 2p and 2p + 1 face corridor p (row 2p below it with its
//      doors in its top walls, row 2p + 1 above it with its doors in its bottom walls). Each row is
//      t + W + t high; rows of neighbouring pairs stand back to back.
// Every room is the same square with its door centred in one wall; a room above a corridor is a
// room below it turned by a half turn, and its landmarks are turned with it, so that every
// room-local pose sees exactly the same observation (range, bearing, ID) in every room. Unused
// cells of a partly filled last row are solid. Unique landmarks sit on corridor centre lines at the
// spine junctions and midway between neighbouring doors; the generator checks that none of them,
// and no landmark of another room, is within sensor range plus the largest visibility margin of any
// door opening (every sight line from inside a room leaves through its door), so that a kidnap in
// one room gives one mode per room.

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "m3p/common/error.hpp"
#include "m3p/common/format.hpp"
#include "m3p/scenario/generated_world.hpp"
#include "m3p/scenario/scenario.hpp"

namespace m3p {

namespace {

using generated::kMinDoorM;
using generated::Rect;

constexpr std::string_view kPrefix = "rooms:";

// six_corridor's sensor range (its robot, motion and sensor noise: generated::UseSixCorridorModels).
constexpr double kRangeM = 2.0;
// MeasurementUpdateParams::margin_max_m: a mode may count a landmark this far beyond the range as
// maybe visible. The look-alike checks use range + this margin.
constexpr double kLargestMarginM = 0.5;

// The room's landmark layout in fractions of room_m, room-local (door in the wall v = room_m, centred).
// IDs are 1, 2, ... in this order. Nine landmarks so that most in-room poses see at least two.
constexpr double kRoomLandmarks[][2] = {{0.08, 0.08}, {0.40, 0.03}, {0.97, 0.15}, {0.97, 0.70}, {0.03, 0.45},
                                        {0.45, 0.40}, {0.20, 0.97}, {0.75, 0.95}, {0.80, 0.45}};
constexpr int kUniqueIdBase = 1000;     // corridor landmarks have IDs 1001, 1002, ...
constexpr double kUniqueOffsetM = 0.3;  // corridor landmarks sit this far north of the centre line

// Room-local mission poses, in fractions of room_m (headings in radians). The kidnap pose sees
// landmarks 1, 2, 5 and 6 (at room_m = 6).
constexpr double kKidnapLocal[3] = {0.25, 0.25, 0.8};
constexpr double kStartLocal[3] = {0.75, 0.25, 1.5707963267948966};
constexpr double kGoalLocal[3] = {0.50, 0.50, 0.0};

// Distance from point p to the axis-aligned rectangle [lo, hi] (0 inside).
double RectDistance(const Vec2& p, const Vec2& lo, const Vec2& hi) {
  const double dx = std::max({lo.x() - p.x(), 0.0, p.x() - hi.x()});
  const double dy = std::max({lo.y() - p.y(), 0.0, p.y() - hi.y()});
  return std::hypot(dx, dy);
}

int DefaultRows(int k) {
  if (k <= 1) return 1;
  // Square-ish: a pair of rows is 2 (W + 2t) + C = 15.8 m high, a column W + t = 6.2 m wide.
  const int rows = 2 * std::max(1, static_cast<int>(std::lround(0.45 * std::sqrt(static_cast<double>(k)))));
  return std::min(rows, k);
}

struct Door {
  Vec2 lo, hi;  // the opening through the wall
  int room = 0;
};

}  // namespace

Pose RoomToWorld(const Pose& frame, const Pose& local) {
  const double c = std::cos(frame[2]), s = std::sin(frame[2]);
  return Pose(frame[0] + c * local[0] - s * local[1], frame[1] + s * local[0] + c * local[1],
              WrapAngle(local[2] + frame[2]));
}

RoomsParams ParseRoomsSpec(const std::string& spec) {
  auto fail = [&](const std::string& field, const std::string& expected) -> void {
    throw InputError(spec, field, expected);
  };
  if (spec.rfind(kPrefix, 0) != 0) fail("", "expected rooms:K[,key=value...]");
  const std::vector<std::string> parts = generated::SplitSpec(spec.substr(kPrefix.size()));
  auto parse_int = [&](const std::string& text, const std::string& field) {
    int v = 0;
    const char* end = text.data() + text.size();
    const auto [ptr, ec] = std::from_chars(text.data(), end, v);
    if (text.empty() || ec != std::errc() || ptr != end) fail(field, "expected an integer, got '" + text + "'");
    return v;
  };
  auto parse_double = [&](const std::string& text, const std::string& field) {
    double v = 0.0;
    const char* end = text.data() + text.size();
    const auto [ptr, ec] = std::from_chars(text.data(), end, v);
    if (text.empty() || ec != std::errc() || ptr != end || !std::isfinite(v))
      fail(field, "expected a finite number, got '" + text + "'");
    return v;
  };

  RoomsParams p;
  p.rooms = parse_int(parts[0], "rooms.K");
  std::vector<std::string> seen;
  for (std::size_t i = 1; i < parts.size(); ++i) {
    const std::string& kv = parts[i];
    const std::size_t eq = kv.find('=');
    if (eq == std::string::npos) fail("rooms", "expected key=value after a comma, got '" + kv + "'");
    const std::string key = kv.substr(0, eq), value = kv.substr(eq + 1);
    const std::string field = "rooms." + key;
    if (std::find(seen.begin(), seen.end(), key) != seen.end()) fail(field, "duplicate key");
    seen.push_back(key);
    if (key == "rows") {
      p.rows = parse_int(value, field);
    } else if (key == "room_m") {
      p.room_m = parse_double(value, field);
    } else if (key == "door_m") {
      p.door_m = parse_double(value, field);
    } else if (key == "wall_m") {
      p.wall_m = parse_double(value, field);
    } else if (key == "corridor_m") {
      p.corridor_m = parse_double(value, field);
    } else if (key == "unique_every") {
      p.unique_every = parse_int(value, field);
    } else if (key == "kidnap_room") {
      p.kidnap_room = parse_int(value, field);
    } else if (key == "bumper") {
      const int b = parse_int(value, field);
      if (b != 0 && b != 1) fail(field, "expected 0 or 1, got '" + value + "'");
      p.bumper = b == 1;
    } else {
      fail(field,
           "unknown key (expected one of: rows, room_m, door_m, wall_m, corridor_m, unique_every, kidnap_room, bumper)");
    }
  }
  return p;
}

std::string RoomsSpec(const RoomsParams& p) {
  const RoomsParams d;
  std::string s = std::string(kPrefix) + std::to_string(p.rooms);
  if (p.rows != d.rows) s += ",rows=" + std::to_string(p.rows);
  if (p.room_m != d.room_m) s += ",room_m=" + Num(p.room_m);
  if (p.door_m != d.door_m) s += ",door_m=" + Num(p.door_m);
  if (p.wall_m != d.wall_m) s += ",wall_m=" + Num(p.wall_m);
  if (p.corridor_m != d.corridor_m) s += ",corridor_m=" + Num(p.corridor_m);
  if (p.unique_every != d.unique_every) s += ",unique_every=" + std::to_string(p.unique_every);
  if (p.kidnap_room != d.kidnap_room) s += ",kidnap_room=" + std::to_string(p.kidnap_room);
  if (p.bumper != d.bumper) s += std::string(",bumper=") + (p.bumper ? "1" : "0");
  return s;
}

Scenario GenerateRoomsScenario(const RoomsParams& p, RoomsLayout* layout_out) {
  const std::string spec = RoomsSpec(p);
  const std::string source = "generated:" + spec;
  auto fail = [&](const std::string& field, const std::string& expected) -> void {
    throw InputError(source, field, expected);
  };
  const int k = p.rooms;
  if (k < 1 || k > 1024) fail("rooms.K", "expected an integer in [1, 1024], got " + std::to_string(k));
  const int rows = p.rows == 0 ? DefaultRows(k) : p.rows;
  if (rows < 1 || rows > k)
    fail("rooms.rows",
         "expected 0 (automatic) or an integer in [1, K = " + std::to_string(k) + "], got " + std::to_string(p.rows));
  if (!(p.room_m >= 4.0 && p.room_m <= 7.0)) fail("rooms.room_m", "expected a number in [4, 7], got " + Num(p.room_m));
  if (!(p.wall_m >= 0.05 && p.wall_m <= 1.0))
    fail("rooms.wall_m", "expected a number in [0.05, 1], got " + Num(p.wall_m));
  if (!(p.door_m >= kMinDoorM && p.door_m <= p.room_m - 1.0))
    fail("rooms.door_m", "expected a number in [" + Num(kMinDoorM) + ", room_m - 1 = " + Num(p.room_m - 1.0) +
                             "] (the planner's robot disk, radius 0.46 m plus 0.15 m clearance, must pass), got " +
                             Num(p.door_m));
  if (!(p.corridor_m >= kMinDoorM && p.corridor_m <= 10.0))
    fail("rooms.corridor_m", "expected a number in [" + Num(kMinDoorM) + ", 10], got " + Num(p.corridor_m));
  if (p.unique_every < 1) fail("rooms.unique_every", "expected an integer >= 1, got " + std::to_string(p.unique_every));
  const int kidnap_room = p.kidnap_room < 0 ? k / 2 : p.kidnap_room;
  if (p.kidnap_room < -1 || kidnap_room >= k)
    fail("rooms.kidnap_room", "expected -1 (K / 2) or a room index in [0, " + std::to_string(k - 1) + "], got " +
                                  std::to_string(p.kidnap_room));

  const double w = p.room_m, t = p.wall_m, c = p.corridor_m, d = p.door_m;
  const int cols = (k + rows - 1) / rows;
  const double cell = w + t;
  const double x_rooms0 = c;                    // west end of the room rows
  const double x_rooms1 = c + t + cols * cell;  // east end of the room rows
  const double x_max = x_rooms1 + c;            // the east spine ends here
  const double row_h = 2.0 * t + w;

  Scenario s;
  s.name = spec;
  s.source = source;
  s.description = std::to_string(k) + " look-alike rooms in " + std::to_string(rows) + " rows of " +
                  std::to_string(cols) + ", doors onto shared corridors, unique landmarks in the corridors";
  generated::UseSixCorridorModels(&s, p.bumper, kRangeM);

  RoomsLayout layout;
  layout.rows = rows;
  layout.cols = cols;
  layout.kidnap_room = kidnap_room;
  layout.room_landmarks = static_cast<int>(std::size(kRoomLandmarks));
  layout.room_frames.resize(k);

  std::vector<Door> doors;
  std::vector<double> corridor_centre_y;
  std::vector<int> landmark_room;  // room of each landmark, -1 for the corridor ones
  double y = 0.0;
  for (int r = 0; r < rows; ++r) {
    const bool doors_north = r % 2 == 0;  // the lower row of a pair faces the corridor above it
    const int first = r * cols;
    const int in_row = std::clamp(k - first, 0, cols);
    const std::string row = "row" + std::to_string(r);
    const double y0 = y, y1 = y + row_h;
    const double door_y0 = doors_north ? y1 - t : y0, door_y1 = doors_north ? y1 : y0 + t;
    const double back_y0 = doors_north ? y0 : y1 - t, back_y1 = doors_north ? y0 + t : y1;
    const double x_used = x_rooms0 + t + in_row * cell;  // east end of this row's rooms
    if (in_row < cols) s.world.obstacles.push_back(Rect(row + "_solid", x_used - t, y0, x_rooms1, y1));
    if (in_row > 0) {
      s.world.obstacles.push_back(Rect(row + "_back_wall", x_rooms0, back_y0, x_used, back_y1));
      for (int i = 0; i <= in_row; ++i) {
        const double xw = x_rooms0 + i * cell;
        s.world.obstacles.push_back(Rect(row + "_side_wall" + std::to_string(i), xw, y0, xw + t, y1));
      }
      double piece_x0 = x_rooms0;
      for (int i = 0; i < in_row; ++i) {
        const double xd = x_rooms0 + i * cell + t + 0.5 * w;  // door centre
        s.world.obstacles.push_back(
            Rect(row + "_door_wall" + std::to_string(i), piece_x0, door_y0, xd - 0.5 * d, door_y1));
        piece_x0 = xd + 0.5 * d;
        doors.push_back({Vec2(xd - 0.5 * d, door_y0), Vec2(xd + 0.5 * d, door_y1), first + i});
      }
      s.world.obstacles.push_back(
          Rect(row + "_door_wall" + std::to_string(in_row), piece_x0, door_y0, x_used, door_y1));
    }
    for (int i = 0; i < in_row; ++i) {
      const double xi = x_rooms0 + i * cell + t, yi = y0 + t;  // interior lower-left corner
      layout.room_frames[first + i] = doors_north ? Pose(xi, yi, 0.0) : Pose(xi + w, yi + w, WrapAngle(kPi));
    }
    y = y1;
    if (doors_north) {  // the corridor this row faces
      corridor_centre_y.push_back(y + 0.5 * c);
      y += c;
    }
  }
  const double y_max = y;
  s.world.bounds = Bounds{0.0, x_max, 0.0, y_max};

  // The rooms' landmarks: the same layout, turned with each room.
  for (int q = 0; q < k; ++q) {
    for (std::size_t i = 0; i < std::size(kRoomLandmarks); ++i) {
      const Pose world =
          RoomToWorld(layout.room_frames[q], Pose(kRoomLandmarks[i][0] * w, kRoomLandmarks[i][1] * w, 0));
      s.landmarks.push_back({static_cast<int>(i) + 1, Position(world)});
      landmark_room.push_back(q);
    }
  }
  // Unique landmarks: candidate places on each corridor (the west junction, midway between
  // neighbouring door columns, the east junction), every unique_every-th one and the east junction, kUniqueOffsetM
  // north of the centre line. The offset breaks the layout's half-turn symmetry: without it a unique landmark at the
  // centre of the world would look the same to a mode and to its half-turn twin.
  int next_id = kUniqueIdBase + 1;
  for (std::size_t corridor = 0; corridor < corridor_centre_y.size(); ++corridor) {
    for (int i = 0; i <= cols; ++i) {
      if (i % p.unique_every != 0 && i != cols) continue;
      const double x = i == 0 ? 0.5 * c : i == cols ? x_max - 0.5 * c : x_rooms0 + i * cell + 0.5 * t;
      layout.unique_landmarks.push_back(static_cast<int>(s.landmarks.size()));
      s.landmarks.push_back({next_id++, Vec2(x, corridor_centre_y[corridor] + kUniqueOffsetM)});
      landmark_room.push_back(-1);
    }
  }

  // The look-alike property: no landmark outside a room within range + margin of its door.
  const double reach = kRangeM + kLargestMarginM;
  for (const Door& door : doors) {
    for (std::size_t l = 0; l < s.landmarks.size(); ++l) {
      if (landmark_room[l] == door.room) continue;
      const double dist = RectDistance(s.landmarks[l].position, door.lo, door.hi);
      // A room's own row neighbours are reached through the door wall (door too wide for the cell),
      // everything else across the corridor.
      const bool same_row = landmark_room[l] >= 0 && landmark_room[l] / cols == door.room / cols;
      if (dist <= reach)
        fail(same_row ? "rooms.door_m" : "rooms.corridor_m",
             "expected every landmark outside a room farther than the sensor range plus the largest visibility "
             "margin (" +
                 Num(reach) + " m) from its door; landmark ID " + std::to_string(s.landmarks[l].id) + " is " +
                 Num(dist) + " m from the door of room " + std::to_string(door.room) +
                 " (widen the corridor or the rooms, or narrow the doors)");
    }
  }

  layout.start_room = 0;
  layout.goal_room = k > 1 ? 1 : 0;
  layout.kidnap_local = Pose(kKidnapLocal[0] * w, kKidnapLocal[1] * w, kKidnapLocal[2]);
  layout.start_local = Pose(kStartLocal[0] * w, kStartLocal[1] * w, kStartLocal[2]);
  layout.goal_local = Pose(kGoalLocal[0] * w, kGoalLocal[1] * w, kGoalLocal[2]);
  s.kidnap = RoomToWorld(layout.room_frames[kidnap_room], layout.kidnap_local);
  s.start = RoomToWorld(layout.room_frames[layout.start_room], layout.start_local);
  s.goal = RoomToWorld(layout.room_frames[layout.goal_room], layout.goal_local);
  // The mission kidnaps the robot as it leaves the start room (room 0 faces north): half a metre
  // outside its door, or after 600 steps.
  KidnapTrigger trigger;
  trigger.center = Vec2(x_rooms0 + t + 0.5 * w, row_h + 0.5);
  trigger.radius_m = 1.0;
  trigger.after_step = 600;
  s.kidnap_trigger = trigger;
  s.min_roadmap_nodes = 80;

  ValidateScenario(s, /*require_kidnap=*/true);
  if (layout_out) *layout_out = std::move(layout);
  return s;
}

}  // namespace m3p
