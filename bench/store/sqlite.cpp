#include "store/sqlite.hpp"

namespace m3p::store {

Database::Database(const std::string& path, bool create) : path_(path) {
  const int flags = SQLITE_OPEN_READWRITE | (create ? SQLITE_OPEN_CREATE : 0) | SQLITE_OPEN_NOMUTEX;
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close(db_);
    db_ = nullptr;
    throw SqliteError(path + ": " + msg);
  }
  sqlite3_busy_timeout(db_, 10000);
}

Database::~Database() { sqlite3_close(db_); }

void Database::Exec(const std::string& sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : "unknown error";
    sqlite3_free(err);
    throw SqliteError(path_ + ": " + msg + " in: " + sql.substr(0, 200));
  }
}

Statement Database::Prepare(const std::string& sql) { return Statement(db_, sql); }

Statement::Statement(sqlite3* db, const std::string& sql) : db_(db), sql_(sql) {
  Check(sqlite3_prepare_v2(db_, sql.c_str(), static_cast<int>(sql.size()), &st_, nullptr), "prepare");
}

Statement::~Statement() { sqlite3_finalize(st_); }

void Statement::Check(int rc, const char* what) const {
  if (rc == SQLITE_OK || rc == SQLITE_ROW || rc == SQLITE_DONE) return;
  throw SqliteError(std::string("sqlite ") + what + ": " + sqlite3_errmsg(db_) + " in: " + sql_.substr(0, 200));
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
