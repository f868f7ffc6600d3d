// The shared backend: PostgreSQL through libpq, for several servers on one store. A small pool of
// connections (request threads, session savers and map builds call at once), opened when first
// needed and opened again after the database restarts; one more connection holds the map build
// locks (session advisory locks, which PostgreSQL releases by itself when a server dies).
#include <endian.h>
#include <libpq-fe.h>

#include <cstring>
#include <deque>
#include <thread>

#include "absl/strings/str_cat.h"
#include "covplan/server/store.h"
#include "covplan/sync/mutex.h"
#include "store_internal.h"

namespace covplan::store_internal {
namespace {

struct ResultDeleter {
  void operator()(PGresult* r) const { PQclear(r); }
};
using Result = std::unique_ptr<PGresult, ResultDeleter>;
struct ConnDeleter {
  void operator()(PGconn* c) const { PQfinish(c); }
};
using Conn = std::unique_ptr<PGconn, ConnDeleter>;

constexpr int kPoolSize = 6;
// pg_advisory_xact_lock key of the migrations: any constant no other lock uses ("cvpl").
constexpr int64_t kMigrationLock = 0x6376706c;

// The URL without its password (user:secret@ and ?password=...), for logs and errors.
std::string Redacted(const std::string& url) {
  std::string out = url;
  const size_t scheme = out.find("://");
  if (scheme != std::string::npos) {
    const size_t start = scheme + 3;
    const size_t at = out.find('@', start);
    const size_t slash = out.find('/', start);
    if (at != std::string::npos && (slash == std::string::npos || at < slash)) {
      const size_t colon = out.find(':', start);
      if (colon != std::string::npos && colon < at) out.erase(colon, at - colon);
    }
  }
  for (size_t p = out.find("password="); p != std::string::npos; p = out.find("password=", p + 1)) {
    const size_t end = out.find('&', p);
    out.replace(p + 9, (end == std::string::npos ? out.size() : end) - (p + 9), "***");
  }
  return out;
}

std::string Trimmed(const char* message) {
  std::string s = message ? message : "";
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s.empty() ? "unknown error" : s;
}

// What a failure means to the caller. The database unreachable or restarting, a lock held past
// lock_timeout, a serialisation conflict or a lack of resources: UNAVAILABLE (try again). Data
// the database refuses (an encoding, a value): INVALID_ARGUMENT. Anything else: INTERNAL.
absl::Status ErrorOf(PGconn* c, const PGresult* r, const char* what) {
  const char* field = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
  const std::string state = field ? field : "";
  const std::string text =
      absl::StrCat("store: ", what, ": ", Trimmed(r ? PQresultErrorMessage(r) : PQerrorMessage(c)));
  const std::string cls = state.substr(0, 2);
  if (PQstatus(c) != CONNECTION_OK || state.empty() || cls == "08" || cls == "40" || cls == "53" || cls == "57" ||
      state == "55P03") {
    return absl::UnavailableError(text);
  }
  if (cls == "22") return absl::InvalidArgumentError(text);
  return absl::InternalError(text);
}

// Parameters of one statement: text ones (ids, numbers) and binary ones (bodies, map bytes).
class Params {
 public:
  Params& Text(std::string s) { return Add(std::move(s), 0); }
  Params& Bytes(std::string s) { return Add(std::move(s), 1); }
  Params& Int(int64_t v) { return Add(std::to_string(v), 0); }
  int size() const { return static_cast<int>(owned_.size()); }
  const char* const* values() const { return values_.data(); }
  const int* lengths() const { return lengths_.data(); }
  const int* formats() const { return formats_.data(); }

