#include "store/results_db.hpp"

#include "store/trial_columns.hpp"

#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include <zlib.h>

namespace m3p::store {

namespace {

const char* kSchemaTemplate = R"sql(
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS studies(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL, profile_source TEXT, profile_text TEXT NOT NULL, profile_hash TEXT NOT NULL,
  git_commit TEXT NOT NULL, git_dirty INTEGER NOT NULL, m3p_version TEXT,
  host TEXT, cpu_model TEXT, cores INTEGER, compiler TEXT, build_type TEXT,
  command TEXT, jobs INTEGER, shard TEXT, trials_planned INTEGER, trials_run INTEGER,
  started_at TEXT NOT NULL, finished_at TEXT,
  slurm_job_id TEXT, slurm_array_job_id TEXT, slurm_array_task_id TEXT, trials_elapsed_s REAL);
CREATE TABLE IF NOT EXISTS configurations(
  id INTEGER PRIMARY KEY, name TEXT NOT NULL, preset TEXT NOT NULL, fingerprint TEXT NOT NULL,
  overrides TEXT NOT NULL, UNIQUE(name, fingerprint));
CREATE TABLE IF NOT EXISTS config_params(
  configuration_id INTEGER NOT NULL REFERENCES configurations(id), name TEXT NOT NULL, value TEXT NOT NULL,
  PRIMARY KEY(configuration_id, name));
CREATE TABLE IF NOT EXISTS trials(
  id INTEGER PRIMARY KEY,
  study_id INTEGER NOT NULL REFERENCES studies(id),
  configuration_id INTEGER REFERENCES configurations(id),
  %TRIAL_COLUMNS%,
  record_json TEXT);
CREATE INDEX IF NOT EXISTS trials_by_key ON trials(trial_key);
CREATE TABLE IF NOT EXISTS replans(
  trial_id INTEGER NOT NULL REFERENCES trials(id), replan_index INTEGER NOT NULL,
  step INTEGER, reason TEXT, modes_before INTEGER, candidates INTEGER, chosen INTEGER, chosen_source_label INTEGER,
  chosen_steps INTEGER, best_score REAL, targets_s REAL, candidates_s REAL, rollouts_s REAL, compute_s REAL,
  PRIMARY KEY(trial_id, replan_index));
CREATE TABLE IF NOT EXISTS mode_counts(
  trial_id INTEGER NOT NULL REFERENCES trials(id), step INTEGER NOT NULL, modes INTEGER NOT NULL,
  PRIMARY KEY(trial_id, step));
CREATE TABLE IF NOT EXISTS trial_columns(
  name TEXT PRIMARY KEY, type TEXT NOT NULL, unit TEXT NOT NULL, doc TEXT NOT NULL, deterministic INTEGER NOT NULL,
  since_version INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS pictures(
  id INTEGER PRIMARY KEY, study_id INTEGER REFERENCES studies(id), trial_key TEXT, scenario TEXT, mission TEXT,
  kidnap TEXT, planner TEXT, caption TEXT, png BLOB NOT NULL);
%TRACE_TABLES%
)sql";

// Version 5: a traced trial's phases and its whole trace (created by CreateSchema and Upgrade).
constexpr const char* kTraceTablesSql = R"sql(
CREATE TABLE IF NOT EXISTS trial_phases(
  trial_id INTEGER NOT NULL REFERENCES trials(id), phase TEXT NOT NULL, instances INTEGER NOT NULL,
  tasks INTEGER NOT NULL, work_s REAL NOT NULL, span_s REAL NOT NULL, wall_s REAL NOT NULL,
  PRIMARY KEY(trial_id, phase));
CREATE TABLE IF NOT EXISTS trial_traces(
  trial_id INTEGER PRIMARY KEY REFERENCES trials(id), events INTEGER NOT NULL, json_bytes INTEGER NOT NULL,
  json_zlib BLOB NOT NULL);
)sql";

std::vector<unsigned char> Deflate(const std::string& text) {
  uLongf size = compressBound(static_cast<uLong>(text.size()));
  std::vector<unsigned char> out(size);
  if (compress2(out.data(), &size, reinterpret_cast<const Bytef*>(text.data()), static_cast<uLong>(text.size()), 6) !=
      Z_OK)
    throw std::runtime_error("zlib: cannot compress a trace");
  out.resize(size);
  return out;
}

std::string Inflate(const std::vector<unsigned char>& data, std::size_t size, const std::string& where) {
  std::string out(size, '\0');
  uLongf got = static_cast<uLongf>(size);
  if (uncompress(reinterpret_cast<Bytef*>(out.data()), &got, data.data(), static_cast<uLong>(data.size())) != Z_OK ||
      got != size)
    throw NotAResultsDatabase(where, "damaged database: trial_traces: json_zlib: expected zlib data of " +
                                         std::to_string(size) + " bytes (json_bytes)");
  return out;
}

std::string SchemaSql() {
  std::string cols;
  for (const TrialColumn& c : TrialColumns()) cols += std::string(cols.empty() ? "" : ",\n  ") + c.name + " " + c.type;
  std::string sql = kSchemaTemplate;
  const std::string mark = "%TRIAL_COLUMNS%";
  sql.replace(sql.find(mark), mark.size(), cols);
  const std::string traces = "%TRACE_TABLES%";
  sql.replace(sql.find(traces), traces.size(), kTraceTablesSql);
  return sql;
}

// The trial_columns table: what every column of `trials` is (the report reads units and docs here).
void WriteColumnDocs(Database& db) {
  db.Exec("DELETE FROM trial_columns");
  Statement st = db.Prepare(
      "INSERT INTO trial_columns(name, type, unit, doc, deterministic, since_version) VALUES(?, ?, ?, ?, ?, ?)");
  for (const TrialColumn& c : TrialColumns()) {
    st.Bind(1, std::string(c.name)).Bind(2, std::string(c.type)).Bind(3, std::string(c.unit));
    st.Bind(4, std::string(c.doc)).Bind(5, static_cast<std::int64_t>(c.deterministic ? 1 : 0));
    st.Bind(6, static_cast<std::int64_t>(c.since));
    st.Run();
  }
}

void BindValue(Statement& st, int i, const Value& v) {
  if (std::holds_alternative<std::monostate>(v)) st.BindNull(i);
  if (const auto* x = std::get_if<std::int64_t>(&v)) st.Bind(i, *x);
  if (const auto* x = std::get_if<double>(&v)) st.Bind(i, *x);
  if (const auto* x = std::get_if<std::string>(&v)) st.Bind(i, *x);
  if (const auto* x = std::get_if<Blob>(&v)) st.BindBlob(i, *x);
}

Value ColumnValue(const Statement& st, int i) {
  switch (st.ColumnType(i)) {
    case SQLITE_INTEGER:
      return st.Int(i);
    case SQLITE_FLOAT:
      return st.Real(i);
    case SQLITE_NULL:
      return std::monostate{};
    case SQLITE_BLOB:
      return st.Blob(i);
    default:
      return st.Text(i);
  }
}

using Json = nlohmann::json;

// A trial that is stored for real replaces the `interrupted` placeholders of its key left by a
// stopped run of the same study (profile hash and commit): a study holds one row per trial.
void DeleteInterrupted(Database& db, const std::string& key, std::int64_t study_id) {
  Statement st = db.Prepare(
      "DELETE FROM trials WHERE trial_key = ? AND status = 'interrupted' AND study_id IN (SELECT s.id FROM studies s "
      "JOIN studies me ON me.id = ? WHERE s.profile_hash = me.profile_hash AND s.git_commit = me.git_commit)");
  st.Bind(1, key).Bind(2, study_id);
  st.Run();
}

}  // namespace

