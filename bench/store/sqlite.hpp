#pragma once
// A thin RAII layer over SQLite's C API (Debian's libsqlite3): a connection, prepared statements
// with typed binds and columns, and transactions. Errors throw SqliteError with SQLite's message
// and the statement's text, its result code and the database's path; DescribeFileProblem() turns
// the errors that are the file's or the machine's (not a database, damaged, unreadable, a full disk)
// into the one line the command line prints with exit code 2.

#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace m3p::store {

class SqliteError : public std::runtime_error {
 public:
  /// `code`: SQLite's primary result code (SQLITE_CORRUPT, SQLITE_FULL, ...; extended codes are
  /// reduced to it); `path`: the database file as it was given; `message`: SQLite's own text;
  /// `sys_errno`: the errno of the failed system call behind an I/O or open error (0 if none).
  SqliteError(const std::string& what, int code = SQLITE_ERROR, std::string path = {}, std::string message = {},
              int sys_errno = 0)
      : std::runtime_error(what),
        code_(code & 0xff),
        path_(std::move(path)),
        message_(std::move(message)),
        sys_errno_(sys_errno) {}
  int code() const { return code_; }
  const std::string& path() const { return path_; }
  const std::string& message() const { return message_; }
  int sys_errno() const { return sys_errno_; }

 private:
  int code_;
  std::string path_, message_;
  int sys_errno_;
};

/// A file that SQLite reads but that is not an m3p results database (no meta table, a schema
/// version this m3p does not know, tables missing): bad input.
class NotAResultsDatabase : public SqliteError {
 public:
  NotAResultsDatabase(const std::string& path, const std::string& what)
      : SqliteError(path + ": " + what, SQLITE_ERROR, path, what) {}
};

/// How to recover what is readable of the damaged database at `path` with Debian's sqlite3 CLI.
std::string RecoverHint(const std::string& path);

/// The one line (without a trailing newline) for an error that is the database file's or the
/// machine's, not m3p's: "PATH: not an SQLite database (file is not a database)", "PATH: damaged
/// database (database disk image is malformed): SQLite may recover what is readable with ..."
/// (RecoverHint), "PATH: disk full (...)", cannot open / read / write, locked by another
/// process, or NotAResultsDatabase's text. nullopt for anything else (m3p's own bug: SQL it got wrong).
std::optional<std::string> DescribeFileProblem(const SqliteError& e);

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
  /// `path` names the database in errors.
  Statement(sqlite3* db, const std::string& sql, std::string path = {});
  ~Statement();
  Statement(Statement&& o) noexcept : db_(o.db_), st_(o.st_), sql_(std::move(o.sql_)), path_(std::move(o.path_)) {
    o.st_ = nullptr;
  }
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
  std::string path_;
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