 private:
  Params& Add(std::string s, int format) {
    owned_.push_back(std::move(s));  // a deque keeps the earlier strings where they are
    values_.push_back(owned_.back().data());
    lengths_.push_back(static_cast<int>(owned_.back().size()));
    formats_.push_back(format);
    return *this;
  }
  std::deque<std::string> owned_;
  std::vector<const char*> values_;
  std::vector<int> lengths_, formats_;
};

// Runs one statement with binary results.
absl::StatusOr<Result> Run(PGconn* c, const char* sql, const Params& p, const char* what) {
  Result r(PQexecParams(c, sql, p.size(), nullptr, p.values(), p.lengths(), p.formats(), 1));
  const ExecStatusType status = r ? PQresultStatus(r.get()) : PGRES_FATAL_ERROR;
  if (status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK) return r;
  return ErrorOf(c, r.get(), what);
}
absl::StatusOr<Result> Run(PGconn* c, const char* sql, const char* what) { return Run(c, sql, Params(), what); }

std::string BytesAt(const PGresult* r, int row, int col) {
  return std::string(PQgetvalue(r, row, col), static_cast<size_t>(PQgetlength(r, row, col)));
}
// A binary integer column (int2, int4, int8, bool), in network byte order.
int64_t IntAt(const PGresult* r, int row, int col) {
  const char* p = PQgetvalue(r, row, col);
  switch (PQgetlength(r, row, col)) {
    case 8: {
      uint64_t v;
      std::memcpy(&v, p, 8);
      return static_cast<int64_t>(be64toh(v));
    }
    case 4: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return static_cast<int32_t>(be32toh(v));
    }
    case 2: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return static_cast<int16_t>(be16toh(v));
    }
    case 1:
      return static_cast<unsigned char>(p[0]);
    default:
      return 0;
  }
}
int64_t Affected(const PGresult* r) {
  const char* n = PQcmdTuples(const_cast<PGresult*>(r));
  return n && *n ? std::atoll(n) : 0;
}

// Opens one connection. The URL comes last so that what it says wins over these defaults:
// give up connecting after 5 s, wait at most 5 s for a row lock, 60 s for a statement.
absl::StatusOr<Conn> Connect(const std::string& url) {
  const char* keys[] = {"connect_timeout", "application_name", "options", "dbname", nullptr};
  const char* values[] = {"5", "covplan-server", "-c lock_timeout=5000 -c statement_timeout=60000", url.c_str(),
                          nullptr};
  Conn c(PQconnectdbParams(keys, values, /*expand_dbname=*/1));
  if (!c) return absl::ResourceExhaustedError("store: out of memory for a connection");
  if (PQstatus(c.get()) != CONNECTION_OK) {
    return absl::UnavailableError(
        absl::StrCat("store: cannot connect to ", Redacted(url), ": ", Trimmed(PQerrorMessage(c.get()))));
  }
  // CREATE ... IF NOT EXISTS and the like send notices, which libpq would print on stderr.
  PQsetNoticeProcessor(
      c.get(), [](void*, const char*) {}, nullptr);
  return c;
}

// At most kPoolSize connections; a caller waits for a free one.
class Pool {
 public:
  explicit Pool(std::string url) : url_(std::move(url)) {}

  // A connection for one call, given back (or dropped when broken) when it goes.
  class Lease {
   public:
    Lease(Pool* pool, Conn conn) : pool_(pool), conn_(std::move(conn)) {}
    Lease(Lease&& o) noexcept : pool_(o.pool_), conn_(std::move(o.conn_)) {}
    Lease& operator=(Lease&&) = delete;
    ~Lease() {
      if (pool_ != nullptr && conn_ != nullptr) pool_->Give(std::move(conn_));
    }
    PGconn* get() const { return conn_.get(); }

   private:
    Pool* pool_;
    Conn conn_;
  };

  absl::StatusOr<Lease> Take() {
    Conn conn;
    {
      MutexLock lock(&mu_);
      mu_.Await([this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return !idle_.empty() || open_ < kPoolSize; });
      if (!idle_.empty()) {
        conn = std::move(idle_.back());
        idle_.pop_back();
        return Lease(this, std::move(conn));
      }
      ++open_;
    }
    absl::StatusOr<Conn> fresh = Connect(url_);  // outside the lock: connecting can take seconds
    if (!fresh.ok()) {
      MutexLock lock(&mu_);
      --open_;
      return fresh.status();
    }
    return Lease(this, std::move(*fresh));
  }

