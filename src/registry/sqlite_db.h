#pragma once
/// \file sqlite_db.h
/// A thin RAII layer over SQLite (Debian's libsqlite3): one connection, prepared statements with
/// typed binds and column reads, and write transactions that retry when another process holds
/// the lock. Only the registry uses it; sqlite3 types never leave src/registry.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "core/error.h"

struct sqlite3;
struct sqlite3_stmt;

namespace cagemark {

/// One prepared statement. Bind parameters are 1-based, columns 0-based (SQLite's convention).
class Statement {
 public:
  Statement(sqlite3* db, const std::string& sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int i, std::int64_t v);
  Statement& bind(int i, double v);
  Statement& bind(int i, const std::string& v);
  Statement& bind_null(int i);
  /// Binds `v` or NULL.
  Statement& bind(int i, const std::optional<std::string>& v);

  /// Advances to the next row: true when a row is available, false when done. Throws
  /// BusyError when the database stays locked, OutputError/InputError on other failures.
  bool step();
  /// Runs to completion (for statements without rows).
  void run();
  /// Resets for another execution with new binds.
  void reset();

  std::int64_t int64(int col) const;
  double real(int col) const;
  std::string text(int col) const;
  bool is_null(int col) const;

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string sql_;
};

/// An SQLite database file opened for reading and writing.
class Database {
 public:
  /// Opens `path`; `create` allows creating a new file (0600, and never over a protected file:
  /// core/file_io.h check_output_path). Sets a busy timeout (`busy_ms`), WAL
  /// journaling (so readers never block the writer and a crash never corrupts the file) and
  /// foreign keys. InputError when the file cannot be opened or is not an SQLite database.
  Database(const std::string& path, bool create, int busy_ms = 60000);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  /// Runs SQL without results (may hold several statements).
  void exec(const std::string& sql);
  Statement prepare(const std::string& sql) { return Statement(db_, sql); }
  std::int64_t last_insert_rowid() const;
  /// Rows changed by the last INSERT/UPDATE/DELETE.
  int changes() const;

  /// Runs `body` inside BEGIN IMMEDIATE … COMMIT (the write lock is taken up front, so two
  /// writers never deadlock upgrading a read lock). When another connection holds the lock past
  /// the busy timeout, or SQLite reports SQLITE_BUSY anyway, the transaction is rolled back and
  /// run again, up to `attempts` times with a growing pause. Any other exception rolls back and
  /// propagates. `body` must be safe to run again.
  void write_transaction(const std::function<void()>& body, int attempts = 20);
  /// Runs `body` inside BEGIN (deferred) … COMMIT for a consistent snapshot of several reads.
  void read_transaction(const std::function<void()>& body);

  const std::string& path() const { return path_; }
  sqlite3* handle() const { return db_; }

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
};

/// The database stayed locked by another connection (write_transaction retries it; exit code
/// of an output error when it escapes).
struct BusyError : OutputError {
  explicit BusyError(const std::string& m) : OutputError(m) {}
};

}  // namespace cagemark