std::vector<std::string> TrialColumnsAddedAfter(int version) {
  std::vector<std::string> out;
  for (const TrialColumn& c : TrialColumns())
    if (c.since > version) out.emplace_back(c.name);
  return out;
}

std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

const std::set<std::string>& NonDeterministicTrialColumns() {
  static const std::set<std::string> cols = [] {
    std::set<std::string> c{"id", "study_id", "configuration_id", "record_json"};
    for (const TrialColumn& t : TrialColumns())
      if (!t.deterministic) c.insert(t.name);
    return c;
  }();
  return cols;
}

ResultsDb::ResultsDb(const std::string& path, bool create, Open mode) : db_(path, create) {
  // WAL is a property of the file, set once the file is known to be m3p's (or empty) and only where
  // m3p writes (`create`): a file that is refused is left as it was, and a database opened without
  // `create` (merge's inputs, export, the summary) is not switched.
  db_.Exec("PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=ON;");
  ApplyFaultInjection();
  std::set<std::string> tables;
  {
    Statement st = db_.Prepare("SELECT name FROM sqlite_master WHERE type='table'");
    while (st.Step()) tables.insert(st.Text(0));
  }
  if (!tables.count("meta")) {
    bool empty = false;
    {
      Statement st = db_.Prepare("SELECT count(*) FROM sqlite_master");
      empty = st.Step() && st.Int(0) == 0;
    }  // finalized: a statement still open would hold a read transaction
    if (!empty) throw NotAResultsDatabase(path, "not an m3p results database (no meta table)");
    // Nothing in it: an empty file (or an SQLite database without tables) is made a results
    // database only where m3p creates one; read as an input it is refused, never written.
    if (!create)
      throw NotAResultsDatabase(path, std::filesystem::file_size(path) == 0
                                          ? "an empty file, not an m3p results database"
                                          : "an SQLite database without tables, not an m3p results database");
    db_.Exec("PRAGMA journal_mode=WAL");
    CreateSchema();
    schema_version_ = kSchemaVersion;
    return;
  }
  {
    Statement st = db_.Prepare("SELECT value FROM meta WHERE key='schema_version'");
    const std::string text = st.Step() ? st.Text(0) : "";
    schema_version_ = 0;
    if (!text.empty() && text.size() < 4 && text.find_first_not_of("0123456789") == std::string::npos)
      schema_version_ = std::stoi(text);
  }
  if (schema_version_ < 1 || schema_version_ > kSchemaVersion)
    throw NotAResultsDatabase(path, "results schema version " + std::to_string(schema_version_) +
                                        ", this m3p reads versions 1 to " + std::to_string(kSchemaVersion));
  std::string missing;
  for (const char* t : {"studies", "configurations", "config_params", "trials", "replans", "mode_counts", "pictures"})
    if (!tables.count(t)) missing += (missing.empty() ? "" : ", ") + std::string(t);
  if (!missing.empty())
    throw NotAResultsDatabase(path, "not an m3p results database: no table(s) " + missing +
                                        " (expected the schema of profiles/STUDIES.md)");
  if (create) db_.Exec("PRAGMA journal_mode=WAL");
  if (schema_version_ < kSchemaVersion && mode == Open::kUpgrade) Upgrade();
}

