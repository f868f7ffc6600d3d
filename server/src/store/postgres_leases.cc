#include "postgres_store.h"

#include "pg_schema.h"
#include "pg_statement.h"
#include "store_internal.h"

namespace covplan::store_internal::pg {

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
    ids.reserve(PQntuples(r->get()));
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
    ids.reserve(PQntuples(r->get()));
    for (int row = 0; row < PQntuples(r->get()); ++row) ids.push_back(BytesAt(r->get(), row, 0));
    return ids;
  });
}

}  // namespace covplan::store_internal::pg
