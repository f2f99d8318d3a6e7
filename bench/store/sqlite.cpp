#include "store/sqlite.hpp"

#include <cstring>

namespace m3p::store {

namespace {

// The errno behind an open or I/O error ("Permission denied"), else "".
std::string SystemError(int code, int sys_errno) {
  if (sys_errno == 0) return "";
  if (code != SQLITE_CANTOPEN && code != SQLITE_IOERR && code != SQLITE_PERM && code != SQLITE_READONLY &&
      code != SQLITE_FULL)
    return "";
  return std::strerror(sys_errno);
}

// The error of the call that returned `rc` on `db`: "<prefix><SQLite's message><suffix>".
SqliteError MakeError(sqlite3* db, int rc, const std::string& path, const std::string& prefix,
                      const std::string& suffix = {}) {
  const std::string message = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  return SqliteError(prefix + message + suffix, rc, path, message, db ? sqlite3_system_errno(db) : 0);
}

// The path as one shell word.
std::string ShellWord(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_+-=.,/:@%") ==
                        std::string::npos)
    return s;
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

std::string RecoverHint(const std::string& path) {
  // Debian 12's sqlite3 has no .recover (built without the sqlite_dbpage table): .dump writes what
  // is still readable and ends with ROLLBACK at the damage, which the sed makes a COMMIT.
  return "SQLite may recover what is readable with `sqlite3 " + ShellWord(path) +
         " .dump | sed '$s/^ROLLBACK;.*/COMMIT;/' | sqlite3 fixed.db`";
}

std::optional<std::string> DescribeFileProblem(const SqliteError& e) {
  if (dynamic_cast<const NotAResultsDatabase*>(&e)) return std::string(e.what());
  const std::string& path = e.path().empty() ? std::string("the results database") : e.path();
  const std::string sys = SystemError(e.code(), e.sys_errno());
  const std::string why = "(" + e.message() + (sys.empty() ? "" : ": " + sys) + ")";
  switch (e.code()) {
    case SQLITE_NOTADB:
      return path + ": not an SQLite database " + why;
    case SQLITE_CORRUPT:
      return path + ": damaged database " + why + ": " + RecoverHint(path);
    case SQLITE_FULL:
      return path + ": disk full " + why;
    case SQLITE_CANTOPEN:
      return path + ": cannot open " + why;
    case SQLITE_PERM:
    case SQLITE_AUTH:
      return path + ": permission denied " + why;
    case SQLITE_READONLY:
      return path + ": cannot write " + why;
    case SQLITE_IOERR:
      return path + ": cannot read or write " + why;
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return path + ": in use by another process " + why + ": wait for it to finish";
    case SQLITE_NOMEM:
      return path + ": out of memory " + why;
    default:
      return std::nullopt;
  }
}

Database::Database(const std::string& path, bool create) : path_(path) {
  const int flags = SQLITE_OPEN_READWRITE | (create ? SQLITE_OPEN_CREATE : 0) | SQLITE_OPEN_NOMUTEX;
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    const SqliteError error = MakeError(db_, rc, path, path + ": ");
    sqlite3_close(db_);
    db_ = nullptr;
    throw error;
  }
  sqlite3_busy_timeout(db_, 10000);
}

Database::~Database() { sqlite3_close(db_); }

void Database::Exec(const std::string& sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : "unknown error";
    sqlite3_free(err);
    throw SqliteError(path_ + ": " + msg + " in: " + sql.substr(0, 200), sqlite3_errcode(db_), path_, msg,
                      sqlite3_system_errno(db_));
  }
}

Statement Database::Prepare(const std::string& sql) { return Statement(db_, sql, path_); }

Statement::Statement(sqlite3* db, const std::string& sql, std::string path) : db_(db), sql_(sql), path_(std::move(path)) {
  Check(sqlite3_prepare_v2(db_, sql.c_str(), static_cast<int>(sql.size()), &st_, nullptr), "prepare");
}

Statement::~Statement() { sqlite3_finalize(st_); }

void Statement::Check(int rc, const char* what) const {
  if (rc == SQLITE_OK || rc == SQLITE_ROW || rc == SQLITE_DONE) return;
  throw MakeError(db_, rc, path_, (path_.empty() ? "" : path_ + ": ") + "sqlite " + what + ": ",
                  " in: " + sql_.substr(0, 200));
}

Statement& Statement::Bind(int i, std::int64_t v) {
  Check(sqlite3_bind_int64(st_, i, v), "bind");
  return *this;
}
Statement& Statement::Bind(int i, double v) {
  Check(sqlite3_bind_double(st_, i, v), "bind");
  return *this;
}
Statement& Statement::Bind(int i, const std::string& v) {
  Check(sqlite3_bind_text(st_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT), "bind");
  return *this;
}
Statement& Statement::BindBlob(int i, const std::vector<unsigned char>& v) {
  Check(sqlite3_bind_blob(st_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT), "bind");
  return *this;
}
Statement& Statement::BindNull(int i) {
  Check(sqlite3_bind_null(st_, i), "bind");
  return *this;
}

bool Statement::Step() {
  const int rc = sqlite3_step(st_);
  Check(rc, "step");
  return rc == SQLITE_ROW;
}

void Statement::Run() {
  while (Step()) {
  }
  Reset();
}

void Statement::Reset() {
  sqlite3_reset(st_);
  sqlite3_clear_bindings(st_);
}

std::string Statement::Text(int i) const {
  const unsigned char* t = sqlite3_column_text(st_, i);
  return t ? std::string(reinterpret_cast<const char*>(t), static_cast<std::size_t>(sqlite3_column_bytes(st_, i)))
           : std::string();
}

std::vector<unsigned char> Statement::Blob(int i) const {
  const auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(st_, i));
  return p ? std::vector<unsigned char>(p, p + sqlite3_column_bytes(st_, i)) : std::vector<unsigned char>();
}

Transaction::Transaction(Database& db) : db_(db) { db_.Exec("BEGIN IMMEDIATE"); }

Transaction::~Transaction() {
  if (!done_) {
    try {
      db_.Exec("ROLLBACK");
    } catch (...) {
    }
  }
}

void Transaction::Commit() {
  db_.Exec("COMMIT");
  done_ = true;
}

}  // namespace m3p::store
