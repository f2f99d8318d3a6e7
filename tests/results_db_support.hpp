#pragma once
// Reading results databases in the tests that run the real m3p binary (study_test, slurm_test):
// one value of a query, and the rows of a study "timings aside" (without the columns that measure
// time or the machine), to compare two runs of the same trials.

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "store/results_db.hpp"

namespace m3p::test {

/// The first column of the first row of `sql` as an integer (-1 when there is none).
inline int Count(const std::filesystem::path& db_path, const std::string& sql) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* st = nullptr;
  int n = -1;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW)
    n = sqlite3_column_int(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(db);
  return n;
}

/// The first column of the first row of `sql` as text ("" when there is none).
inline std::string Text(const std::filesystem::path& db_path, const std::string& sql) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* st = nullptr;
  std::string s;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW) {
    const unsigned char* t = sqlite3_column_text(st, 0);
    s = t ? reinterpret_cast<const char*>(t) : "";
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return s;
}

/// Every row of `sql`, each as "column=value;..." over all its columns, in the order of their names
/// (so that a table whose columns were added later, by ALTER TABLE, reads the same).
inline std::vector<std::string> Rows(const std::filesystem::path& db_path, const std::string& sql,
                                     const std::set<std::string>& skip = {}) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK) << db_path;
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sql;
  std::vector<std::string> rows;
  while (st && sqlite3_step(st) == SQLITE_ROW) {
    std::map<std::string, std::string> fields;
    for (int i = 0; i < sqlite3_column_count(st); ++i) {
      if (skip.count(sqlite3_column_name(st, i))) continue;
      const unsigned char* t = sqlite3_column_text(st, i);
      fields[sqlite3_column_name(st, i)] = t ? reinterpret_cast<const char*>(t) : "NULL";
    }
    std::string row;
    for (const auto& [name, value] : fields) row += name + "=" + value + ";";
    rows.push_back(row);
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return rows;
}

/// The rows of `table` (trials, replans or mode_counts) without the columns that measure time or
/// the machine (store::NonDeterministicTrialColumns(), the replans' compute times) or are row ids,
/// ordered by trial key (and, for the child tables, by their own key).
inline std::vector<std::string> DeterministicRows(const std::filesystem::path& db_path, const std::string& table) {
  std::string sql;
  if (table == "trials") {
    sql = "SELECT * FROM trials ORDER BY trial_key";
  } else if (table == "replans") {
    sql =
        "SELECT t.trial_key, r.* FROM replans r JOIN trials t ON t.id = r.trial_id ORDER BY t.trial_key, "
        "r.replan_index";
  } else {
    sql =
        "SELECT t.trial_key, m.* FROM mode_counts m JOIN trials t ON t.id = m.trial_id ORDER BY t.trial_key, "
        "m.step";
  }
  std::set<std::string> skip = store::NonDeterministicTrialColumns();
  for (const char* c : {"trial_id", "targets_s", "candidates_s", "rollouts_s", "compute_s"}) skip.insert(c);
  return Rows(db_path, sql, skip);
}

/// The two databases hold the same trials, replans and mode counts, timings aside.
inline void ExpectSameTrials(const std::filesystem::path& a, const std::filesystem::path& b) {
  for (const char* table : {"trials", "replans", "mode_counts"}) {
    const std::vector<std::string> ra = DeterministicRows(a, table), rb = DeterministicRows(b, table);
    ASSERT_EQ(ra.size(), rb.size()) << table << ": " << a << " vs " << b;
    for (std::size_t i = 0; i < ra.size(); ++i) EXPECT_EQ(ra[i], rb[i]) << table << " row " << i;
  }
}

}  // namespace m3p::test