void ResultsDb::CheckIntegrity() {
  Statement st = db_.Prepare("PRAGMA quick_check");
  std::string first;
  int problems = 0;
  while (st.Step()) {
    const std::string line = st.Text(0);
    if (line == "ok") continue;
    if (problems++ == 0) first = line;
  }
  if (problems == 0) return;
  const std::string what = "SQLite's quick_check: " + first.substr(0, 120) +
                           (problems > 1 ? " (and " + std::to_string(problems - 1) + " more)" : "");
  throw SqliteError(db_.path() + ": damaged database: " + what, SQLITE_CORRUPT, db_.path(), what);
}

void ResultsDb::CheckReferences() {
  Statement st = db_.Prepare("SELECT \"table\", count(*) FROM pragma_foreign_key_check GROUP BY 1 ORDER BY 1");
  std::string tables;
  std::int64_t rows = 0;
  while (st.Step()) {
    tables += (tables.empty() ? "" : ", ") + st.Text(0);
    rows += st.Int(1);
  }
  if (rows == 0) return;
  throw NotAResultsDatabase(db_.path(), "damaged database: " + std::to_string(rows) + " row(s) of " + tables +
                                            " refer to rows that are not there (a database recovered from "
                                            "damage?): `m3p merge whole.db " +
                                            db_.path() + "` copies its whole trials into a new database");
}

