// The shared backend: PostgreSQL through libpq, for several servers on one store. A small pool of
// connections (request threads, session savers and map builds call at once), opened when first
// needed and opened again after the database restarts; one more connection holds the map build
// locks (session advisory locks, which PostgreSQL releases by itself when a server dies).
// Its parts: records and the schema (postgres_store.cc), maps and their build locks
// (postgres_maps.cc), session leases (postgres_leases.cc). Private to the covplan_store target.
//
//   absl::StatusOr<std::unique_ptr<Store>> store = OpenPostgresStore("postgresql://host/db");
#ifndef COVPLAN_SERVER_SRC_STORE_POSTGRES_STORE_H_
#define COVPLAN_SERVER_SRC_STORE_POSTGRES_STORE_H_

#include <libpq-fe.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "covplan/server/store.h"
#include "covplan/sync/mutex.h"
#include "pg_connection.h"
#include "pg_pool.h"

namespace covplan::store_internal::pg {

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

}  // namespace covplan::store_internal::pg

#endif  // COVPLAN_SERVER_SRC_STORE_POSTGRES_STORE_H_
