// The embedded backend: one SQLite file (WAL journal, synchronous=FULL) under the data directory,
// one connection behind a mutex (SQLite serialises writers anyway; reads are short).
#include <sqlite3.h>

#include <filesystem>

#include "absl/strings/str_cat.h"
#include "covplan/server/store.h"
#include "covplan/sync/mutex.h"
#include "store_internal.h"

namespace covplan::store_internal {
namespace {

// A prepared statement, finalized on scope exit.
class Statement {
 public:
  Statement(sqlite3* db, const std::string& sql) { rc_ = sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt_, nullptr); }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  bool ok() const { return rc_ == SQLITE_OK; }
  void Bind(int i, const std::string& text) {
    sqlite3_bind_text(stmt_, i, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT);
  }
  void BindBlob(int i, const std::string& bytes) {
    sqlite3_bind_blob(stmt_, i, bytes.data(), static_cast<int>(bytes.size()), SQLITE_TRANSIENT);
  }
  void Bind(int i, int64_t v) { sqlite3_bind_int64(stmt_, i, v); }
  int Step() { return sqlite3_step(stmt_); }
  std::string Text(int col) const {
    const void* p = sqlite3_column_blob(stmt_, col);
    const int n = sqlite3_column_bytes(stmt_, col);
    return p ? std::string(static_cast<const char*>(p), n) : std::string();
  }
  int64_t Int(int col) const { return sqlite3_column_int64(stmt_, col); }

 private:
  sqlite3_stmt* stmt_ = nullptr;
  int rc_ = SQLITE_ERROR;
};

// The connection, closed on scope exit, with the error helpers.
struct Db {
  sqlite3* handle = nullptr;
  mutable Mutex mu;
  Db() = default;
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;
  ~Db() { sqlite3_close(handle); }

  // A database another writer held past the busy timeout is UNAVAILABLE (try again); anything
  // else (I/O, a full disk, corruption) is INTERNAL.
  static absl::Status Coded(int rc, const std::string& text) {
    const int primary = rc & 0xff;
    if (primary == SQLITE_BUSY || primary == SQLITE_LOCKED) return absl::UnavailableError(text);
    return absl::InternalError(text);
  }
  absl::Status Error(const char* what) const {
    return Coded(sqlite3_extended_errcode(handle), absl::StrCat("store: ", what, ": ", sqlite3_errmsg(handle)));
  }
  absl::Status Exec(const char* sql) {
    char* message = nullptr;
    if (const int rc = sqlite3_exec(handle, sql, nullptr, nullptr, &message); rc != SQLITE_OK) {
      const std::string text = message ? message : "unknown error";
      sqlite3_free(message);
      return Coded(rc, absl::StrCat("store: ", text));
    }
    return absl::OkStatus();
  }
};

// The embedded schema. Version 1 is the layout of the first releases, which had no
// schema_migrations table: CREATE ... IF NOT EXISTS adopts such a file with its records.
const std::vector<Migration>& Migrations() {
  static const std::vector<Migration> migrations = {
      {1,
       "records and maps",
       {"CREATE TABLE IF NOT EXISTS regions (id TEXT PRIMARY KEY, body TEXT NOT NULL, created INTEGER NOT NULL)",
        "CREATE TABLE IF NOT EXISTS densities (id TEXT PRIMARY KEY, body TEXT NOT NULL, created INTEGER NOT NULL)",
        "CREATE TABLE IF NOT EXISTS sessions (id TEXT PRIMARY KEY, body TEXT NOT NULL, created INTEGER NOT NULL)",
        // One statement in two literals. NOLINTNEXTLINE(bugprone-suspicious-missing-comma)
        "CREATE TABLE IF NOT EXISTS maps (key TEXT PRIMARY KEY, region_id TEXT NOT NULL, "
        "bytes BLOB NOT NULL, created INTEGER NOT NULL)",
        "CREATE INDEX IF NOT EXISTS maps_by_region ON maps(region_id)"}},
      {2,
       "session leases",
       {"CREATE TABLE session_leases (session_id TEXT PRIMARY KEY, owner TEXT NOT NULL, expires INTEGER NOT NULL)"}},
  };
  return migrations;
}

// One server owns the file, so the map build lock has nobody to wait for.
class NoLock final : public StoreLock {};

class SqliteStore final : public Store {
 public:
  SqliteStore(std::string path, std::unique_ptr<Db> db) : path_(std::move(path)), db_(std::move(db)) {}