void ResultsDb::ApplyFaultInjection() {
  // Test-only (profiles/STUDIES.md, "Faults"): M3P_FAULT_DB_MAX_PAGES caps the file at that many
  // pages, so that SQLite answers SQLITE_FULL ("database or disk is full") exactly as on a full disk.
  const char* pages = std::getenv("M3P_FAULT_DB_MAX_PAGES");
  if (!pages || !*pages) return;
  char* end = nullptr;
  const long long n = std::strtoll(pages, &end, 10);
  if (*end != '\0' || n < 1) throw std::runtime_error("M3P_FAULT_DB_MAX_PAGES: expected a page count >= 1");
  db_.Exec("PRAGMA max_page_count = " + std::to_string(n));
}

void ResultsDb::Upgrade() {
  Transaction tx(db_);
  std::set<std::string> have;
  {
    Statement st = db_.Prepare("SELECT name FROM pragma_table_info('trials')");
    while (st.Step()) have.insert(st.Text(0));
  }
  std::vector<const TrialColumn*> added;
  for (const TrialColumn& c : TrialColumns())
    if (!have.count(c.name)) {
      db_.Exec(std::string("ALTER TABLE trials ADD COLUMN ") + c.name + " " + c.type);
      added.push_back(&c);
    }
  std::vector<std::pair<std::int64_t, Row>> updates;
  if (!added.empty()) {
    Statement st = db_.Prepare("SELECT id, mission, record_json FROM trials WHERE record_json IS NOT NULL");
    while (st.Step()) {
      Row all = RecordColumnValues(st.Text(1), Json::parse(st.Text(2)), 0), row;
      for (auto& [col, value] : all)
        for (const TrialColumn* c : added)
          if (col == c->name) row.emplace_back(col, value);
      if (!row.empty()) updates.emplace_back(st.Int(0), std::move(row));
    }
  }
  for (const auto& [id, row] : updates) {
    std::string set;
    for (const auto& [col, value] : row) set += (set.empty() ? "" : ", ") + col + " = ?";
    Statement up = db_.Prepare("UPDATE trials SET " + set + " WHERE id = ?");
    int i = 1;
    for (const auto& [col, value] : row) BindValue(up, i++, value);
    up.Bind(i, id);
    up.Run();
  }
  db_.Exec(
      "CREATE TABLE IF NOT EXISTS trial_columns(name TEXT PRIMARY KEY, type TEXT NOT NULL, unit TEXT NOT NULL, "
      "doc TEXT NOT NULL, deterministic INTEGER NOT NULL, since_version INTEGER NOT NULL)");
  WriteColumnDocs(db_);
  db_.Exec(kTraceTablesSql);
  {
    bool has_elapsed = false;
    {
      Statement st = db_.Prepare("SELECT name FROM pragma_table_info('studies')");
      while (st.Step()) has_elapsed = has_elapsed || st.Text(0) == "trials_elapsed_s";
    }
    if (!has_elapsed) db_.Exec("ALTER TABLE studies ADD COLUMN trials_elapsed_s REAL");
  }
  db_.Exec("UPDATE meta SET value = '" + std::to_string(kSchemaVersion) + "' WHERE key = 'schema_version'");
  tx.Commit();
  schema_version_ = kSchemaVersion;
}

void ResultsDb::CreateSchema() {
  Transaction tx(db_);
  db_.Exec(SchemaSql());
  WriteColumnDocs(db_);
  db_.Exec("INSERT OR REPLACE INTO meta(key, value) VALUES('schema_version', '" + std::to_string(kSchemaVersion) +
           "')");
  tx.Commit();
}

std::int64_t ResultsDb::InsertRow(const std::string& table, const Row& row) {
  std::string cols, marks;
  for (std::size_t i = 0; i < row.size(); ++i) {
    cols += (i ? ", " : "") + row[i].first;
    marks += i ? ", ?" : "?";
  }
  Statement st = db_.Prepare("INSERT INTO " + table + "(" + cols + ") VALUES(" + marks + ")");
  for (std::size_t i = 0; i < row.size(); ++i) BindValue(st, static_cast<int>(i + 1), row[i].second);
  st.Run();
  return db_.LastInsertId();
}

