#pragma once
// A thin RAII layer over SQLite's C API (Debian's libsqlite3): a connection, prepared statements
// with typed binds and columns, and transactions. Errors throw SqliteError with SQLite's message
// and the statement's text.

#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace m3p::store {

class SqliteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Statement;

class Database {
 public:
  /// Opens (creating when `create`) the database at `path`. Throws SqliteError.
  Database(const std::string& path, bool create);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  sqlite3* handle() const { return db_; }
  const std::string& path() const { return path_; }
  /// Runs one or more statements without results.
  void Exec(const std::string& sql);
  Statement Prepare(const std::string& sql);
  std::int64_t LastInsertId() const { return sqlite3_last_insert_rowid(db_); }

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
};

class Statement {
 public:
  Statement(sqlite3* db, const std::string& sql);
  ~Statement();
  Statement(Statement&& o) noexcept : db_(o.db_), st_(o.st_), sql_(std::move(o.sql_)) { o.st_ = nullptr; }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Binds by 1-based index.
  Statement& Bind(int i, std::int64_t v);
  Statement& Bind(int i, int v) { return Bind(i, static_cast<std::int64_t>(v)); }
  Statement& Bind(int i, bool v) { return Bind(i, static_cast<std::int64_t>(v ? 1 : 0)); }
  Statement& Bind(int i, double v);
  Statement& Bind(int i, const std::string& v);
  Statement& Bind(int i, const char* v) { return Bind(i, std::string(v)); }
  Statement& BindBlob(int i, const std::vector<unsigned char>& v);
  Statement& BindNull(int i);
  template <typename T>
  Statement& Bind(int i, const std::optional<T>& v) {
    return v ? Bind(i, *v) : BindNull(i);
  }

  /// Steps once: true when a row is available, false when done. Throws on error.
  bool Step();
  /// Steps to completion (for statements without results) and resets for reuse.
  void Run();
  void Reset();

  int Columns() const { return sqlite3_column_count(st_); }
  std::string ColumnName(int i) const { return sqlite3_column_name(st_, i); }
  bool IsNull(int i) const { return sqlite3_column_type(st_, i) == SQLITE_NULL; }
  int ColumnType(int i) const { return sqlite3_column_type(st_, i); }
  std::int64_t Int(int i) const { return sqlite3_column_int64(st_, i); }
  double Real(int i) const { return sqlite3_column_double(st_, i); }
  std::string Text(int i) const;
  std::vector<unsigned char> Blob(int i) const;
  sqlite3_stmt* handle() const { return st_; }

 private:
  void Check(int rc, const char* what) const;
  sqlite3* db_;
  sqlite3_stmt* st_ = nullptr;
  std::string sql_;
};

/// BEGIN IMMEDIATE ... COMMIT, rolled back when destroyed without Commit().
class Transaction {
 public:
  explicit Transaction(Database& db);
  ~Transaction();
  void Commit();

 private:
  Database& db_;
  bool done_ = false;
};

}  // namespace m3p::store
