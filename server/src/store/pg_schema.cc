#include "pg_schema.h"

namespace covplan::store_internal::pg {

const std::vector<Migration>& Migrations() {
  static const std::vector<Migration> migrations = {
      {1,
       "records and maps",
       {"CREATE TABLE regions (id TEXT COLLATE \"C\" PRIMARY KEY, body BYTEA NOT NULL, created BIGINT NOT NULL)",
        "CREATE TABLE densities (id TEXT COLLATE \"C\" PRIMARY KEY, body BYTEA NOT NULL, created BIGINT NOT NULL)",
        "CREATE TABLE sessions (id TEXT COLLATE \"C\" PRIMARY KEY, body BYTEA NOT NULL, created BIGINT NOT NULL)",
        // One statement in two literals. NOLINTNEXTLINE(bugprone-suspicious-missing-comma)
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

}  // namespace covplan::store_internal::pg
