#include "mapfuse/net/store.hpp"

#include <map>

#include <sqlite3.h>

#include "mapfuse/core/error.hpp"

namespace mapfuse::net {
namespace {

/// A prepared statement that finalizes itself.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql, const std::filesystem::path& path) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK)
      throw IoError(path.string() + ": " + sqlite3_errmsg(db));
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  sqlite3_stmt* get() { return stmt_; }
  void bind(int i, std::int64_t v) { sqlite3_bind_int64(stmt_, i, v); }
  void bind(int i, const std::string& v) {
    sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
  }
  void bindBlob(int i, const std::string& v) {
    sqlite3_bind_blob(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_STATIC);
  }
  int step() { return sqlite3_step(stmt_); }
  std::int64_t integer(int i) { return sqlite3_column_int64(stmt_, i); }
  std::string text(int i) {
    const auto* p = sqlite3_column_text(stmt_, i);
    return p ? std::string(reinterpret_cast<const char*>(p),
                           static_cast<std::size_t>(sqlite3_column_bytes(stmt_, i)))
             : std::string();
  }
  std::string blob(int i) {
    const void* p = sqlite3_column_blob(stmt_, i);
    return p ? std::string(static_cast<const char*>(p),
                           static_cast<std::size_t>(sqlite3_column_bytes(stmt_, i)))
             : std::string();
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

void exec(sqlite3* db, const char* sql, const std::filesystem::path& path) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : "unknown error";
    sqlite3_free(err);
    throw IoError(path.string() + ": " + msg);
  }
}

constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS chunks (
  robot     INTEGER NOT NULL,
  upload    TEXT    NOT NULL,
  seq       INTEGER NOT NULL,
  total     INTEGER NOT NULL,
  kind      INTEGER NOT NULL,
  payload   BLOB    NOT NULL,
  received  REAL    NOT NULL DEFAULT (julianday('now')),
  UNIQUE (robot, upload, seq)
);
CREATE TABLE IF NOT EXISTS entries (
  robot     INTEGER NOT NULL,
  seq       INTEGER NOT NULL,
  kind      INTEGER NOT NULL,
  lane_seq  INTEGER NOT NULL,
  payload   BLOB    NOT NULL,
  made_ns   INTEGER NOT NULL,
  received  REAL    NOT NULL DEFAULT (julianday('now')),
  UNIQUE (robot, seq)
);
)sql";

}  // namespace

UploadStore::UploadStore(const std::filesystem::path& dir, Sync sync) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec)
    throw IoError(dir.string() + ": cannot create the store directory (" + ec.message() + ")");
  path_ = dir / "chunks.sqlite";
  if (sqlite3_open_v2(path_.c_str(), &db_,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    throw IoError(path_.string() + ": cannot open the store (" + msg + ")");
  }
  try {
    // WAL: a commit appends to the log (one fsync) instead of journal + database writes, and
    // readers (status, results, the fuser) never block the writer. See docs/distributed.md.
    exec(db_, "PRAGMA journal_mode=WAL;", path_);
    exec(db_, sync == Sync::kFull ? "PRAGMA synchronous=FULL;" : "PRAGMA synchronous=NORMAL;",
         path_);
    sqlite3_busy_timeout(db_, 10000);
    exec(db_, kSchema, path_);
  } catch (...) {
    sqlite3_close(db_);
    throw;
  }
}

UploadStore::~UploadStore() {
  sqlite3_close(db_);
}

