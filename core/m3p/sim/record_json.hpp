#pragma once
// The JSON form of an episode record (the `--json` output of `m3p run`).

#include <string>

#include "m3p/sim/recovery.hpp"

namespace m3p {

/// Serialises the record; keys are documented in README.md ("JSON output").
std::string RecoveryRecordToJson(const RecoveryRecord& record, int indent = 2);

}  // namespace m3p
