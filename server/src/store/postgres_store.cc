#include "postgres_store.h"

#include "absl/strings/str_cat.h"
#include "pg_schema.h"
#include "pg_statement.h"
#include "store_internal.h"

namespace covplan::store_internal {
namespace pg {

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

}  // namespace pg

absl::StatusOr<std::unique_ptr<Store>> OpenPostgresStore(const std::string& url) {
  char* error = nullptr;
  PQconninfoOption* options = PQconninfoParse(url.c_str(), &error);
  if (options == nullptr) {
    const std::string text = error ? pg::Trimmed(error) : "out of memory";
    PQfreemem(error);
    return absl::InvalidArgumentError(absl::StrCat("--store: ", pg::Redacted(url), ": ", text));
  }
  PQconninfoFree(options);
  auto store = std::make_unique<pg::PostgresStore>(url);
  if (absl::Status s = store->Migrate(); !s.ok()) return s;
  return std::unique_ptr<Store>(std::move(store));
}

}  // namespace covplan::store_internal
