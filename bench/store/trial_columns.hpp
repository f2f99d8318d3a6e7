#pragma once
// The typed columns of the results database's `trials` table, each declared once (OMPL's "name TYPE"
// run properties): its name, SQL type, unit, one line of documentation, whether it is a function of
// the trial's key (deterministic) or a measurement of time or the machine, the schema version that
// added it, and how its value is made from the trial. Everything that names trial columns reads this
// table: the schema and its upgrade (results_db.cpp), the inserts, merge, the list of
// non-deterministic columns, the `trial_columns` table that every database carries (the report reads
// units and docs from it), and the table in profiles/STUDIES.md (`m3p columns --markdown`; a test
// checks that the two agree). How to add a column: profiles/EXTENDING.md.

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "store/results_db.hpp"

namespace m3p::store {

/// What a column's value is made from: the trial as the runner hands it over and, when it produced
/// one, its episode record (`recovery` is the recovery's record: the record itself for `recover`,
/// its "recovery" member for `full`).
struct TrialView {
  const TrialResult* trial = nullptr;  ///< null when filling record columns of a stored row (upgrade, merge)
  const nlohmann::json* record = nullptr;
  const nlohmann::json* recovery = nullptr;
  bool full = false;  ///< mission "full"
};

struct TrialColumn {
  const char* name;
  const char* type;  ///< "INTEGER", "REAL" or "TEXT"
  const char* unit;  ///< "m", "s", "steps", ... ("" for none)
  const char* doc;
  bool deterministic;  ///< a function of the trial's key (false: time, the machine, how it ran)
  int since;           ///< the schema version that added it
  bool from_record;    ///< made from the episode record (NULL without one); else from the trial itself
  Value (*value)(const TrialView&);
};

/// A record member as a column value (booleans as 0/1, objects and arrays as JSON text, NULL when absent).
Value JsonValue(const nlohmann::json& object, const char* key);

/// Every column of `trials` after the row ids, in schema order (record_json last).
const std::vector<TrialColumn>& TrialColumns();

/// The record columns' values of one stored trial (its mission and record), for the columns added
/// after schema version `after` (upgrade and merge of older databases).
Row RecordColumnValues(const std::string& mission, const nlohmann::json& record, int after);

/// The table of profiles/STUDIES.md: | column | type | unit | meaning |.
std::string TrialColumnsMarkdown();

}  // namespace m3p::store
