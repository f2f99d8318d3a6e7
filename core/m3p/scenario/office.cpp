// The generated office worlds (`office:SEED[,bumper=0|1]`), documented in profiles/SCENARIOS.md
// ("Generated worlds: offices"): worlds no default of m3p was tuned on (issue 23), drawn from a seed.
//
// Geometry (world frame, metres; t = the wall thickness, C = the corridor width of this world):
//   x: a west spine corridor [0, C], then the rows of rooms, then an east spine corridor of width C;
//   y: P corridors, each with a row of rooms below it (doors in their top walls) and a row above it
//      (doors in their bottom walls); the rows of neighbouring corridors stand back to back.
// Unlike rooms:K, nothing is regular: every row has its own number of rooms and depth, every room its
// own width (in half metres, so that equal widths recur), door width and door place (one of three);
// each room holds one of a few landmark templates whose IDs come from one small shared pool, so that
// look-alike groups of every size occur: rooms of one template and size are exact twins, rooms of one
// template and different sizes are partial ones, and templates share IDs. Corridors carry landmarks at
// random intervals, some unique, some from a small look-alike pool of their own, and may have stretches
// where nothing is in range. The sensor's range is drawn too. A room above a corridor is turned by a
// half turn (its landmarks with it), as in rooms:K.

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include "m3p/common/error.hpp"
#include "m3p/common/format.hpp"
#include "m3p/common/rng.hpp"
#include "m3p/scenario/generated_world.hpp"
#include "m3p/scenario/office.hpp"