std::int64_t ResultsDb::BeginStudy(const StudyRunInfo& s) {
  Transaction tx(db_);
  const std::int64_t id = InsertRow("studies", {{"name", s.name},
                                                {"profile_source", s.profile_source},
                                                {"profile_text", s.profile_text},
                                                {"profile_hash", s.profile_hash},
                                                {"git_commit", s.git_commit},
                                                {"git_dirty", static_cast<std::int64_t>(s.git_dirty)},
                                                {"m3p_version", s.m3p_version},
                                                {"host", s.host},
                                                {"cpu_model", s.cpu_model},
                                                {"cores", static_cast<std::int64_t>(s.cores)},
                                                {"compiler", s.compiler},
                                                {"build_type", s.build_type},
                                                {"command", s.command},
                                                {"jobs", static_cast<std::int64_t>(s.jobs)},
                                                {"shard", s.shard},
                                                {"trials_planned", static_cast<std::int64_t>(s.trials_planned)},
                                                {"trials_run", std::int64_t{0}},
                                                {"started_at", s.started_at},
                                                {"slurm_job_id", s.slurm_job_id},
                                                {"slurm_array_job_id", s.slurm_array_job_id},
                                                {"slurm_array_task_id", s.slurm_array_task_id}});
  tx.Commit();
  return id;
}

void ResultsDb::FinishStudy(std::int64_t study_id, const std::string& finished_at, int trials_run,
                            double trials_elapsed_s) {
  Statement st = db_.Prepare("UPDATE studies SET finished_at = ?, trials_run = ?, trials_elapsed_s = ? WHERE id = ?");
  st.Bind(1, finished_at).Bind(2, trials_run).Bind(3, trials_elapsed_s).Bind(4, study_id);
  st.Run();
}

std::int64_t ResultsDb::EnsureConfiguration(const ConfigurationInfo& c) {
  {
    Statement st = db_.Prepare("SELECT id FROM configurations WHERE name = ? AND fingerprint = ?");
    st.Bind(1, c.name).Bind(2, c.fingerprint);
    if (st.Step()) return st.Int(0);
  }
  Transaction tx(db_);
  const std::int64_t id = InsertRow(
      "configurations",
      {{"name", c.name}, {"preset", c.preset}, {"fingerprint", c.fingerprint}, {"overrides", c.overrides_json}});
  Statement st = db_.Prepare("INSERT INTO config_params(configuration_id, name, value) VALUES(?, ?, ?)");
  for (const auto& [name, value] : c.params) {
    st.Bind(1, id).Bind(2, name).Bind(3, value);
    st.Run();
  }
  tx.Commit();
  return id;
}

std::set<std::string> ResultsDb::StoredTrialKeys(const std::string& profile_hash, const std::string& git_commit) {
  std::set<std::string> keys;
  Statement st = db_.Prepare(
      "SELECT t.trial_key FROM trials t JOIN studies s ON s.id = t.study_id WHERE s.profile_hash = ? AND "
      "s.git_commit = ? AND t.status != 'interrupted'");
  st.Bind(1, profile_hash).Bind(2, git_commit);
  while (st.Step()) keys.insert(st.Text(0));
  return keys;
}