UploadStore::PutResult UploadStore::put(const Chunk& c) {
  std::lock_guard<std::mutex> lock(mutex_);
  {
    Statement q(db_, "SELECT total FROM chunks WHERE robot = ?1 AND upload = ?2 LIMIT 1", path_);
    q.bind(1, c.robot);
    q.bind(2, c.upload_id);
    if (q.step() == SQLITE_ROW && q.integer(0) != c.total)
      throw InputError("upload " + c.upload_id + " of robot " + std::to_string(c.robot) + " has " +
                       std::to_string(q.integer(0)) + " chunks, this chunk says " +
                       std::to_string(c.total));
  }
  // One statement = one transaction: committed (and, with synchronous=FULL, fsync'd) when
  // step() returns. The UNIQUE constraint makes a resent chunk a no-op.
  Statement ins(db_,
                "INSERT OR IGNORE INTO chunks (robot, upload, seq, total, kind, payload) "
                "VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                path_);
  ins.bind(1, c.robot);
  ins.bind(2, c.upload_id);
  ins.bind(3, c.seq);
  ins.bind(4, c.total);
  ins.bind(5, static_cast<int>(c.kind));
  ins.bindBlob(6, c.payload);
  if (ins.step() != SQLITE_DONE) throw IoError(path_.string() + ": " + sqlite3_errmsg(db_));
  PutResult r;
  r.stored = true;
  r.duplicate = sqlite3_changes(db_) == 0;
  return r;
}

std::vector<UploadStore::UploadInfo> UploadStore::uploads() const {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement q(db_,
              "SELECT robot, upload, COUNT(*), MAX(total), SUM(LENGTH(payload)), "
              "SUM(kind = 2), MIN(rowid) FROM chunks GROUP BY robot, upload ORDER BY MIN(rowid)",
              path_);
  std::vector<UploadInfo> out;
  while (q.step() == SQLITE_ROW) {
    UploadInfo u;
    u.robot = static_cast<int>(q.integer(0));
    u.upload_id = q.text(1);
    u.chunks = static_cast<std::uint32_t>(q.integer(2));
    u.total = static_cast<std::uint32_t>(q.integer(3));
    u.bytes = static_cast<std::uint64_t>(q.integer(4));
    u.keyframes = static_cast<std::uint32_t>(q.integer(5));
    u.first_rowid = q.integer(6);
    u.complete = u.chunks == u.total;
    out.push_back(u);
  }
  return out;
}

std::vector<std::uint32_t> UploadStore::storedSeqs(int robot, const std::string& upload_id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement q(db_, "SELECT seq FROM chunks WHERE robot = ?1 AND upload = ?2 ORDER BY seq", path_);
  q.bind(1, robot);
  q.bind(2, upload_id);
  std::vector<std::uint32_t> out;
  while (q.step() == SQLITE_ROW) out.push_back(static_cast<std::uint32_t>(q.integer(0)));
  return out;
}

std::vector<Chunk> UploadStore::chunks(int robot, const std::string& upload_id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement q(db_,
              "SELECT seq, total, kind, payload FROM chunks WHERE robot = ?1 AND upload = ?2 "
              "ORDER BY seq",
              path_);
  q.bind(1, robot);
  q.bind(2, upload_id);
  std::vector<Chunk> out;
  while (q.step() == SQLITE_ROW) {
    Chunk c;
    c.robot = robot;
    c.upload_id = upload_id;
    c.seq = static_cast<std::uint32_t>(q.integer(0));
    c.total = static_cast<std::uint32_t>(q.integer(1));
    c.kind = static_cast<ChunkKind>(q.integer(2));
    c.payload = q.blob(3);
    out.push_back(std::move(c));
  }
  return out;
}

std::vector<UploadStore::UploadInfo> UploadStore::latestCompleteUploads() const {
  std::map<int, UploadInfo> latest;
  for (const auto& u : uploads())
    if (u.complete) latest[u.robot] = u;  // uploads() is in arrival order
  std::vector<UploadInfo> out;
  for (const auto& [robot, u] : latest) out.push_back(u);
  return out;
}

UploadStore::PutResult UploadStore::putEntry(const WireEntry& e) {
  std::lock_guard<std::mutex> lock(mutex_);
  // One statement, one transaction (see put()); UNIQUE (robot, seq) makes a resent entry a no-op.
  Statement ins(db_,
                "INSERT OR IGNORE INTO entries (robot, seq, kind, lane_seq, payload, made_ns) "
                "VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                path_);
  ins.bind(1, e.robot);
  ins.bind(2, static_cast<std::int64_t>(e.seq));
  ins.bind(3, static_cast<int>(e.kind));
  ins.bind(4, static_cast<std::int64_t>(e.lane_seq));
  ins.bindBlob(5, e.payload);
  ins.bind(6, e.made_ns);
  if (ins.step() != SQLITE_DONE) throw IoError(path_.string() + ": " + sqlite3_errmsg(db_));
  PutResult r;
  r.stored = true;
  r.duplicate = sqlite3_changes(db_) == 0;
  return r;
}

bool UploadStore::refineEntry(const WireEntry& e) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement up(db_, "UPDATE entries SET payload = ?1 WHERE robot = ?2 AND seq = ?3 AND kind = 0",
               path_);
  up.bindBlob(1, e.payload);
  up.bind(2, e.robot);
  up.bind(3, static_cast<std::int64_t>(e.seq));
  if (up.step() != SQLITE_DONE) throw IoError(path_.string() + ": " + sqlite3_errmsg(db_));
  return sqlite3_changes(db_) > 0;
}

std::vector<UploadStore::LogInfo> UploadStore::logs() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::map<int, LogInfo> by_robot;
  {
    Statement q(db_,
                "SELECT robot, COUNT(*), SUM(LENGTH(payload)), SUM(kind = 0), MAX(made_ns), "
                "MAX(CASE WHEN kind = 2 THEN seq + 1 ELSE 0 END) FROM entries GROUP BY robot",
                path_);
    while (q.step() == SQLITE_ROW) {
      LogInfo l;
      l.robot = static_cast<int>(q.integer(0));
      l.entries = static_cast<std::uint64_t>(q.integer(1));
      l.bytes = static_cast<std::uint64_t>(q.integer(2));
      l.keyframes = static_cast<std::uint32_t>(q.integer(3));
      l.last_made_ns = q.integer(4);
      l.end_seq_plus_one = static_cast<std::uint64_t>(q.integer(5));
      by_robot[l.robot] = l;
    }
  }
  for (auto& [robot, l] : by_robot) {
    Statement q(db_, "SELECT seq FROM entries WHERE robot = ?1 ORDER BY seq", path_);
    q.bind(1, robot);
    while (q.step() == SQLITE_ROW) {
      const auto seq = static_cast<std::uint64_t>(q.integer(0));
      if (seq == l.held_below && l.held_above.empty())
        ++l.held_below;
      else
        l.held_above.push_back(seq);
    }
    // Ended: the end entry is stored and so is everything before it.
    l.ended = l.end_seq_plus_one > 0 && l.held_below >= l.end_seq_plus_one;
  }
  std::vector<LogInfo> out;
  for (auto& kv : by_robot) out.push_back(std::move(kv.second));
  return out;
}

