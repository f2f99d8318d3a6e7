#include "store/results_db.hpp"

#include <ctime>
#include <filesystem>
#include <nlohmann/json.hpp>

namespace m3p::store {

namespace {

// Columns of `trials` added by schema version 2 (issue 7: the belief's own update cost, the particle
// belief's counts, and the shadow particle filter). A version-1 database gets them with ALTER TABLE
// and has them filled from each trial's record_json (Upgrade); merge fills them the same way for
// rows read from a version-1 input. Every one is a function of the record alone.
struct AddedColumn {
  const char* name;
  const char* type;
};
constexpr AddedColumn kColumnsAddedInV2[] = {
    {"belief", "TEXT"},                       // "gmm" or "particles"
    {"belief_update_s", "REAL"},              // the belief's motion + measurement updates (executed steps)
    {"belief_update_per_step_s", "REAL"},     // ... per executed step
    {"particles_mean", "REAL"},               // belief = particles: the count after each step (index 0: after
                                              // Algorithm 1's updates; the initial count is initial_samples): mean
    {"particles_max", "INTEGER"},             // ... most
    {"particles_final", "INTEGER"},           // ... after the last update
    {"shadow_pf", "INTEGER"},                 // 1: the shadow particle filter ran beside the belief
    {"shadow_initial_particles", "INTEGER"},  // its global initialisation's count
    {"shadow_localized", "INTEGER"},          // it converged at some step of the episode
    {"shadow_localized_step", "INTEGER"},     // executed steps when it first converged (NULL: never)
    {"shadow_correct", "INTEGER"},            // its first convergence was at the true pose
    {"shadow_wrong", "INTEGER"},              // its first convergence was far from the true pose
    {"shadow_converged_at_end", "INTEGER"},   // converged after the episode's last step ...
    {"shadow_correct_at_end", "INTEGER"},     // ... and at the true pose then
    {"shadow_final_error_m", "REAL"},         // its heaviest cluster's mean at the end vs the truth
    {"shadow_final_error_rad", "REAL"},
    {"shadow_clusters_at_end", "INTEGER"},
    {"shadow_updates", "INTEGER"},         // measurement updates (Algorithm 1's + executed steps)
    {"shadow_initial_compute_s", "REAL"},  // initialisation + the updates while standing
    {"shadow_step_compute_s", "REAL"},     // motion + measurement updates of the executed steps
    {"shadow_step_compute_per_step_s", "REAL"},
    {"shadow_particles_mean", "REAL"},  // particle count over the updates: mean, most, last
    {"shadow_particles_max", "INTEGER"},
    {"shadow_particles_final", "INTEGER"},
};

const char* kSchemaTemplate = R"sql(
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS studies(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL, profile_source TEXT, profile_text TEXT NOT NULL, profile_hash TEXT NOT NULL,
  git_commit TEXT NOT NULL, git_dirty INTEGER NOT NULL, m3p_version TEXT,
  host TEXT, cpu_model TEXT, cores INTEGER, compiler TEXT, build_type TEXT,
  command TEXT, jobs INTEGER, shard TEXT, trials_planned INTEGER, trials_run INTEGER,
  started_at TEXT NOT NULL, finished_at TEXT,
  slurm_job_id TEXT, slurm_array_job_id TEXT, slurm_array_task_id TEXT);
CREATE TABLE IF NOT EXISTS configurations(
  id INTEGER PRIMARY KEY, name TEXT NOT NULL, preset TEXT NOT NULL, fingerprint TEXT NOT NULL,
  overrides TEXT NOT NULL, UNIQUE(name, fingerprint));
CREATE TABLE IF NOT EXISTS config_params(
  configuration_id INTEGER NOT NULL REFERENCES configurations(id), name TEXT NOT NULL, value TEXT NOT NULL,
  PRIMARY KEY(configuration_id, name));
CREATE TABLE IF NOT EXISTS trials(
  id INTEGER PRIMARY KEY,
  study_id INTEGER NOT NULL REFERENCES studies(id),
  trial_key TEXT NOT NULL, trial_index INTEGER NOT NULL,
  scenario TEXT NOT NULL, mission TEXT NOT NULL, kidnap TEXT NOT NULL,
  kidnap_x REAL, kidnap_y REAL, kidnap_theta REAL,
  planner TEXT NOT NULL, configuration_id INTEGER REFERENCES configurations(id),
  seed INTEGER NOT NULL, threads INTEGER NOT NULL,
  status TEXT NOT NULL, error TEXT,
  success INTEGER, localized INTEGER, correct INTEGER, wrong_localization INTEGER, collided INTEGER,
  termination TEXT, recovery_termination TEXT,
  steps INTEGER, recovery_steps INTEGER, distance_m REAL, recovery_distance_m REAL,
  replans INTEGER, initial_samples INTEGER, prefilter_survivors INTEGER, initial_modes INTEGER, max_modes INTEGER,
  final_modes INTEGER, final_error_m REAL, final_error_rad REAL,
  belief_generation_s REAL, targets_s REAL, candidates_s REAL, rollouts_s REAL, replan_compute_s REAL,
  planning_compute_s REAL, episode_wall_s REAL,
  reached_goal INTEGER, goal_error_m REAL, kidnapped_at_step INTEGER, lost_detected_at_step INTEGER,
  detection_delay_steps INTEGER, roadmap_nodes INTEGER, roadmap_edges INTEGER, roadmap_build_s REAL,
  policy_solve_s REAL, rejoin_s REAL,
  refinements INTEGER, refinements_rejected INTEGER, tracking_fallbacks INTEGER, refine_s REAL,
  %V2_COLUMNS%,
  wall_s REAL, peak_rss_kb INTEGER, cpu_user_s REAL, cpu_sys_s REAL,
  host TEXT, jobs INTEGER, concurrent_max INTEGER, started_at TEXT, finished_at TEXT,
  slurm_job_id TEXT, slurm_array_task_id TEXT,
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
CREATE TABLE IF NOT EXISTS pictures(
  id INTEGER PRIMARY KEY, study_id INTEGER REFERENCES studies(id), trial_key TEXT, scenario TEXT, mission TEXT,
  kidnap TEXT, planner TEXT, caption TEXT, png BLOB NOT NULL);
)sql";

std::string SchemaSql() {
  std::string cols;
  for (const AddedColumn& c : kColumnsAddedInV2) cols += std::string(cols.empty() ? "" : ", ") + c.name + " " + c.type;
  std::string sql = kSchemaTemplate;
  const std::string mark = "%V2_COLUMNS%";
  sql.replace(sql.find(mark), mark.size(), cols);
  return sql;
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

Value J(const Json& j, const char* key) {
  if (!j.contains(key) || j[key].is_null()) return std::monostate{};
  const Json& v = j[key];
  if (v.is_boolean()) return static_cast<std::int64_t>(v.get<bool>() ? 1 : 0);
  if (v.is_number_integer() || v.is_number_unsigned()) return v.get<std::int64_t>();
  if (v.is_number()) return v.get<double>();
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

bool Truthy(const Json& j, const char* key) { return j.contains(key) && j[key].is_boolean() && j[key].get<bool>(); }

// Mean, most and last of a count series (none when empty).
void AddCountSummary(const Json& series, const std::string& prefix, Row* row) {
  if (!series.is_array() || series.empty()) return;
  double sum = 0;
  std::int64_t mx = 0;
  for (const Json& n : series) {
    sum += n.get<double>();
    mx = std::max<std::int64_t>(mx, n.get<std::int64_t>());
  }
  row->emplace_back(prefix + "mean", sum / static_cast<double>(series.size()));
  row->emplace_back(prefix + "max", mx);
  row->emplace_back(prefix + "final", series.back().get<std::int64_t>());
}

// The columns of schema version 2 (kColumnsAddedInV2) from the recovery's record `rec`.
void AddV2RecordColumns(const Json& rec, Row* row) {
  row->emplace_back("belief", rec.contains("belief") ? J(rec, "belief") : Value{std::string("gmm")});
  row->emplace_back("belief_update_s", J(rec, "belief_update_s"));
  row->emplace_back("belief_update_per_step_s", J(rec, "belief_update_per_step_s"));
  if (rec.contains("particle_history")) AddCountSummary(rec["particle_history"], "particles_", row);
  const bool shadow = rec.contains("shadow_pf") && rec["shadow_pf"].is_object();
  row->emplace_back("shadow_pf", static_cast<std::int64_t>(shadow));
  if (!shadow) return;
  const Json& s = rec["shadow_pf"];
  const bool localized = Truthy(s, "localized");
  row->emplace_back("shadow_initial_particles", J(s, "initial_particles"));
  row->emplace_back("shadow_localized", static_cast<std::int64_t>(localized));
  row->emplace_back("shadow_localized_step", localized ? J(s, "localized_step") : Value{});
  row->emplace_back("shadow_correct", static_cast<std::int64_t>(localized && Truthy(s, "correct")));
  row->emplace_back("shadow_wrong", static_cast<std::int64_t>(localized && !Truthy(s, "correct")));
  row->emplace_back("shadow_converged_at_end", J(s, "converged_at_end"));
  row->emplace_back("shadow_correct_at_end", J(s, "correct_at_end"));
  row->emplace_back("shadow_final_error_m", J(s, "final_error_m"));
  row->emplace_back("shadow_final_error_rad", J(s, "final_error_rad"));
  row->emplace_back("shadow_clusters_at_end", J(s, "clusters_at_end"));
  row->emplace_back("shadow_updates", J(s, "updates"));
  row->emplace_back("shadow_initial_compute_s", J(s, "initial_compute_s"));
  row->emplace_back("shadow_step_compute_s", J(s, "step_compute_s"));
  row->emplace_back("shadow_step_compute_per_step_s", J(s, "step_compute_per_step_s"));
  AddCountSummary(s.value("particle_history", Json::array()), "shadow_particles_", row);
}

const Json& RecoveryOf(const std::string& mission, const Json& r) { return mission == "full" ? r.at("recovery") : r; }

// The typed columns of one trial from its episode record (keys in README.md, "JSON output").
void AddRecordColumns(const std::string& mission, const Json& r, Row* row) {
  const bool full = mission == "full";
  const Json& rec = full ? r.at("recovery") : r;
  const bool localized = Truthy(rec, "localized");
  const bool correct = Truthy(rec, "correct");
  const bool collided = Truthy(r, "collided");
  const bool success = full ? Truthy(r, "reached_goal") && correct && !collided : correct;
  row->emplace_back("success", static_cast<std::int64_t>(success));
  row->emplace_back("localized", static_cast<std::int64_t>(localized));
  row->emplace_back("correct", static_cast<std::int64_t>(correct));
  const bool wrong = rec.contains("wrong_localization") ? Truthy(rec, "wrong_localization") : localized && !correct;
  row->emplace_back("wrong_localization", static_cast<std::int64_t>(wrong));
  row->emplace_back("collided", static_cast<std::int64_t>(collided));
  row->emplace_back("termination", J(r, "termination"));
  row->emplace_back("recovery_termination", J(rec, "termination"));
  row->emplace_back("steps", J(r, "steps"));
  row->emplace_back("recovery_steps", J(rec, "steps"));
  row->emplace_back("distance_m", J(r, "distance_m"));
  row->emplace_back("recovery_distance_m", J(rec, "distance_m"));
  const Json& replans = rec.contains("replans") ? rec["replans"] : Json::array();
  row->emplace_back("replans", static_cast<std::int64_t>(replans.size()));
  if (rec.contains("initial_belief")) {
    const Json& ib = rec["initial_belief"];
    row->emplace_back("initial_samples", J(ib, "samples"));
    row->emplace_back("prefilter_survivors", J(ib, "prefilter_survivors"));
    row->emplace_back("initial_modes", J(ib, "modes"));
  }
  if (rec.contains("mode_history") && !rec["mode_history"].empty()) {
    std::int64_t mx = 0;
    for (const Json& m : rec["mode_history"]) mx = std::max<std::int64_t>(mx, m.get<std::int64_t>());
    row->emplace_back("max_modes", mx);
    row->emplace_back("final_modes", rec["mode_history"].back().get<std::int64_t>());
  }
  row->emplace_back("final_error_m", J(rec, "final_error_m"));
  row->emplace_back("final_error_rad", J(rec, "final_error_rad"));
  double targets = 0, candidates = 0, rollouts = 0, compute = 0;
  for (const Json& p : replans) {
    targets += p.value("targets_s", 0.0);
    candidates += p.value("candidates_s", 0.0);
    rollouts += p.value("rollouts_s", 0.0);
    compute += p.value("compute_s", 0.0);
  }
  row->emplace_back("belief_generation_s", J(rec, "belief_generation_s"));
  row->emplace_back("targets_s", targets);
  row->emplace_back("candidates_s", candidates);
  row->emplace_back("rollouts_s", rollouts);
  row->emplace_back("replan_compute_s", compute);
  row->emplace_back("planning_compute_s", J(rec, "planning_compute_s"));
  row->emplace_back("episode_wall_s", J(r, "wall_s"));
  row->emplace_back("refinements", J(rec, "refinements"));
  row->emplace_back("refinements_rejected", J(rec, "refinements_rejected"));
  row->emplace_back("tracking_fallbacks", J(rec, "tracking_fallbacks"));
  row->emplace_back("refine_s", J(rec, "refine_s"));
  AddV2RecordColumns(rec, row);
  if (full) {
    row->emplace_back("reached_goal", J(r, "reached_goal"));
    row->emplace_back("goal_error_m", J(r, "goal_error_m"));
    row->emplace_back("kidnapped_at_step", J(r, "kidnapped_at_step"));
    row->emplace_back("lost_detected_at_step", J(r, "lost_detected_at_step"));
    row->emplace_back("detection_delay_steps", J(r, "detection_delay_steps"));
    if (r.contains("roadmap")) {
      row->emplace_back("roadmap_nodes", J(r["roadmap"], "nodes"));
      row->emplace_back("roadmap_edges", J(r["roadmap"], "edges"));
    }
    row->emplace_back("roadmap_build_s", J(r, "roadmap_build_s"));
    row->emplace_back("policy_solve_s", J(r, "policy_solve_s"));
    row->emplace_back("rejoin_s", J(r, "rejoin_s"));
  }
}

}  // namespace

std::vector<std::string> TrialColumnsAddedInVersion2() {
  std::vector<std::string> out;
  for (const AddedColumn& c : kColumnsAddedInV2) out.emplace_back(c.name);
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
  static const std::set<std::string> cols = {"id",
                                             "study_id",
                                             "configuration_id",
                                             "belief_generation_s",
                                             "targets_s",
                                             "candidates_s",
                                             "rollouts_s",
                                             "replan_compute_s",
                                             "planning_compute_s",
                                             "episode_wall_s",
                                             "roadmap_build_s",
                                             "policy_solve_s",
                                             "rejoin_s",
                                             "belief_update_s",
                                             "belief_update_per_step_s",
                                             "shadow_initial_compute_s",
                                             "shadow_step_compute_s",
                                             "shadow_step_compute_per_step_s",
                                             "wall_s",
                                             "peak_rss_kb",
                                             "cpu_user_s",
                                             "cpu_sys_s",
                                             "host",
                                             "jobs",
                                             "concurrent_max",
                                             "started_at",
                                             "finished_at",
                                             "slurm_job_id",
                                             "slurm_array_task_id",
                                             "record_json"};
  return cols;
}

ResultsDb::ResultsDb(const std::string& path, bool create, Open mode) : db_(path, create) {
  db_.Exec("PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=ON;");
  bool has_meta = false;
  {
    Statement st = db_.Prepare("SELECT count(*) FROM sqlite_master WHERE type='table' AND name='meta'");
    if (st.Step()) has_meta = st.Int(0) > 0;
  }
  if (!has_meta) {
    Statement st = db_.Prepare("SELECT count(*) FROM sqlite_master");
    const bool empty = st.Step() && st.Int(0) == 0;
    if (!empty) throw SqliteError(path + ": not an m3p results database (no meta table)");
    CreateSchema();
    schema_version_ = kSchemaVersion;
    return;
  }
  {
    Statement st = db_.Prepare("SELECT value FROM meta WHERE key='schema_version'");
    schema_version_ = st.Step() ? std::stoi(st.Text(0)) : 0;
  }
  if (schema_version_ < 1 || schema_version_ > kSchemaVersion)
    throw SqliteError(path + ": results schema version " + std::to_string(schema_version_) +
                      ", this m3p reads versions 1 to " + std::to_string(kSchemaVersion));
  if (schema_version_ < kSchemaVersion && mode == Open::kUpgrade) Upgrade();
}

void ResultsDb::Upgrade() {
  Transaction tx(db_);
  for (const AddedColumn& c : kColumnsAddedInV2)
    db_.Exec(std::string("ALTER TABLE trials ADD COLUMN ") + c.name + " " + c.type);
  std::vector<std::pair<std::int64_t, Row>> updates;
  {
    Statement st = db_.Prepare("SELECT id, mission, record_json FROM trials WHERE record_json IS NOT NULL");
    while (st.Step()) {
      Row row;
      AddV2RecordColumns(RecoveryOf(st.Text(1), Json::parse(st.Text(2))), &row);
      updates.emplace_back(st.Int(0), std::move(row));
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
  db_.Exec("UPDATE meta SET value = '" + std::to_string(kSchemaVersion) + "' WHERE key = 'schema_version'");
  tx.Commit();
  schema_version_ = kSchemaVersion;
}

void ResultsDb::CreateSchema() {
  Transaction tx(db_);
  db_.Exec(SchemaSql());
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

void ResultsDb::FinishStudy(std::int64_t study_id, const std::string& finished_at, int trials_run) {
  Statement st = db_.Prepare("UPDATE studies SET finished_at = ?, trials_run = ? WHERE id = ?");
  st.Bind(1, finished_at).Bind(2, trials_run).Bind(3, study_id);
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
      "s.git_commit = ?");
  st.Bind(1, profile_hash).Bind(2, git_commit);
  while (st.Step()) keys.insert(st.Text(0));
  return keys;
}

void ResultsDb::InsertTrial(std::int64_t study_id, const TrialResult& t) {
  Row row = {{"study_id", study_id},
             {"trial_key", t.key},
             {"trial_index", static_cast<std::int64_t>(t.trial_index)},
             {"scenario", t.scenario},
             {"mission", t.mission},
             {"kidnap", t.kidnap},
             {"kidnap_x", t.kidnap_x},
             {"kidnap_y", t.kidnap_y},
             {"kidnap_theta", t.kidnap_theta},
             {"planner", t.planner},
             {"configuration_id", t.configuration_id},
             {"seed", static_cast<std::int64_t>(t.seed)},
             {"threads", static_cast<std::int64_t>(t.threads)},
             {"status", t.status},
             {"error", t.error.empty() ? Value{} : Value{t.error}},
             {"wall_s", t.wall_s},
             {"peak_rss_kb", t.peak_rss_kb},
             {"cpu_user_s", t.cpu_user_s},
             {"cpu_sys_s", t.cpu_sys_s},
             {"host", t.host},
             {"jobs", static_cast<std::int64_t>(t.jobs)},
             {"concurrent_max", static_cast<std::int64_t>(t.concurrent_max)},
             {"started_at", t.started_at},
             {"finished_at", t.finished_at},
             {"slurm_job_id", t.slurm_job_id.empty() ? Value{} : Value{t.slurm_job_id}},
             {"slurm_array_task_id", t.slurm_array_task_id.empty() ? Value{} : Value{t.slurm_array_task_id}}};
  Json record;
  if (!t.record_json.empty()) {
    record = Json::parse(t.record_json);
    AddRecordColumns(t.mission, record, &row);
    row.emplace_back("record_json", t.record_json);
  }
  Transaction tx(db_);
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
      BindValue(rp, 3, J(p, "step"));
      BindValue(rp, 4, J(p, "reason"));
      BindValue(rp, 5, J(p, "modes_before"));
      BindValue(rp, 6, J(p, "candidates"));
      BindValue(rp, 7, J(p, "chosen"));
      BindValue(rp, 8, J(p, "chosen_source_label"));
      BindValue(rp, 9, J(p, "chosen_steps"));
      BindValue(rp, 10, J(p, "best_score"));
      BindValue(rp, 11, J(p, "targets_s"));
      BindValue(rp, 12, J(p, "candidates_s"));
      BindValue(rp, 13, J(p, "rollouts_s"));
      BindValue(rp, 14, J(p, "compute_s"));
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
  tx.Commit();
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
  ResultsDb out(out_path, true);
  // Trials already in the output, by (key, profile hash, commit).
  std::set<std::string> have;
  {
    Statement st = out.db_.Prepare(
        "SELECT t.trial_key, s.profile_hash, s.git_commit FROM trials t JOIN studies s ON s.id = t.study_id");
    while (st.Step()) have.insert(st.Text(0) + "\n" + st.Text(1) + "\n" + st.Text(2));
  }
  for (const std::string& in_path : inputs) {
    if (std::filesystem::equivalent(in_path, out_path))
      throw SqliteError(in_path + ": cannot merge a database into itself");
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
      std::string key;
      for (const auto& [k, v] : r)
        if (k == "trial_key") key = AsText(v);
      const std::string ident = key + "\n" + study_identity[old_study];
      if (!have.insert(ident).second) continue;  // already merged (a re-run shard)
      Put(&r, "study_id", study_id.at(old_study));
      const Value cfg = Take(&r, "configuration_id");
      if (std::holds_alternative<std::int64_t>(cfg)) Put(&r, "configuration_id", config_id.at(AsInt(cfg)));
      if (in.schema_version_ < 2) {  // the columns of version 2, from the record
        std::string mission, record;
        for (const auto& [k, v] : r) {
          if (k == "mission") mission = AsText(v);
          if (k == "record_json") record = AsText(v);
        }
        if (!record.empty()) {
          Row added;
          AddV2RecordColumns(RecoveryOf(mission, Json::parse(record)), &added);
          for (auto& [k, v] : added) Put(&r, k, std::move(v));
        }
      }
      trial_id[old] = out.InsertRow("trials", r);
    }
    for (const char* table : {"replans", "mode_counts"}) {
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
      if (std::holds_alternative<std::int64_t>(s)) Put(&r, "study_id", study_id.at(AsInt(s)));
      out.InsertRow("pictures", r);
    }
    tx.Commit();
  }
}

}  // namespace m3p::store