  absl::Status Migrate();
  absl::Status Put(RecordKind kind, const std::string& id, const std::string& body) override;
  absl::StatusOr<StoredRecord> Get(RecordKind kind, const std::string& id) const override;
  absl::StatusOr<StoredPage> List(RecordKind kind, const std::string& after, int limit,
                                  const std::optional<std::string>& ns) const override;
  absl::Status Delete(RecordKind kind, const std::string& id) override;
  absl::Status PutMap(const std::string& key, const std::string& region_id, const std::string& bytes) override;
  absl::StatusOr<std::optional<std::string>> GetMap(const std::string& key) const override;
  absl::StatusOr<int> CountMaps() const override;
  absl::StatusOr<std::unique_ptr<StoreLock>> LockMapBuild(const std::string&, const std::function<bool()>&) override {
    return std::unique_ptr<StoreLock>(new NoLock());
  }
  bool Shared() const override { return false; }
  absl::StatusOr<bool> ClaimLease(const std::string& id, const std::string& owner, int ttl_ms) override;
  absl::StatusOr<std::vector<std::string>> RenewLeases(const std::string& owner, int ttl_ms) override;
  absl::Status PutLeased(const std::string& id, const std::string& body, const std::string& owner) override;
  absl::Status ReleaseLease(const std::string& id, const std::string& owner) override;
  absl::StatusOr<std::vector<std::string>> UnownedSessions(int limit) const override;
  absl::StatusOr<int> SchemaVersion() const override;
  std::string Describe() const override { return path_; }

 private:
  const std::string path_;
  const std::unique_ptr<Db> db_;
};

absl::StatusOr<int> SqliteStore::SchemaVersion() const {
  MutexLock lock(&db_->mu);
  Statement st(db_->handle, "SELECT COALESCE(MAX(version), 0) FROM schema_migrations");
  if (!st.ok() || st.Step() != SQLITE_ROW) return db_->Error("schema version");
  return static_cast<int>(st.Int(0));
}

// Every missing step in one IMMEDIATE transaction (the write lock: a second process opening the
// file at the same time waits, then finds the steps applied).
absl::Status SqliteStore::Migrate() {
  MutexLock lock(&db_->mu);
  if (absl::Status s = db_->Exec("BEGIN IMMEDIATE"); !s.ok()) return s;
  auto fail = [&](absl::Status s) {
    (void)db_->Exec("ROLLBACK");
    return s;
  };
  if (absl::Status s = db_->Exec("CREATE TABLE IF NOT EXISTS schema_migrations (version INTEGER PRIMARY KEY, "
                                 "name TEXT NOT NULL, applied INTEGER NOT NULL)");
      !s.ok()) {
    return fail(s);
  }
  int found = 0;
  {
    Statement st(db_->handle, "SELECT COALESCE(MAX(version), 0) FROM schema_migrations");
    if (!st.ok() || st.Step() != SQLITE_ROW) return fail(db_->Error("schema version"));
    found = static_cast<int>(st.Int(0));
  }
  if (found > kSchemaVersion) return fail(NewerSchema(found));
  for (const Migration& m : Migrations()) {
    if (m.version <= found) continue;
    for (const char* sql : m.statements) {
      if (absl::Status s = db_->Exec(sql); !s.ok()) return fail(s);
    }
    Statement row(db_->handle, "INSERT INTO schema_migrations (version, name, applied) VALUES (?1, ?2, ?3)");
    if (!row.ok()) return fail(db_->Error("prepare migration"));
    row.Bind(1, static_cast<int64_t>(m.version));
    row.Bind(2, std::string(m.name));
    row.Bind(3, NowUnixMs());
    if (row.Step() != SQLITE_DONE) return fail(db_->Error("record migration"));
  }
  return db_->Exec("COMMIT");
}

}  // namespace

