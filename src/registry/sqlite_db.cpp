#include "registry/sqlite_db.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "core/file_io.h"

namespace cagemark {

namespace {

bool is_busy(int rc) {
  const int primary = rc & 0xff;
  return primary == SQLITE_BUSY || primary == SQLITE_LOCKED;
}

/// Maps an SQLite failure to the error model: a file that is not a database (or is damaged) is
/// bad input; a lock that would not clear is retried by the caller; anything else (disk full,
/// read-only, I/O) means the registry could not be written.
[[noreturn]] void fail(sqlite3* db, int rc, const std::string& what) {
  const std::string msg = what + ": " + (db ? sqlite3_errmsg(db) : sqlite3_errstr(rc));
  if (is_busy(rc)) throw BusyError(msg + " (another process holds the registry lock)");
  const int primary = rc & 0xff;
  if (primary == SQLITE_NOTADB || primary == SQLITE_CORRUPT)
    throw InputError(msg + "; the registry must be an SQLite file written by cagemark");
  if (primary == SQLITE_MISUSE || primary == SQLITE_RANGE || primary == SQLITE_ERROR)
    throw InternalError(msg);
  throw OutputError(msg);
}

}  // namespace

Statement::Statement(sqlite3* db, const std::string& sql) : db_(db), sql_(sql) {
  const int rc =
      sqlite3_prepare_v2(db_, sql.c_str(), static_cast<int>(sql.size()), &stmt_, nullptr);
  if (rc != SQLITE_OK) fail(db_, rc, "registry: cannot prepare '" + sql + "'");
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

Statement& Statement::bind(int i, std::int64_t v) {
  if (int rc = sqlite3_bind_int64(stmt_, i, v); rc != SQLITE_OK) fail(db_, rc, "registry: bind");
  return *this;
}
Statement& Statement::bind(int i, double v) {
  if (int rc = sqlite3_bind_double(stmt_, i, v); rc != SQLITE_OK) fail(db_, rc, "registry: bind");
  return *this;
}
Statement& Statement::bind(int i, const std::string& v) {
  const int rc = sqlite3_bind_text64(stmt_, i, v.data(), v.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
  if (rc != SQLITE_OK) fail(db_, rc, "registry: bind");
  return *this;
}
Statement& Statement::bind_null(int i) {
  if (int rc = sqlite3_bind_null(stmt_, i); rc != SQLITE_OK) fail(db_, rc, "registry: bind");
  return *this;
}
Statement& Statement::bind(int i, const std::optional<std::string>& v) {
  return v ? bind(i, *v) : bind_null(i);
}

bool Statement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  sqlite3_reset(stmt_);
  fail(db_, rc, "registry: '" + sql_.substr(0, 60) + "'");
}

void Statement::run() {
  while (step()) {
  }
}

void Statement::reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

std::int64_t Statement::int64(int col) const { return sqlite3_column_int64(stmt_, col); }
double Statement::real(int col) const { return sqlite3_column_double(stmt_, col); }
bool Statement::is_null(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
std::string Statement::text(int col) const {
  const unsigned char* p = sqlite3_column_text(stmt_, col);
  const int n = sqlite3_column_bytes(stmt_, col);
  return p ? std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(n))
           : std::string();
}

Database::Database(const std::string& path, bool create, int busy_ms) : path_(path) {
  if (create) {
    // Never the key file or an input; a new registry holds original cages: owner only (SQLite
    // would create it 0644, and gives its -wal/-shm files the database file's permissions).
    check_output_path(path);
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd >= 0) ::close(fd);  // EEXIST: it is there already (or another process made it)
  }
  const int flags = SQLITE_OPEN_READWRITE | (create ? SQLITE_OPEN_CREATE : 0) | SQLITE_OPEN_NOMUTEX;
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close(db_);
    db_ = nullptr;
    throw InputError("cannot open registry '" + path + "': " + msg +
                     (create ? "" : " (create one with `cagemark embed ... --registry PATH`)"));
  }
  sqlite3_busy_timeout(db_, busy_ms);
  sqlite3_extended_result_codes(db_, 1);
  // The file is untrusted: read its schema once now, so that a damaged one (SQL that does not
  // parse, an unsupported format) is an input error here rather than a failing statement later.
  {
    char* msg = nullptr;
    const int probe =
        sqlite3_exec(db_, "SELECT count(*) FROM sqlite_master", nullptr, nullptr, &msg);
    const std::string why = msg ? msg : sqlite3_errstr(probe);
    sqlite3_free(msg);
    if (probe != SQLITE_OK && !is_busy(probe)) {
      sqlite3_close(db_);
      db_ = nullptr;
      throw InputError("'" + path + "' is not a readable SQLite registry: " + why);
    }
  }
  // Switching to WAL needs a moment of exclusive access; a second process opening the same new
  // file at the same time can see SQLITE_BUSY even with the timeout, so retry it.
  for (int attempt = 0;; ++attempt) {
    try {
      exec("PRAGMA journal_mode=WAL");
      break;
    } catch (const BusyError&) {
      if (attempt >= 50) throw;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    } catch (...) {
      sqlite3_close(db_);
      db_ = nullptr;
      throw;
    }
  }
  // NORMAL is durable in WAL mode except for the last transactions before a power loss; the
  // registry is never left corrupt either way.
  exec("PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=ON");
  // The file is untrusted: its schema (views, triggers) may not call functions with side
  // effects, and SQL may not corrupt it on purpose (writable_schema and the like).
  exec("PRAGMA trusted_schema=OFF");
  sqlite3_db_config(db_, SQLITE_DBCONFIG_DEFENSIVE, 1, nullptr);
}

Database::~Database() { sqlite3_close(db_); }

void Database::exec(const std::string& sql) {
  char* msg = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &msg);
  if (rc != SQLITE_OK) {
    const std::string m = msg ? msg : sqlite3_errstr(rc);
    sqlite3_free(msg);
    if (is_busy(rc)) throw BusyError("registry '" + path_ + "': " + m);
    fail(nullptr, rc, "registry '" + path_ + "': " + m);
  }
}

std::int64_t Database::last_insert_rowid() const { return sqlite3_last_insert_rowid(db_); }
int Database::changes() const { return sqlite3_changes(db_); }

void Database::write_transaction(const std::function<void()>& body, int attempts) {
  for (int attempt = 1;; ++attempt) {
    try {
      exec("BEGIN IMMEDIATE");
    } catch (const BusyError&) {
      if (attempt >= attempts) throw;
      std::this_thread::sleep_for(std::chrono::milliseconds(10 * attempt));
      continue;
    }
    try {
      body();
      exec("COMMIT");
      return;
    } catch (const BusyError&) {
      sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
      if (attempt >= attempts) throw;
      std::this_thread::sleep_for(std::chrono::milliseconds(10 * attempt));
    } catch (...) {
      sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
  }
}

void Database::read_transaction(const std::function<void()>& body) {
  exec("BEGIN");
  try {
    body();
    exec("COMMIT");
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

}  // namespace cagemark