 private:
  void Give(Conn conn) {
    // A call that failed inside a transaction leaves it open; it must not reach the next caller.
    if (PQstatus(conn.get()) == CONNECTION_OK && PQtransactionStatus(conn.get()) != PQTRANS_IDLE) {
      if (!Run(conn.get(), "ROLLBACK", "rollback").ok()) conn.reset();
    }
    MutexLock lock(&mu_);
    if (conn == nullptr || PQstatus(conn.get()) != CONNECTION_OK) {
      --open_;
      // One broken connection means the database went away (a restart, a failover): the idle
      // ones are as stale, and the caller's retry should get a fresh one.
      open_ -= static_cast<int>(idle_.size());
      idle_.clear();
      return;
    }
    idle_.push_back(std::move(conn));
  }

  const std::string url_;
  Mutex mu_;
  std::vector<Conn> idle_ ABSL_GUARDED_BY(mu_);
  int open_ ABSL_GUARDED_BY(mu_) = 0;  // idle plus leased
};

// The schema. Ids sort bytewise (COLLATE "C", as SQLite's default); bodies and maps are BYTEA,
// so that any bytes round-trip; maps are stored uncompressed (doubles do not compress, and a
// map is read whole).
const std::vector<Migration>& Migrations() {
  static const std::vector<Migration> migrations = {
      {1,
       "records and maps",
       {"CREATE TABLE regions (id TEXT COLLATE \"C\" PRIMARY KEY, body BYTEA NOT NULL, created BIGINT NOT NULL)",
        "CREATE TABLE densities (id TEXT COLLATE \"C\" PRIMARY KEY, body BYTEA NOT NULL, created BIGINT NOT NULL)",
        "CREATE TABLE sessions (id TEXT COLLATE \"C\" PRIMARY KEY, body BYTEA NOT NULL, created BIGINT NOT NULL)",
        "CREATE TABLE maps (key TEXT COLLATE \"C\" PRIMARY KEY, region_id TEXT COLLATE \"C\" NOT NULL, "
        "bytes BYTEA NOT NULL, created BIGINT NOT NULL)",
        "ALTER TABLE maps ALTER COLUMN bytes SET STORAGE EXTERNAL", "CREATE INDEX maps_by_region ON maps (region_id)"}},
      {2,
       "session leases",
       {"CREATE TABLE session_leases (session_id TEXT COLLATE \"C\" PRIMARY KEY, owner TEXT NOT NULL, "
        "expires BIGINT NOT NULL)"}},
  };
  return migrations;
}

// The database's clock in Unix milliseconds: every server's leases are timed by one clock.
#define COVPLAN_PG_NOW_MS "(extract(epoch from clock_timestamp()) * 1000)::bigint"

// 64-bit FNV-1a: the advisory lock key of a map key.
int64_t LockKey(const std::string& key) {
  uint64_t h = 1469598103934665603ull;
  for (const char ch : std::string("covplan map ") + key) {
    h ^= static_cast<unsigned char>(ch);
    h *= 1099511628211ull;
  }
  return static_cast<int64_t>(h);
}

class PostgresStore;

class MapBuildLock final : public StoreLock {
 public:
  MapBuildLock(PostgresStore* store, int64_t key, int64_t generation)
      : store_(store), key_(key), generation_(generation) {}
  ~MapBuildLock() override;

 private:
  PostgresStore* const store_;
  const int64_t key_;
  const int64_t generation_;
};

class PostgresStore final : public Store {
 public:
  explicit PostgresStore(std::string url) : url_(std::move(url)), pool_(url_) {}

