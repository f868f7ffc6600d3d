#include "postgres_store.h"

#include <chrono>
#include <thread>

#include "absl/strings/str_cat.h"
#include "pg_statement.h"
#include "store_internal.h"

namespace covplan::store_internal::pg {

namespace {

// 64-bit FNV-1a: the advisory lock key of a map key.
int64_t LockKey(const std::string& key) {
  uint64_t h = 1469598103934665603ull;
  for (const char ch : std::string("covplan map ") + key) {
    h ^= static_cast<unsigned char>(ch);
    h *= 1099511628211ull;
  }
  return static_cast<int64_t>(h);
}

}  // namespace

MapBuildLock::~MapBuildLock() { store_->Unlock(key_, generation_); }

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

}  // namespace covplan::store_internal::pg