UploadStore::LogInfo UploadStore::logOf(int robot) const {
  for (auto& l : logs())
    if (l.robot == robot) return l;
  LogInfo none;
  none.robot = robot;
  return none;
}

std::vector<WireEntry> UploadStore::entries(int robot) const {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement q(db_,
              "SELECT seq, kind, lane_seq, payload, made_ns FROM entries WHERE robot = ?1 "
              "ORDER BY rowid",
              path_);
  q.bind(1, robot);
  std::vector<WireEntry> out;
  while (q.step() == SQLITE_ROW) {
    WireEntry e;
    e.robot = robot;
    e.seq = static_cast<std::uint64_t>(q.integer(0));
    e.kind = static_cast<EntryKind>(q.integer(1));
    e.lane_seq = static_cast<std::uint64_t>(q.integer(2));
    e.payload = q.blob(3);
    e.made_ns = q.integer(4);
    out.push_back(std::move(e));
  }
  return out;
}

std::size_t UploadStore::duplicateEntryRows() const {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement q(
      db_, "SELECT COUNT(*) FROM (SELECT 1 FROM entries GROUP BY robot, seq HAVING COUNT(*) > 1)",
      path_);
  return q.step() == SQLITE_ROW ? static_cast<std::size_t>(q.integer(0)) : 0;
}

std::size_t UploadStore::duplicateRows() const {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement q(db_,
              "SELECT COUNT(*) FROM (SELECT 1 FROM chunks GROUP BY robot, upload, seq "
              "HAVING COUNT(*) > 1)",
              path_);
  return q.step() == SQLITE_ROW ? static_cast<std::size_t>(q.integer(0)) : 0;
}

}  // namespace mapfuse::net