  absl::Status Migrate();
  absl::Status Put(RecordKind kind, const std::string& id, const std::string& body) override;
  absl::StatusOr<StoredRecord> Get(RecordKind kind, const std::string& id) const override;
  absl::StatusOr<StoredPage> List(RecordKind kind, const std::string& after, int limit,
                                  const std::optional<std::string>& ns) const override;
  absl::Status Delete(RecordKind kind, const std::string& id) override;
  absl::Status PutMap(const std::string& key, const std::string& region_id, const std::string& bytes) override;
  absl::StatusOr<std::optional<std::string>> GetMap(const std::string& key) const override;
  absl::StatusOr<int> CountMaps() const override;
  absl::StatusOr<std::unique_ptr<StoreLock>> LockMapBuild(const std::string& key,
                                                          const std::function<bool()>& should_stop) override;
  bool Shared() const override { return true; }
  absl::StatusOr<bool> ClaimLease(const std::string& id, const std::string& owner, int ttl_ms) override;
  absl::StatusOr<std::vector<std::string>> RenewLeases(const std::string& owner, int ttl_ms) override;
  absl::Status PutLeased(const std::string& id, const std::string& body, const std::string& owner) override;
  absl::Status ReleaseLease(const std::string& id, const std::string& owner) override;
  absl::StatusOr<std::vector<std::string>> UnownedSessions(int limit) const override;
  absl::StatusOr<int> SchemaVersion() const override;
  std::string Describe() const override { return Redacted(url_); }

  void Unlock(int64_t key, int64_t generation);

 private:
  // Runs `f` on a pooled connection; once more on a fresh one when the connection broke under it
  // (the database restarted). Only for calls that may run twice (reads, upserts).
  template <typename F>
  auto Call(F f) const -> decltype(f(static_cast<PGconn*>(nullptr))) {
    for (int attempt = 0;; ++attempt) {
      absl::StatusOr<Pool::Lease> lease = pool_.Take();
      if (!lease.ok()) return lease.status();
      auto result = f(lease->get());
      if (result.ok() || attempt == 1 || PQstatus(lease->get()) == CONNECTION_OK) return result;
    }
  }

  const std::string url_;
  mutable Pool pool_;
  Mutex lock_mu_;
  Conn lock_conn_ ABSL_GUARDED_BY(lock_mu_);
  int64_t lock_generation_ ABSL_GUARDED_BY(lock_mu_) = 0;  // +1 per connection: old locks died with it
};

MapBuildLock::~MapBuildLock() { store_->Unlock(key_, generation_); }

absl::Status PostgresStore::Migrate() {
  return Call([&](PGconn* c) -> absl::Status {
    if (absl::StatusOr<Result> r = Run(c, "BEGIN", "begin"); !r.ok()) return r.status();
    // Servers starting together take turns; the later ones find the steps applied.
    if (absl::StatusOr<Result> r =
            Run(c, "SELECT pg_advisory_xact_lock($1)", Params().Int(kMigrationLock), "lock migrations");
        !r.ok()) {
      return r.status();
    }
    if (absl::StatusOr<Result> r = Run(c,
                                       "CREATE TABLE IF NOT EXISTS schema_migrations (version INTEGER PRIMARY KEY, "
                                       "name TEXT NOT NULL, applied BIGINT NOT NULL)",
                                       "schema_migrations");
        !r.ok()) {
      return r.status();
    }
    absl::StatusOr<Result> found = Run(c, "SELECT COALESCE(MAX(version), 0) FROM schema_migrations", "schema version");
    if (!found.ok()) return found.status();
    const int version = static_cast<int>(IntAt(found->get(), 0, 0));
    if (version > kSchemaVersion) return NewerSchema(version);  // the lease rolls the transaction back
    for (const Migration& m : Migrations()) {
      if (m.version <= version) continue;
      for (const char* sql : m.statements) {
        if (absl::StatusOr<Result> r = Run(c, sql, "migrate"); !r.ok()) return r.status();
      }
      if (absl::StatusOr<Result> r =
              Run(c, "INSERT INTO schema_migrations (version, name, applied) VALUES ($1, $2, $3)",
                  Params().Int(m.version).Text(m.name).Int(NowUnixMs()), "record migration");
          !r.ok()) {
        return r.status();
      }
    }
    absl::StatusOr<Result> commit = Run(c, "COMMIT", "commit migrations");
    return commit.ok() ? absl::OkStatus() : commit.status();
  });
}

