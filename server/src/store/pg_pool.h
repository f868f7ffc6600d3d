// The store's connections: at most kPoolSize open, opened when first needed (outside the lock:
// connecting can take seconds) and dropped together once one is found broken (the database
// restarted), so that the caller's retry gets a fresh one. Private to the covplan_store target.
//
//   absl::StatusOr<pg::Pool::Lease> lease = pool.Take();   // given back when it goes
#ifndef COVPLAN_SERVER_SRC_STORE_PG_POOL_H_
#define COVPLAN_SERVER_SRC_STORE_PG_POOL_H_

#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "covplan/sync/mutex.h"
#include "pg_connection.h"

namespace covplan::store_internal::pg {

constexpr int kPoolSize = 6;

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

  // A connection: an idle one, a new one while fewer than kPoolSize are open, else the first given back.
  absl::StatusOr<Lease> Take() ABSL_LOCKS_EXCLUDED(mu_);

 private:
  // Takes a connection back, rolling back a transaction a failed call left open; a broken one
  // drops it and the idle ones with it.
  void Give(Conn conn) ABSL_LOCKS_EXCLUDED(mu_);

  const std::string url_;
  Mutex mu_;
  std::vector<Conn> idle_ ABSL_GUARDED_BY(mu_);
  int open_ ABSL_GUARDED_BY(mu_) = 0;  // idle plus leased
};

}  // namespace covplan::store_internal::pg

#endif  // COVPLAN_SERVER_SRC_STORE_PG_POOL_H_