void ResultsDb::InsertTrial(std::int64_t study_id, const TrialResult& t) {
  Row row = {{"study_id", study_id}, {"configuration_id", t.configuration_id}};
  Json record;
  TrialView view;
  view.trial = &t;
  view.full = t.mission == "full";
  if (!t.record_json.empty()) {
    record = Json::parse(t.record_json);
    view.record = &record;
    view.recovery = view.full ? &record.at("recovery") : &record;
  }
  for (const TrialColumn& c : TrialColumns()) {
    if (c.from_record && !view.record) continue;  // NULL: no record
    row.emplace_back(c.name, c.value(view));
  }
  if (!t.record_json.empty()) row.emplace_back("record_json", t.record_json);
  Transaction tx(db_);
  if (t.status != "interrupted") DeleteInterrupted(db_, t.key, study_id);
  const std::int64_t trial_id = InsertRow("trials", row);
  if (!record.is_null()) {
    const Json& rec = t.mission == "full" ? record.at("recovery") : record;
    Statement rp = db_.Prepare(
        "INSERT INTO replans(trial_id, replan_index, step, reason, modes_before, candidates, chosen, "
        "chosen_source_label, chosen_steps, best_score, targets_s, candidates_s, rollouts_s, compute_s) "
        "VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
    int k = 0;
    for (const Json& p : rec.value("replans", Json::array())) {
      rp.Bind(1, trial_id).Bind(2, k++);
      BindValue(rp, 3, JsonValue(p, "step"));
      BindValue(rp, 4, JsonValue(p, "reason"));
      BindValue(rp, 5, JsonValue(p, "modes_before"));
      BindValue(rp, 6, JsonValue(p, "candidates"));
      BindValue(rp, 7, JsonValue(p, "chosen"));
      BindValue(rp, 8, JsonValue(p, "chosen_source_label"));
      BindValue(rp, 9, JsonValue(p, "chosen_steps"));
      BindValue(rp, 10, JsonValue(p, "best_score"));
      BindValue(rp, 11, JsonValue(p, "targets_s"));
      BindValue(rp, 12, JsonValue(p, "candidates_s"));
      BindValue(rp, 13, JsonValue(p, "rollouts_s"));
      BindValue(rp, 14, JsonValue(p, "compute_s"));
      rp.Run();
    }
    // Mode counts as change points: (0, n_0), then every step at which the count changed.
    Statement mc = db_.Prepare("INSERT INTO mode_counts(trial_id, step, modes) VALUES(?, ?, ?)");
    std::int64_t last = -1, step = 0;
    for (const Json& m : rec.value("mode_history", Json::array())) {
      const std::int64_t n = m.get<std::int64_t>();
      if (n != last) {
        mc.Bind(1, trial_id).Bind(2, step).Bind(3, n);
        mc.Run();
        last = n;
      }
      ++step;
    }
  }
  if (!t.phases.empty()) {
    Statement ph = db_.Prepare(
        "INSERT INTO trial_phases(trial_id, phase, instances, tasks, work_s, span_s, wall_s) VALUES(?, ?, ?, ?, ?, ?, ?)");
    for (const TrialPhase& p : t.phases) {
      ph.Bind(1, trial_id).Bind(2, p.name).Bind(3, static_cast<std::int64_t>(p.instances));
      ph.Bind(4, static_cast<std::int64_t>(p.tasks)).Bind(5, p.work_s).Bind(6, p.span_s).Bind(7, p.wall_s);
      ph.Run();
    }
  }
  if (!t.trace_json.empty()) {
    Statement tr = db_.Prepare("INSERT INTO trial_traces(trial_id, events, json_bytes, json_zlib) VALUES(?, ?, ?, ?)");
    tr.Bind(1, trial_id).Bind(2, static_cast<std::int64_t>(t.trace_events));
    tr.Bind(3, static_cast<std::int64_t>(t.trace_json.size())).BindBlob(4, Deflate(t.trace_json));
    tr.Run();
  }
  tx.Commit();
}

std::vector<std::tuple<std::string, std::int64_t, std::string>> ResultsDb::Traces() {
  std::vector<std::tuple<std::string, std::int64_t, std::string>> out;
  if (schema_version_ < 5) return out;
  Statement st = db_.Prepare(
      "SELECT t.trial_key, t.id, r.json_bytes, r.json_zlib FROM trial_traces r JOIN trials t ON t.id = r.trial_id "
      "ORDER BY t.trial_index, t.id");
  while (st.Step()) {
    const std::int64_t bytes = st.Int(2);
    if (bytes < 0 || bytes > (std::int64_t{1} << 34))
      throw NotAResultsDatabase(db_.path(), "damaged database: trial_traces: json_bytes: expected a size, got " +
                                                std::to_string(bytes));
    out.emplace_back(st.Text(0), st.Int(1), Inflate(st.Blob(3), static_cast<std::size_t>(bytes), db_.path()));
  }
  return out;
}

void ResultsDb::InsertPicture(std::int64_t study_id, const std::string& trial_key, const std::string& scenario,
                              const std::string& mission, const std::string& kidnap, const std::string& planner,
                              const std::string& caption, const std::vector<unsigned char>& png) {
  Statement st = db_.Prepare(
      "INSERT INTO pictures(study_id, trial_key, scenario, mission, kidnap, planner, caption, png) "
      "VALUES(?, ?, ?, ?, ?, ?, ?, ?)");
  st.Bind(1, study_id).Bind(2, trial_key).Bind(3, scenario).Bind(4, mission).Bind(5, kidnap).Bind(6, planner);
  st.Bind(7, caption).BindBlob(8, png);
  st.Run();
}

int ResultsDb::CountTrials() {
  Statement st = db_.Prepare("SELECT count(*) FROM trials");
  return st.Step() ? static_cast<int>(st.Int(0)) : 0;
}

namespace {

// Reads every row of `sql` (on `db`) as Rows.
std::vector<Row> ReadRows(Database& db, const std::string& sql, std::int64_t bind = -1) {
  Statement st = db.Prepare(sql);
  if (bind >= 0) st.Bind(1, bind);
  std::vector<Row> rows;
  while (st.Step()) {
    Row r;
    for (int i = 0; i < st.Columns(); ++i) r.emplace_back(st.ColumnName(i), ColumnValue(st, i));
    rows.push_back(std::move(r));
  }
  return rows;
}

Value Take(Row* r, const std::string& col) {
  for (auto it = r->begin(); it != r->end(); ++it)
    if (it->first == col) {
      Value v = it->second;
      r->erase(it);
      return v;
    }
  return std::monostate{};
}

void Put(Row* r, const std::string& col, Value v) {
  for (auto& [k, x] : *r)
    if (k == col) {
      x = std::move(v);
      return;
    }
  r->emplace_back(col, std::move(v));
}

std::int64_t AsInt(const Value& v) { return std::holds_alternative<std::int64_t>(v) ? std::get<std::int64_t>(v) : 0; }
std::string AsText(const Value& v) {
  return std::holds_alternative<std::string>(v) ? std::get<std::string>(v) : std::string();
}

}  // namespace

void ResultsDb::Merge(const std::string& out_path, const std::vector<std::string>& inputs) {
  for (const std::string& in_path : inputs) {
    if (std::filesystem::exists(out_path) && std::filesystem::equivalent(in_path, out_path))
      throw NotAResultsDatabase(in_path, "cannot merge a database into itself");
    ResultsDb in(in_path, false, Open::kAsIs);
    in.CheckIntegrity();
  }
  ResultsDb out(out_path, true);
  // Trials already in the output, by (key, profile hash, commit).
  std::set<std::string> have;
  {
    Statement st = out.db_.Prepare(
        "SELECT t.trial_key, s.profile_hash, s.git_commit FROM trials t JOIN studies s ON s.id = t.study_id WHERE "
        "t.status != 'interrupted'");
    while (st.Step()) have.insert(st.Text(0) + "\n" + st.Text(1) + "\n" + st.Text(2));
  }
  for (const std::string& in_path : inputs) {
    ResultsDb in(in_path, false, Open::kAsIs);  // an input is read, never upgraded
    Transaction tx(out.db_);
    std::map<std::int64_t, std::int64_t> study_id, config_id, trial_id;
    std::map<std::int64_t, std::string> study_identity;
    for (Row r : ReadRows(in.db_, "SELECT * FROM studies ORDER BY id")) {
      const std::int64_t old = AsInt(Take(&r, "id"));
      std::string hash, commit;
      for (const auto& [k, v] : r) {
        if (k == "profile_hash") hash = AsText(v);
        if (k == "git_commit") commit = AsText(v);
      }
      study_identity[old] = hash + "\n" + commit;
      study_id[old] = out.InsertRow("studies", r);
    }
    for (Row r : ReadRows(in.db_, "SELECT * FROM configurations ORDER BY id")) {
      const std::int64_t old = AsInt(Take(&r, "id"));
      ConfigurationInfo c;
      c.name = AsText(Take(&r, "name"));
      c.preset = AsText(Take(&r, "preset"));
      c.fingerprint = AsText(Take(&r, "fingerprint"));
      c.overrides_json = AsText(Take(&r, "overrides"));
      for (Row p :
           ReadRows(in.db_, "SELECT name, value FROM config_params WHERE configuration_id = ? ORDER BY rowid", old))
        c.params.emplace_back(AsText(p[0].second), AsText(p[1].second));
      Statement st = out.db_.Prepare("SELECT id FROM configurations WHERE name = ? AND fingerprint = ?");
      st.Bind(1, c.name).Bind(2, c.fingerprint);
      if (st.Step()) {
        config_id[old] = st.Int(0);
        continue;
      }
      config_id[old] = out.InsertRow(
          "configurations",
          {{"name", c.name}, {"preset", c.preset}, {"fingerprint", c.fingerprint}, {"overrides", c.overrides_json}});
      Statement ps = out.db_.Prepare("INSERT INTO config_params(configuration_id, name, value) VALUES(?, ?, ?)");
      for (const auto& [name, value] : c.params) {
        ps.Bind(1, config_id[old]).Bind(2, name).Bind(3, value);
        ps.Run();
      }
    }
    for (Row r : ReadRows(in.db_, "SELECT * FROM trials ORDER BY id")) {
      const std::int64_t old = AsInt(Take(&r, "id"));
      const std::int64_t old_study = AsInt(Take(&r, "study_id"));
      std::string key, status;
      for (const auto& [k, v] : r) {
        if (k == "trial_key") key = AsText(v);
        if (k == "status") status = AsText(v);
      }
      if (status == "interrupted") continue;  // a placeholder: the trial did not run to its end
      // A row whose study or configuration is not there (a database recovered from damage) is left
      // out: only whole trials are merged.
      const auto new_study = study_id.find(old_study);
      if (new_study == study_id.end()) continue;
      const Value cfg = Take(&r, "configuration_id");
      if (std::holds_alternative<std::int64_t>(cfg) && !config_id.count(AsInt(cfg))) continue;
      const std::string ident = key + "\n" + study_identity[old_study];
      if (!have.insert(ident).second) continue;  // already merged (a re-run shard)
      Put(&r, "study_id", new_study->second);
      DeleteInterrupted(out.db_, key, new_study->second);
      if (std::holds_alternative<std::int64_t>(cfg)) Put(&r, "configuration_id", config_id.at(AsInt(cfg)));
      if (in.schema_version_ < kSchemaVersion) {  // the columns added since, from the record
        std::string mission, record;
        for (const auto& [k, v] : r) {
          if (k == "mission") mission = AsText(v);
          if (k == "record_json") record = AsText(v);
        }
        if (!record.empty())
          for (auto& [k, v] : RecordColumnValues(mission, Json::parse(record), in.schema_version_)) Put(&r, k, std::move(v));
      }
      trial_id[old] = out.InsertRow("trials", r);
    }
    std::vector<std::string> per_trial = {"replans", "mode_counts"};
    if (in.schema_version_ >= 5) per_trial.insert(per_trial.end(), {"trial_phases", "trial_traces"});
    for (const std::string& table : per_trial) {
      for (Row r : ReadRows(in.db_, std::string("SELECT * FROM ") + table + " ORDER BY rowid")) {
        const auto it = trial_id.find(AsInt(Take(&r, "trial_id")));
        if (it == trial_id.end()) continue;
        Put(&r, "trial_id", it->second);
        out.InsertRow(table, r);
      }
    }
    for (Row r : ReadRows(in.db_, "SELECT * FROM pictures ORDER BY id")) {
      Take(&r, "id");
      const Value s = Take(&r, "study_id");
      if (std::holds_alternative<std::int64_t>(s)) {
        const auto it = study_id.find(AsInt(s));
        if (it == study_id.end()) continue;
        Put(&r, "study_id", it->second);
      }
      out.InsertRow("pictures", r);
    }
    tx.Commit();
  }
}

}  // namespace m3p::store