absl::StatusOr<int> PostgresStore::SchemaVersion() const {
  return Call([&](PGconn* c) -> absl::StatusOr<int> {
    absl::StatusOr<Result> r = Run(c, "SELECT COALESCE(MAX(version), 0) FROM schema_migrations", "schema version");
    if (!r.ok()) return r.status();
    return static_cast<int>(IntAt(r->get(), 0, 0));
  });
}

absl::Status PostgresStore::Put(RecordKind kind, const std::string& id, const std::string& body) {
  if (absl::Status s = CheckId(id, kind); !s.ok()) return s;
  const std::string sql = absl::StrCat("INSERT INTO ", TableOf(kind),
                                       " (id, body, created) VALUES ($1, $2, $3) "
                                       "ON CONFLICT (id) DO UPDATE SET body = excluded.body");
  return Call([&](PGconn* c) -> absl::Status {
    absl::StatusOr<Result> r = Run(c, sql.c_str(), Params().Text(id).Bytes(body).Int(NowUnixMs()), "put");
    return r.ok() ? absl::OkStatus() : r.status();
  });
}

absl::StatusOr<StoredRecord> PostgresStore::Get(RecordKind kind, const std::string& id) const {
  if (absl::Status s = CheckId(id, kind); !s.ok()) {
    return absl::NotFoundError(absl::StrCat(NameOf(kind), " ", id, " not found"));  // no such id can exist
  }
  const std::string sql = absl::StrCat("SELECT id, body, created FROM ", TableOf(kind), " WHERE id = $1");
  return Call([&](PGconn* c) -> absl::StatusOr<StoredRecord> {
    absl::StatusOr<Result> r = Run(c, sql.c_str(), Params().Text(id), "get");
    if (!r.ok()) return r.status();
    if (PQntuples(r->get()) == 0) return absl::NotFoundError(absl::StrCat(NameOf(kind), " ", id, " not found"));
    return StoredRecord{BytesAt(r->get(), 0, 0), BytesAt(r->get(), 0, 1), IntAt(r->get(), 0, 2)};
  });
}

absl::StatusOr<StoredPage> PostgresStore::List(RecordKind kind, const std::string& after, int limit,
                                               const std::optional<std::string>& ns) const {
  if (limit < 1 || limit > 1000) {
    return absl::InvalidArgumentError(absl::StrCat("page_size: must be 1 to 1000, got ", limit));
  }
  if (after.find('\0') != std::string::npos || (ns && ns->find('\0') != std::string::npos)) {
    return StoredPage{};  // no stored id holds a NUL
  }
  const std::string sql =
      absl::StrCat("SELECT id, body, created FROM ", TableOf(kind), " WHERE id > $1",
                   ns ? " AND starts_with(id, $3) AND strpos(substr(id, char_length($3) + 1), ':') = 0" : "",
                   " ORDER BY id LIMIT $2");
  return Call([&](PGconn* c) -> absl::StatusOr<StoredPage> {
    Params p;
    p.Text(after).Int(static_cast<int64_t>(limit) + 1);  // one more tells whether a next page exists
    if (ns) p.Text(*ns);
    absl::StatusOr<Result> r = Run(c, sql.c_str(), p, "list");
    if (!r.ok()) return r.status();
    StoredPage page;
    for (int row = 0; row < PQntuples(r->get()); ++row) {
      page.records.push_back({BytesAt(r->get(), row, 0), BytesAt(r->get(), row, 1), IntAt(r->get(), row, 2)});
    }
    if (static_cast<int>(page.records.size()) > limit) {
      page.records.pop_back();
      page.next_after = page.records.back().id;
    }
    return page;
  });
}

