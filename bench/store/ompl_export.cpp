#include "store/ompl_export.hpp"

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "m3p/common/error.hpp"
#include "store/results_db.hpp"

namespace m3p::store {

namespace {

// A value as OMPL's importer reads it: empty, nan and inf become NULL; no "; " inside.
std::string Cell(const Statement& st, int i) {
  if (st.IsNull(i)) return "";
  if (st.ColumnType(i) == SQLITE_FLOAT) {
    const double v = st.Real(i);
    if (!std::isfinite(v)) return "";
    std::ostringstream os;
    os.precision(17);
    os << v;
    return os.str();
  }
  std::string s = st.Text(i);
  for (char& c : s)
    if (c == ';' || c == '\n') c = ',';
  return s;
}

}  // namespace

std::vector<std::string> ExportOmplLog(const std::string& db_path, const std::string& log_path) {
  ResultsDb db(db_path, false, ResultsDb::Open::kAsIs);  // read only: an older database stays as it is
  db.CheckIntegrity();  // a damaged database is refused before any log is written
  // The machine and the first study's profile, for the header blocks.
  std::string host, cpu, profile, started, version;
  {
    Statement st = db.db().Prepare(
        "SELECT host, cpu_model, cores, profile_text, started_at, m3p_version, git_commit FROM studies ORDER BY id "
        "LIMIT 1");
    if (!st.Step()) throw InputError(db_path, "", "holds no study: nothing to export");
    host = st.Text(0);
    cpu = st.Text(1) + " (" + std::to_string(st.Int(2)) + " cores)";
    profile = st.Text(3);
    started = st.Text(4);
    version = st.Text(5) + "-" + st.Text(6).substr(0, 12);
  }
  struct Run {
    std::vector<std::string> cells;
    std::int64_t trial_id = 0;
  };
  using Experiment = std::map<std::string, std::vector<Run>>;  // planner -> runs
  std::vector<std::string> order;
  std::map<std::string, Experiment> experiments;
  std::map<std::string, std::vector<std::string>> props;
  std::map<std::string, double> total_time;
  const char* kRunColumns =
      "planning_compute_s, success, peak_rss_kb / 1024.0, seed, steps, recovery_steps, distance_m, replans, "
      "initial_modes, localized, wrong_localization, collided, status, termination, belief_generation_s, targets_s, "
      "candidates_s, rollouts_s, wall_s";
  Statement st = db.db().Prepare(std::string("SELECT scenario, mission, kidnap, threads, planner, id, ") + kRunColumns +
                                 " FROM trials ORDER BY scenario, mission, kidnap, threads, planner, seed, id");
  while (st.Step()) {
    const std::string exp = st.Text(0) + "-" + st.Text(1) + "-" + st.Text(2) + "-t" + std::to_string(st.Int(3));
    if (!experiments.count(exp)) {
      order.push_back(exp);
      props[exp] = {st.Text(0), st.Text(1), st.Text(2), std::to_string(st.Int(3))};
    }
    Run r;
    r.trial_id = st.Int(5);
    for (int i = 6; i < st.Columns(); ++i) r.cells.push_back(Cell(st, i));
    total_time[exp] += st.IsNull(st.Columns() - 1) ? 0.0 : st.Real(st.Columns() - 1);
    experiments[exp][st.Text(4)].push_back(std::move(r));
  }

  Statement modes = db.db().Prepare("SELECT step, modes FROM mode_counts WHERE trial_id = ? ORDER BY step");
  std::vector<std::string> files;
  for (const std::string& exp : order) {
    std::string path = log_path;
    if (order.size() > 1) {
      std::string tag = exp;
      for (char& c : tag)
        if (c == '/' || c == '\\' || c == ' ') c = '_';
      const std::size_t dot = log_path.rfind('.');
      const std::size_t slash = log_path.rfind('/');
      const bool has_ext = dot != std::string::npos && (slash == std::string::npos || dot > slash);
      path = has_ext ? log_path.substr(0, dot) + "." + tag + log_path.substr(dot) : log_path + "." + tag + ".log";
    }
    std::ofstream out(path);
    if (!out) throw std::runtime_error(path + ": cannot write");
    const std::vector<std::string>& p = props[exp];
    std::size_t runs_per_planner = 0;
    for (const auto& [planner, runs] : experiments[exp]) runs_per_planner = std::max(runs_per_planner, runs.size());
    out << "m3p version " << version << "\n";
    out << "Experiment " << exp << "\n";
    out << "4 experiment properties\n";
    out << "scenario VARCHAR(128) = " << p[0] << "\n";
    out << "mission VARCHAR(16) = " << p[1] << "\n";
    out << "kidnap VARCHAR(128) = " << p[2] << "\n";
    out << "threads INTEGER = " << p[3] << "\n";
    out << "Running on " << (host.empty() ? "unknown" : host) << "\n";
    out << "Starting at " << started << "\n";
    out << "<<<|\n" << profile << (profile.empty() || profile.back() == '\n' ? "" : "\n") << "|>>>\n";
    out << "<<<|\n" << cpu << "\n|>>>\n";
    out << "0 is the random seed\n";
    out << "0 seconds per run\n";
    out << "0 MB per run\n";
    out << runs_per_planner << " runs per planner\n";
    out << total_time[exp] << " seconds spent to collect the data\n";
    out << "0 enum types\n";
    out << experiments[exp].size() << " planners\n";
    for (const auto& [planner, runs] : experiments[exp]) {
      out << planner << "\n0 common properties\n19 properties for each run\n"
          << "time REAL\nsolved BOOLEAN\nmemory REAL\nseed INTEGER\nsteps INTEGER\nrecovery_steps INTEGER\n"
          << "distance REAL\nreplans INTEGER\ninitial_modes INTEGER\nlocalized BOOLEAN\nwrong_localization BOOLEAN\n"
          << "collided BOOLEAN\nstatus VARCHAR(16)\ntermination VARCHAR(32)\nbelief_generation_time REAL\n"
          << "target_time REAL\ncandidate_time REAL\nrollout_time REAL\nwall_time REAL\n";
      out << runs.size() << " runs\n";
      for (const Run& r : runs) {
        for (const std::string& c : r.cells) out << c << "; ";
        out << "\n";
      }
      out << "2 progress properties for each run\ntime REAL\nmodes INTEGER\n" << runs.size() << " runs\n";
      for (const Run& r : runs) {
        modes.Bind(1, r.trial_id);
        while (modes.Step()) out << modes.Int(0) << "," << modes.Int(1) << ",;";
        modes.Reset();
        out << "\n";
      }
      out << ".\n";
    }
    if (!out.flush()) throw std::runtime_error(path + ": write failed");
    files.push_back(path);
  }
  return files;
}

}  // namespace m3p::store
