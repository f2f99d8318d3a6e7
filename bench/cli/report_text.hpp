#pragma once
// Human-readable summaries of episode records for the terminal.

#include <string>

#include "m3p/scenario/scenario.hpp"
#include "m3p/sim/mission.hpp"
#include "m3p/sim/recovery.hpp"

namespace m3p {

std::string OneLineSummary(const RecoveryRecord& r);
std::string RecoverySummary(const RecoveryRecord& r, const Scenario& scenario);
std::string OneLineSummary(const MissionRecord& m);
std::string MissionSummary(const MissionRecord& m, const Scenario& scenario);

}  // namespace m3p
