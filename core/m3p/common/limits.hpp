#pragma once
// The documented limits on what m3p accepts as input (README, "Limits"; profiles/SCENARIOS.md). Every
// loader estimates what an input will allocate and how much work its setup costs before allocating, and
// refuses an input past these limits with an InputError naming the field, instead of running out of
// memory or time. They are generous for the worlds of the paper (six_corridor uses well under 1% of each)
// and keep the worst case within about 1 GB of memory and a few seconds of setup on one core.

#include <cstddef>
#include <cstdint>

namespace m3p::limits {

/// Input files are read whole; larger ones are refused. Scenario files (YAML, the authors' setup XML) are
/// small by nature and their parse trees cost about 100 bytes per number; meshes and roadmap files may be
/// larger.
inline constexpr std::uintmax_t kMaxScenarioFileBytes = 4u << 20;  // 4 MiB
inline constexpr std::uintmax_t kMaxDataFileBytes = 64u << 20;     // 64 MiB: OBJ meshes, roadmap files

/// Landmarks of a scenario.
inline constexpr std::size_t kMaxLandmarks = 10'000;
/// Obstacle vertices of a scenario, over all polygons, and of one polygon (simplicity is checked in
/// O(n^2) per polygon).
inline constexpr std::size_t kMaxObstacleVertices = 100'000;
inline constexpr std::size_t kMaxPolygonVertices = 4'096;
/// |x| and |y| of every vertex, landmark, pose and bound [m]: keeps grid indices far inside int.
inline constexpr double kMaxCoordinateM = 1e6;

/// Cells of a uniform grid over the world bounds: the collision grid (0.5 m cells by default: 1 km^2)
/// and the landmark hash (cells of sensor range + margin).
inline constexpr double kMaxGridCells = 4e6;
/// Entries of the collision grid's per-cell lists (each obstacle edge in the cells within its reach, each
/// polygon in the cells of its bounding box): 4 bytes each, twice that while they are built.
inline constexpr double kMaxGridListEntries = 5e7;
/// Elementary tests of the setup of one world: collision-grid construction (obstacle edge x cell
/// distance tests over each edge's reach, cell-centre x vertex inside tests for the polygons whose
/// bounding box covers the cell) plus the landmark
/// occluder lists (landmark x obstacle edge tests, an upper bound). 2e9 is a few seconds on one core.
inline constexpr double kMaxSetupTests = 2e9;
/// Poses of Algorithm 1's lattice (grid cells x headings) before the collision test: each costs about
/// 150 bytes when it survives the prefilter (all do when no landmark is in sight). The largest generated
/// world, rooms:1024,room_m=7, needs 3.3 million.
inline constexpr double kMaxLatticePoses = 4e6;

/// Nodes and edges of a FIRM roadmap loaded from a file, which bound the dynamic programming on it. A
/// mission builds at most firm.max_nodes (<= 5,000, sim/params.cpp) sampled nodes, plus start, goal and
/// the rejoined belief, with at most firm.max_neighbours (<= 100) edges out of and into each: by default
/// 600 nodes and about 12,000 edges.
/// FIRM's default node budget (FirmParams::max_nodes): a scenario's roadmap.min_nodes may not exceed it
/// (scenario/validate.cpp), or it would silently become this.
inline constexpr int kFirmMaxNodesDefault = 600;
inline constexpr std::size_t kMaxRoadmapNodes = 10'000;
inline constexpr std::size_t kMaxRoadmapEdges = 1'000'000;

}  // namespace m3p::limits