absl::Status PostgresStore::Delete(RecordKind kind, const std::string& id) {
  if (!CheckId(id, kind).ok()) return absl::NotFoundError(absl::StrCat(NameOf(kind), " ", id, " not found"));
  // Not retried: had the first try committed before the connection broke, a second would say
  // NotFound for a record this call deleted.
  absl::StatusOr<Pool::Lease> lease = pool_.Take();
  if (!lease.ok()) return lease.status();
  PGconn* c = lease->get();
  if (absl::StatusOr<Result> r = Run(c, "BEGIN", "begin"); !r.ok()) return r.status();
  // A session's lease row first, as PutLeased locks it before the session's row: in the other
  // order a save of the session in flight and its deletion deadlock (PostgreSQL then aborts one,
  // found by ReplicasTest: a DELETE through another replica answered 503 now and then).
  if (kind == RecordKind::kSession) {
    if (absl::StatusOr<Result> r =
            Run(c, "DELETE FROM session_leases WHERE session_id = $1", Params().Text(id), "delete lease");
        !r.ok()) {
      return r.status();
    }
  }
  const std::string sql = absl::StrCat("DELETE FROM ", TableOf(kind), " WHERE id = $1");
  absl::StatusOr<Result> removed = Run(c, sql.c_str(), Params().Text(id), "delete");
  if (!removed.ok()) return removed.status();
  const int64_t count = Affected(removed->get());
  if (kind == RecordKind::kRegion && count > 0) {
    if (absl::StatusOr<Result> r = Run(c, "DELETE FROM maps WHERE region_id = $1", Params().Text(id), "delete maps");
        !r.ok()) {
      return r.status();
    }
  }
  if (absl::StatusOr<Result> r = Run(c, "COMMIT", "commit"); !r.ok()) return r.status();
  if (count == 0) return absl::NotFoundError(absl::StrCat(NameOf(kind), " ", id, " not found"));
  return absl::OkStatus();
}

absl::Status PostgresStore::PutMap(const std::string& key, const std::string& region_id, const std::string& bytes) {
  return Call([&](PGconn* c) -> absl::Status {
    if (absl::StatusOr<Result> r = Run(c, "BEGIN", "begin"); !r.ok()) return r.status();
    // The region row stays locked until commit: a concurrent delete of the region waits and then
    // deletes this map with the others (no map row outlives its region), and map writes of one
    // region take turns (two evictions deleting each other's old rows would deadlock).
    absl::StatusOr<Result> region =
        Run(c, "SELECT 1 FROM regions WHERE id = $1 FOR UPDATE", Params().Text(region_id), "put map");
    if (!region.ok()) return region.status();
    if (PQntuples(region->get()) == 0) {
      return absl::NotFoundError(absl::StrCat("region ", region_id, " was deleted while its map was built"));
    }
    if (absl::StatusOr<Result> r =
            Run(c,
                "INSERT INTO maps (key, region_id, bytes, created) VALUES ($1, $2, $3, $4) ON CONFLICT (key) DO UPDATE "
                "SET region_id = excluded.region_id, bytes = excluded.bytes, created = excluded.created",
                Params().Text(key).Text(region_id).Bytes(bytes).Int(NowUnixMs()), "put map");
        !r.ok()) {
      return r.status();
    }
    // Eviction: a region keeps its kMapsPerRegion newest maps.
    if (absl::StatusOr<Result> r =
            Run(c,
                "DELETE FROM maps WHERE region_id = $1 AND key NOT IN "
                "(SELECT key FROM maps WHERE region_id = $1 ORDER BY created DESC, key LIMIT $2)",
                Params().Text(region_id).Int(kMapsPerRegion), "evict maps");
        !r.ok()) {
      return r.status();
    }
    absl::StatusOr<Result> commit = Run(c, "COMMIT", "commit");
    return commit.ok() ? absl::OkStatus() : commit.status();
  });
}

