#include "pg_pool.h"

#include "pg_statement.h"

namespace covplan::store_internal::pg {

absl::StatusOr<Pool::Lease> Pool::Take() {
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

void Pool::Give(Conn conn) {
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

}  // namespace covplan::store_internal::pg
