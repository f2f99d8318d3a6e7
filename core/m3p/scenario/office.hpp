#pragma once
// The generated office worlds (profiles/SCENARIOS.md, "Generated worlds: offices"): worlds drawn from
// a seed, for evaluation on worlds no default was tuned on (issue 23). Corridors with rows of rooms of
// random sizes, doors of random widths and places, landmark templates sharing a small ID pool
// (look-alike groups of random size), corridor landmarks at random intervals, a random sensor range.
// The world is a function of the spec. LoadScenario("office:SEED[,bumper=0|1]") builds one.

#include <cstdint>
#include <string>

#include "m3p/scenario/scenario.hpp"

namespace m3p {

struct OfficeParams {
  std::uint64_t seed = 0;
  bool bumper = true;  ///< the robot has a bumper (as six_corridor's robot)
};

/// Reads `office:SEED[,bumper=0|1]`. Throws InputError naming the spec and the key.
OfficeParams ParseOfficeSpec(const std::string& spec);
/// The canonical spec: `office:SEED`, then `,bumper=0` for a robot without a bumper.
std::string OfficeSpec(const OfficeParams& params);
/// Builds and validates the world (ValidateScenario with require_kidnap = true).
Scenario GenerateOfficeScenario(const OfficeParams& params);

}  // namespace m3p