absl::StatusOr<std::optional<std::string>> PostgresStore::GetMap(const std::string& key) const {
  if (key.find('\0') != std::string::npos) return std::optional<std::string>();
  return Call([&](PGconn* c) -> absl::StatusOr<std::optional<std::string>> {
    absl::StatusOr<Result> r = Run(c, "SELECT bytes FROM maps WHERE key = $1", Params().Text(key), "get map");
    if (!r.ok()) return r.status();
    if (PQntuples(r->get()) == 0) return std::optional<std::string>();
    return std::optional<std::string>(BytesAt(r->get(), 0, 0));
  });
}

absl::StatusOr<int> PostgresStore::CountMaps() const {
  return Call([&](PGconn* c) -> absl::StatusOr<int> {
    absl::StatusOr<Result> r = Run(c, "SELECT COUNT(*) FROM maps", "count maps");
    if (!r.ok()) return r.status();
    return static_cast<int>(IntAt(r->get(), 0, 0));
  });
}

absl::StatusOr<bool> PostgresStore::ClaimLease(const std::string& id, const std::string& owner, int ttl_ms) {
  return Call([&](PGconn* c) -> absl::StatusOr<bool> {
    absl::StatusOr<Result> r =
        Run(c,
            "INSERT INTO session_leases (session_id, owner, expires) VALUES ($1, $2, " COVPLAN_PG_NOW_MS
            " + $3) ON CONFLICT (session_id) DO UPDATE SET owner = excluded.owner, expires = excluded.expires "
            "WHERE session_leases.owner = excluded.owner OR session_leases.expires < " COVPLAN_PG_NOW_MS,
            Params().Text(id).Text(owner).Int(ttl_ms), "claim lease");
    if (!r.ok()) return r.status();
    return Affected(r->get()) == 1;
  });
}

absl::StatusOr<std::vector<std::string>> PostgresStore::RenewLeases(const std::string& owner, int ttl_ms) {
  return Call([&](PGconn* c) -> absl::StatusOr<std::vector<std::string>> {
    absl::StatusOr<Result> r =
        Run(c, "UPDATE session_leases SET expires = " COVPLAN_PG_NOW_MS " + $2 WHERE owner = $1 RETURNING session_id",
            Params().Text(owner).Int(ttl_ms), "renew leases");
    if (!r.ok()) return r.status();
    std::vector<std::string> ids;
    for (int row = 0; row < PQntuples(r->get()); ++row) ids.push_back(BytesAt(r->get(), row, 0));
    return ids;
  });
}

absl::Status PostgresStore::PutLeased(const std::string& id, const std::string& body, const std::string& owner) {
  if (absl::Status s = CheckId(id, RecordKind::kSession); !s.ok()) return s;
  return Call([&](PGconn* c) -> absl::Status {
    if (absl::StatusOr<Result> r = Run(c, "BEGIN", "begin"); !r.ok()) return r.status();
    // The lease row stays locked until commit: a delete of the session (which deletes the lease)
    // waits, and one that came first leaves no row to find.
    absl::StatusOr<Result> lease = Run(c, "SELECT 1 FROM session_leases WHERE session_id = $1 AND owner = $2 FOR SHARE",
                                       Params().Text(id).Text(owner), "put leased");
    if (!lease.ok()) return lease.status();
    if (PQntuples(lease->get()) == 0) return NotLeased(id);
    if (absl::StatusOr<Result> r = Run(c,
                                       "INSERT INTO sessions (id, body, created) VALUES ($1, $2, $3) "
                                       "ON CONFLICT (id) DO UPDATE SET body = excluded.body",
                                       Params().Text(id).Bytes(body).Int(NowUnixMs()), "put leased");
        !r.ok()) {
      return r.status();
    }
    absl::StatusOr<Result> commit = Run(c, "COMMIT", "commit");
    return commit.ok() ? absl::OkStatus() : commit.status();
  });
}

