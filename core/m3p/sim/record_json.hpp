#pragma once
// The JSON forms of episode records (the `--json` output of `m3p run`).

#include <string>

#include "m3p/sim/mission.hpp"
#include "m3p/sim/recovery.hpp"

namespace m3p {

/// Serialises the record; keys are documented in README.md ("JSON output").
std::string RecoveryRecordToJson(const RecoveryRecord& record, int indent = 2);
/// The full mission's record (`m3p run`); embeds the recovery's record under "recovery".
std::string MissionRecordToJson(const MissionRecord& record, int indent = 2);

}  // namespace m3p