absl::StatusOr<std::unique_ptr<Store>> OpenSqliteStore(const std::string& data_dir) {
  std::error_code ec;
  std::filesystem::create_directories(data_dir, ec);
  if (ec) return absl::InvalidArgumentError(absl::StrCat("data_dir: cannot create ", data_dir, ": ", ec.message()));
  const std::string path = (std::filesystem::path(data_dir) / "covplan.sqlite3").string();
  auto db = std::make_unique<Db>();
  if (sqlite3_open_v2(path.c_str(), &db->handle, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    return absl::InvalidArgumentError(
        absl::StrCat("data_dir: cannot open ", path, ": ", db->handle ? sqlite3_errmsg(db->handle) : "out of memory"));
  }
  sqlite3_busy_timeout(db->handle, 5000);
  // WAL: readers never block the writer; synchronous=FULL makes every commit durable on return.
  for (const char* sql : {"PRAGMA journal_mode=WAL", "PRAGMA synchronous=FULL", "PRAGMA foreign_keys=ON"}) {
    if (absl::Status s = db->Exec(sql); !s.ok()) return s;
  }
  auto store = std::make_unique<SqliteStore>(path, std::move(db));
  if (absl::Status s = store->Migrate(); !s.ok()) return s;
  return std::unique_ptr<Store>(std::move(store));
}

namespace {

absl::Status SqliteStore::Put(RecordKind kind, const std::string& id, const std::string& body) {
  if (absl::Status s = CheckId(id, kind); !s.ok()) return s;
  MutexLock lock(&db_->mu);
  Statement st(db_->handle, absl::StrCat("INSERT INTO ", TableOf(kind),
                                         " (id, body, created) VALUES (?1, ?2, ?3) "
                                         "ON CONFLICT(id) DO UPDATE SET body = excluded.body"));
  if (!st.ok()) return db_->Error("prepare put");
  st.Bind(1, id);
  st.Bind(2, body);
  st.Bind(3, NowUnixMs());
  if (st.Step() != SQLITE_DONE) return db_->Error("put");
  return absl::OkStatus();
}

absl::StatusOr<StoredRecord> SqliteStore::Get(RecordKind kind, const std::string& id) const {
  MutexLock lock(&db_->mu);
  Statement st(db_->handle, absl::StrCat("SELECT id, body, created FROM ", TableOf(kind), " WHERE id = ?1"));
  if (!st.ok()) return db_->Error("prepare get");
  st.Bind(1, id);
  const int rc = st.Step();
  if (rc == SQLITE_DONE) return absl::NotFoundError(absl::StrCat(NameOf(kind), " ", id, " not found"));
  if (rc != SQLITE_ROW) return db_->Error("get");
  return StoredRecord{st.Text(0), st.Text(1), st.Int(2)};
}

absl::StatusOr<StoredPage> SqliteStore::List(RecordKind kind, const std::string& after, int limit,
                                             const std::optional<std::string>& ns) const {
  if (limit < 1 || limit > 1000) {
    return absl::InvalidArgumentError(absl::StrCat("page_size: must be 1 to 1000, got ", limit));
  }
  MutexLock lock(&db_->mu);
  Statement st(db_->handle, absl::StrCat("SELECT id, body, created FROM ", TableOf(kind), " WHERE id > ?1",
                                         ns ? " AND substr(id, 1, ?3) = ?4 AND instr(substr(id, ?3 + 1), ':') = 0" : "",
                                         " ORDER BY id LIMIT ?2"));
  if (!st.ok()) return db_->Error("prepare list");
  st.Bind(1, after);
  st.Bind(2, static_cast<int64_t>(limit) + 1);  // one more tells whether a next page exists
  if (ns) {
    st.Bind(3, static_cast<int64_t>(ns->size()));
    st.Bind(4, *ns);
  }
  StoredPage page;
  int rc;
  while ((rc = st.Step()) == SQLITE_ROW) page.records.push_back({st.Text(0), st.Text(1), st.Int(2)});
  if (rc != SQLITE_DONE) return db_->Error("list");
  if (static_cast<int>(page.records.size()) > limit) {
    page.records.pop_back();
    page.next_after = page.records.back().id;
  }
  return page;
}

absl::Status SqliteStore::Delete(RecordKind kind, const std::string& id) {
  MutexLock lock(&db_->mu);
  if (absl::Status s = db_->Exec("BEGIN IMMEDIATE"); !s.ok()) return s;
  Statement st(db_->handle, absl::StrCat("DELETE FROM ", TableOf(kind), " WHERE id = ?1"));
  if (!st.ok()) return db_->Error("prepare delete");
  st.Bind(1, id);
  if (st.Step() != SQLITE_DONE) {
    (void)db_->Exec("ROLLBACK");
    return db_->Error("delete");
  }
  const int removed = sqlite3_changes(db_->handle);
  if (kind == RecordKind::kSession && removed > 0) {
    Statement lease(db_->handle, "DELETE FROM session_leases WHERE session_id = ?1");
    lease.Bind(1, id);
    if (!lease.ok() || lease.Step() != SQLITE_DONE) {
      (void)db_->Exec("ROLLBACK");
      return db_->Error("delete lease");
    }
  }
  if (kind == RecordKind::kRegion && removed > 0) {
    Statement maps(db_->handle, "DELETE FROM maps WHERE region_id = ?1");
    maps.Bind(1, id);
    if (!maps.ok() || maps.Step() != SQLITE_DONE) {
      (void)db_->Exec("ROLLBACK");
      return db_->Error("delete maps");
    }
  }
  if (absl::Status s = db_->Exec("COMMIT"); !s.ok()) return s;
  if (removed == 0) return absl::NotFoundError(absl::StrCat(NameOf(kind), " ", id, " not found"));
  return absl::OkStatus();
}

absl::Status SqliteStore::PutMap(const std::string& key, const std::string& region_id, const std::string& bytes) {
  MutexLock lock(&db_->mu);
  // Only while its region exists: a region deleted during the build leaves no orphan map row.
  Statement st(db_->handle,
               "INSERT OR REPLACE INTO maps (key, region_id, bytes, created) SELECT ?1, ?2, ?3, ?4 "
               "WHERE EXISTS (SELECT 1 FROM regions WHERE id = ?2)");
  if (!st.ok()) return db_->Error("prepare put map");
  st.Bind(1, key);
  st.Bind(2, region_id);
  st.BindBlob(3, bytes);
  st.Bind(4, NowUnixMs());
  if (st.Step() != SQLITE_DONE) return db_->Error("put map");
  if (sqlite3_changes(db_->handle) == 0) {
    return absl::NotFoundError(absl::StrCat("region ", region_id, " was deleted while its map was built"));
  }
  // Eviction: a region keeps its kMapsPerRegion newest maps (other mesh sizes and robot radii
  // are rebuilt when asked for again).
  Statement evict(db_->handle,
                  "DELETE FROM maps WHERE region_id = ?1 AND key NOT IN "
                  "(SELECT key FROM maps WHERE region_id = ?1 ORDER BY created DESC, key LIMIT ?2)");
  if (!evict.ok()) return db_->Error("prepare evict maps");
  evict.Bind(1, region_id);
  evict.Bind(2, static_cast<int64_t>(kMapsPerRegion));
  if (evict.Step() != SQLITE_DONE) return db_->Error("evict maps");
  return absl::OkStatus();
}

absl::StatusOr<std::optional<std::string>> SqliteStore::GetMap(const std::string& key) const {
  MutexLock lock(&db_->mu);
  Statement st(db_->handle, "SELECT bytes FROM maps WHERE key = ?1");
  if (!st.ok()) return db_->Error("prepare get map");
  st.Bind(1, key);
  const int rc = st.Step();
  if (rc == SQLITE_DONE) return std::optional<std::string>();
  if (rc != SQLITE_ROW) return db_->Error("get map");
  return std::optional<std::string>(st.Text(0));
}

absl::StatusOr<int> SqliteStore::CountMaps() const {
  MutexLock lock(&db_->mu);
  Statement st(db_->handle, "SELECT COUNT(*) FROM maps");
  if (!st.ok() || st.Step() != SQLITE_ROW) return db_->Error("count maps");
  return static_cast<int>(st.Int(0));
}

absl::StatusOr<bool> SqliteStore::ClaimLease(const std::string& id, const std::string& owner, int ttl_ms) {
  MutexLock lock(&db_->mu);
  Statement st(db_->handle,
               "INSERT INTO session_leases (session_id, owner, expires) VALUES (?1, ?2, ?3 + ?4) "
               "ON CONFLICT(session_id) DO UPDATE SET owner = excluded.owner, expires = excluded.expires "
               "WHERE session_leases.owner = excluded.owner OR session_leases.expires < ?3");
  if (!st.ok()) return db_->Error("prepare claim lease");
  st.Bind(1, id);
  st.Bind(2, owner);
  st.Bind(3, NowUnixMs());
  st.Bind(4, static_cast<int64_t>(ttl_ms));
  if (st.Step() != SQLITE_DONE) return db_->Error("claim lease");
  return sqlite3_changes(db_->handle) == 1;
}

absl::StatusOr<std::vector<std::string>> SqliteStore::RenewLeases(const std::string& owner, int ttl_ms) {
  MutexLock lock(&db_->mu);
  Statement st(db_->handle, "UPDATE session_leases SET expires = ?2 WHERE owner = ?1 RETURNING session_id");
  if (!st.ok()) return db_->Error("prepare renew leases");
  st.Bind(1, owner);
  st.Bind(2, NowUnixMs() + ttl_ms);
  std::vector<std::string> ids;
  int rc;
  while ((rc = st.Step()) == SQLITE_ROW) ids.push_back(st.Text(0));
  if (rc != SQLITE_DONE) return db_->Error("renew leases");
  return ids;
}

absl::Status SqliteStore::PutLeased(const std::string& id, const std::string& body, const std::string& owner) {
  if (absl::Status s = CheckId(id, RecordKind::kSession); !s.ok()) return s;
  MutexLock lock(&db_->mu);
  // One statement, under SQLite's one writer: a delete (which takes the lease) cannot come between.
  Statement st(db_->handle,
               "INSERT INTO sessions (id, body, created) SELECT ?1, ?2, ?3 WHERE EXISTS "
               "(SELECT 1 FROM session_leases WHERE session_id = ?1 AND owner = ?4) "
               "ON CONFLICT(id) DO UPDATE SET body = excluded.body");
  if (!st.ok()) return db_->Error("prepare put leased");
  st.Bind(1, id);
  st.Bind(2, body);
  st.Bind(3, NowUnixMs());
  st.Bind(4, owner);
  if (st.Step() != SQLITE_DONE) return db_->Error("put leased");
  if (sqlite3_changes(db_->handle) == 0) return NotLeased(id);
  return absl::OkStatus();
}

absl::Status SqliteStore::ReleaseLease(const std::string& id, const std::string& owner) {
  MutexLock lock(&db_->mu);
  Statement st(db_->handle, "DELETE FROM session_leases WHERE session_id = ?1 AND owner = ?2");
  if (!st.ok()) return db_->Error("prepare release lease");
  st.Bind(1, id);
  st.Bind(2, owner);
  if (st.Step() != SQLITE_DONE) return db_->Error("release lease");
  return absl::OkStatus();
}

absl::StatusOr<std::vector<std::string>> SqliteStore::UnownedSessions(int limit) const {
  MutexLock lock(&db_->mu);
  Statement st(db_->handle,
               "SELECT s.id FROM sessions s LEFT JOIN session_leases l ON l.session_id = s.id "
               "WHERE l.session_id IS NULL OR l.expires < ?1 ORDER BY s.id LIMIT ?2");
  if (!st.ok()) return db_->Error("prepare unowned sessions");
  st.Bind(1, NowUnixMs());
  st.Bind(2, static_cast<int64_t>(limit));
  std::vector<std::string> ids;
  int rc;
  while ((rc = st.Step()) == SQLITE_ROW) ids.push_back(st.Text(0));
  if (rc != SQLITE_DONE) return db_->Error("unowned sessions");
  return ids;
}

}  // namespace
}  // namespace covplan::store_internal