absl::Status PostgresStore::ReleaseLease(const std::string& id, const std::string& owner) {
  return Call([&](PGconn* c) -> absl::Status {
    absl::StatusOr<Result> r = Run(c, "DELETE FROM session_leases WHERE session_id = $1 AND owner = $2",
                                   Params().Text(id).Text(owner), "release lease");
    return r.ok() ? absl::OkStatus() : r.status();
  });
}

absl::StatusOr<std::vector<std::string>> PostgresStore::UnownedSessions(int limit) const {
  return Call([&](PGconn* c) -> absl::StatusOr<std::vector<std::string>> {
    absl::StatusOr<Result> r =
        Run(c,
            "SELECT s.id FROM sessions s LEFT JOIN session_leases l ON l.session_id = s.id "
            "WHERE l.session_id IS NULL OR l.expires < " COVPLAN_PG_NOW_MS " ORDER BY s.id LIMIT $1",
            Params().Int(limit), "unowned sessions");
    if (!r.ok()) return r.status();
    std::vector<std::string> ids;
    for (int row = 0; row < PQntuples(r->get()); ++row) ids.push_back(BytesAt(r->get(), row, 0));
    return ids;
  });
}

absl::StatusOr<std::unique_ptr<StoreLock>> PostgresStore::LockMapBuild(const std::string& key,
                                                                       const std::function<bool()>& should_stop) {
  const int64_t lock_key = LockKey(key);
  // Polled with pg_try_advisory_lock rather than waited for with pg_advisory_lock: a waiting
  // build must stay cancellable, and the one lock connection must not be held by a waiter.
  for (;;) {
    {
      MutexLock lock(&lock_mu_);
      if (lock_conn_ == nullptr || PQstatus(lock_conn_.get()) != CONNECTION_OK) {
        absl::StatusOr<Conn> c = Connect(url_);
        if (!c.ok()) return c.status();
        lock_conn_ = std::move(*c);
        ++lock_generation_;
      }
      absl::StatusOr<Result> r =
          Run(lock_conn_.get(), "SELECT pg_try_advisory_lock($1)", Params().Int(lock_key), "lock map build");
      if (!r.ok()) return r.status();
      if (IntAt(r->get(), 0, 0) != 0) {
        return std::unique_ptr<StoreLock>(new MapBuildLock(this, lock_key, lock_generation_));
      }
    }
    if (should_stop && should_stop()) return absl::CancelledError("map build cancelled while another server built it");
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

void PostgresStore::Unlock(int64_t key, int64_t generation) {
  MutexLock lock(&lock_mu_);
  // A lock taken on an earlier connection went with it.
  if (generation != lock_generation_ || lock_conn_ == nullptr || PQstatus(lock_conn_.get()) != CONNECTION_OK) return;
  (void)Run(lock_conn_.get(), "SELECT pg_advisory_unlock($1)", Params().Int(key), "unlock map build");
}

}  // namespace

absl::StatusOr<std::unique_ptr<Store>> OpenPostgresStore(const std::string& url) {
  char* error = nullptr;
  PQconninfoOption* options = PQconninfoParse(url.c_str(), &error);
  if (options == nullptr) {
    const std::string text = error ? Trimmed(error) : "out of memory";
    PQfreemem(error);
    return absl::InvalidArgumentError(absl::StrCat("--store: ", Redacted(url), ": ", text));
  }
  PQconninfoFree(options);
  auto store = std::make_unique<PostgresStore>(url);
  if (absl::Status s = store->Migrate(); !s.ok()) return s;
  return std::unique_ptr<Store>(std::move(store));
}

}  // namespace covplan::store_internal