namespace m3p {

namespace {

constexpr std::string_view kPrefix = "office:";
using generated::kMinDoorM;
using generated::Rect;

constexpr double kWallM = 0.2;
constexpr int kCorridorPoolBase = 500;  // corridor look-alike IDs 501, 502, ...
constexpr int kUniqueIdBase = 1000;     // unique corridor IDs 1001, 1002, ...

struct Template {
  std::vector<std::pair<int, Vec2>> landmarks;  // (ID, room-local position in fractions of width, depth)
};

struct Room {
  Pose frame = Pose::Zero();  // room-local (u, v) in [0, w] x [0, d], door in the wall v = d
  double w = 0.0, d = 0.0;
};

}  // namespace

OfficeParams ParseOfficeSpec(const std::string& spec) {
  auto fail = [&](const std::string& field, const std::string& expected) -> void {
    throw InputError(spec, field, expected);
  };
  if (spec.rfind(kPrefix, 0) != 0) fail("", "expected office:SEED[,bumper=0|1]");
  const std::vector<std::string> parts = generated::SplitSpec(spec.substr(kPrefix.size()));
  OfficeParams p;
  {
    const std::string& text = parts[0];
    const char* end = text.data() + text.size();
    const auto [ptr, ec] = std::from_chars(text.data(), end, p.seed);
    if (text.empty() || ec != std::errc() || ptr != end)
      fail("office.SEED", "expected a non-negative integer seed, got '" + text + "'");
  }
  bool seen_bumper = false;
  for (std::size_t i = 1; i < parts.size(); ++i) {
    const std::string& kv = parts[i];
    const std::size_t eq = kv.find('=');
    if (eq == std::string::npos) fail("office", "expected key=value after a comma, got '" + kv + "'");
    const std::string key = kv.substr(0, eq), value = kv.substr(eq + 1);
    if (key != "bumper") fail("office." + key, "unknown key (expected: bumper)");
    if (seen_bumper) fail("office.bumper", "duplicate key");
    seen_bumper = true;
    if (value != "0" && value != "1") fail("office.bumper", "expected 0 or 1, got '" + value + "'");
    p.bumper = value == "1";
  }
  return p;
}

std::string OfficeSpec(const OfficeParams& p) {
  std::string s = std::string(kPrefix) + std::to_string(p.seed);
  if (!p.bumper) s += ",bumper=0";
  return s;
}

Scenario GenerateOfficeScenario(const OfficeParams& p) {
  const std::string spec = OfficeSpec(p);
  // The world's own stream: the seed mixed with a tag no episode stream uses (episode streams are keyed
  // by StreamKey(seed, purpose, ...), common/rng.hpp), so a world never shares draws with an episode.
  constexpr std::uint64_t kWorldStreamTag = 0x0FF1CE5EEDull;
  Rng rng(Mix64(Mix64(p.seed) ^ kWorldStreamTag));
  auto uniform_int = [&](int lo, int hi) { return lo + static_cast<int>(rng.UniformInt(static_cast<std::uint64_t>(hi - lo + 1))); };
  auto half_metres = [&](double lo, double hi) { return 0.5 * std::round(2.0 * rng.Uniform(lo, hi)); };

  // The world's draws, in a fixed order (the spec is the world).
  const double t = kWallM;
  const double range = 0.1 * std::round(10.0 * rng.Uniform(1.6, 3.0));
  const double c = 0.1 * std::round(10.0 * rng.Uniform(2.6, 3.6));
  const int corridors = uniform_int(1, 3);
  const int templates = uniform_int(2, 4);
  const int id_pool = uniform_int(5, 10);  // room landmark IDs 1..id_pool, shared by the templates
  std::vector<Template> tmpl(templates);
  for (Template& tp : tmpl) {
    const int n = uniform_int(5, 9);
    for (int i = 0; i < n; ++i)
      tp.landmarks.push_back({uniform_int(1, id_pool), Vec2(rng.Uniform(0.06, 0.94), rng.Uniform(0.06, 0.94))});
  }

  Scenario s;
  s.name = spec;
  s.source = "generated:" + spec;
  generated::UseSixCorridorModels(&s, p.bumper, range);

  // Rows: 2 per corridor. Widths first (the world's width is the widest row's).
  const int rows = 2 * corridors;
  std::vector<std::vector<double>> widths(rows);
  std::vector<double> depth(rows);
  double x_rooms1 = 0.0;
  const double x_rooms0 = c;
  for (int r = 0; r < rows; ++r) {
    depth[r] = half_metres(4.0, 7.0);
    const int n = uniform_int(2, 6);
    double x = x_rooms0 + t;
    for (int i = 0; i < n; ++i) {
      widths[r].push_back(half_metres(4.0, 7.0));
      x += widths[r].back() + t;
    }
    x_rooms1 = std::max(x_rooms1, x);
  }
  const double x_max = x_rooms1 + c;

  std::vector<Room> rooms;
  std::vector<double> corridor_y;  // centre lines
  std::vector<Vec2> doors;         // door centres, on the corridor side of the wall
  double y = 0.0;
  for (int r = 0; r < rows; ++r) {
    const bool doors_north = r % 2 == 0;
    const double d_row = depth[r];
    const double y0 = y, y1 = y + 2.0 * t + d_row;
    const std::string row = "row" + std::to_string(r);
    const double door_y0 = doors_north ? y1 - t : y0, door_y1 = doors_north ? y1 : y0 + t;
    const double back_y0 = doors_north ? y0 : y1 - t, back_y1 = doors_north ? y0 + t : y1;
    double xw = x_rooms0;
    double piece_x0 = x_rooms0;
    for (std::size_t i = 0; i < widths[r].size(); ++i) {
      const double w = widths[r][i];
      s.world.obstacles.push_back(Rect(row + "_side_wall" + std::to_string(i), xw, y0, xw + t, y1));
      const double xi = xw + t, yi = y0 + t;  // interior lower-left corner
      Room room;
      room.w = w;
      room.d = d_row;
      room.frame = doors_north ? Pose(xi, yi, 0.0) : Pose(xi + w, yi + d_row, WrapAngle(kPi));
      rooms.push_back(room);
      // The door: one of three places along the wall (room-local u of its centre), its width drawn.
      const double dw = std::min(0.1 * std::round(10.0 * rng.Uniform(kMinDoorM + 0.05, 2.2)), w - 1.5);
      const int place = uniform_int(0, 2);
      const double u = place == 0 ? 0.5 * w : place == 1 ? 0.75 + 0.5 * dw : w - 0.75 - 0.5 * dw;
      const double xd = doors_north ? xi + u : xi + w - u;
      s.world.obstacles.push_back(Rect(row + "_door_wall" + std::to_string(i), piece_x0, door_y0, xd - 0.5 * dw, door_y1));
      piece_x0 = xd + 0.5 * dw;
      doors.push_back(Vec2(xd, doors_north ? y1 + 0.6 : y0 - 0.6));
      xw += t + w;
    }
    const double x_used = xw + t;  // east end of this row's rooms
    s.world.obstacles.push_back(Rect(row + "_side_wall" + std::to_string(widths[r].size()), xw, y0, x_used, y1));
    s.world.obstacles.push_back(Rect(row + "_door_wall" + std::to_string(widths[r].size()), piece_x0, door_y0, x_used, door_y1));
    s.world.obstacles.push_back(Rect(row + "_back_wall", x_rooms0, back_y0, x_used, back_y1));
    if (x_used < x_rooms1 - 1e-9) s.world.obstacles.push_back(Rect(row + "_solid", x_used, y0, x_rooms1, y1));
    y = y1;
    if (doors_north) {
      corridor_y.push_back(y + 0.5 * c);
      y += c;
    }
  }
  const double y_max = y;
  s.world.bounds = Bounds{0.0, x_max, 0.0, y_max};

  // The rooms' landmarks: a template each, scaled to the room and turned with it.
  for (const Room& room : rooms) {
    const Template& tp = tmpl[rng.UniformInt(tmpl.size())];
    for (const auto& [id, f] : tp.landmarks)
      s.landmarks.push_back({id, Position(RoomToWorld(room.frame, Pose(f.x() * room.w, f.y() * room.d, 0.0)))});
  }
  // Corridor and spine landmarks: at random intervals, half of them unique, the rest from a pool of 3.
  int next_unique = kUniqueIdBase + 1;
  auto corridor_landmark = [&](const Vec2& at) {
    const bool unique = rng.Uniform01() < 0.5;
    const int id = unique ? next_unique++ : kCorridorPoolBase + 1 + static_cast<int>(rng.UniformInt(3));
    s.landmarks.push_back({id, at});
  };
  const double offset_max = 0.5 * c - 0.4;
  for (const double yc : corridor_y)
    for (double x = rng.Uniform(0.5, 3.0); x < x_max - 0.5; x += rng.Uniform(2.5, 8.0))
      corridor_landmark(Vec2(x, yc + rng.Uniform(-offset_max, offset_max)));
  for (const double xc : {0.5 * c, x_max - 0.5 * c})
    for (double yy = rng.Uniform(0.5, 3.0); yy < y_max - 0.5; yy += rng.Uniform(3.0, 9.0))
      corridor_landmark(Vec2(xc + rng.Uniform(-offset_max, offset_max), yy));

  // The mission: start in the first room, goal in the last, kidnapped into another room, at a pose
  // drawn 0.8 m or more from its walls, when the robot first comes within 1 m of the point in front of
  // the start room's door (or after 600 steps).
  const int k = static_cast<int>(rooms.size());
  auto in_room = [&](const Room& room, double fu, double fv, double heading) {
    const double margin = 0.8;
    return RoomToWorld(room.frame, Pose(margin + fu * (room.w - 2 * margin), margin + fv * (room.d - 2 * margin), heading));
  };
  s.start = in_room(rooms[0], 0.5, 0.3, 0.5 * kPi);
  s.goal = in_room(rooms[k - 1], 0.5, 0.5, 0.0);
  const int kidnap_room = 1 + static_cast<int>(rng.UniformInt(static_cast<std::uint64_t>(k - 1)));
  s.kidnap = in_room(rooms[kidnap_room], rng.Uniform01(), rng.Uniform01(), rng.Uniform(-kPi, kPi));
  KidnapTrigger trigger;
  trigger.center = doors[0];
  trigger.radius_m = 1.0;
  trigger.after_step = 600;
  s.kidnap_trigger = trigger;
  s.min_roadmap_nodes = 80;
  s.description = std::to_string(k) + " rooms of " + std::to_string(templates) + " landmark templates (IDs 1-" +
                  std::to_string(id_pool) + ") along " + std::to_string(corridors) + " corridor(s) " + Num(c) +
                  " m wide, sensor range " + Num(range) + " m; kidnapped into room " + std::to_string(kidnap_room);

  ValidateScenario(s, /*require_kidnap=*/true);
  return s;
}

}  // namespace m3p
