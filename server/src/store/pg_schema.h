// The PostgreSQL schema: its migrations in order, the advisory lock that serialises them between
// servers starting together, and the database clock every server's leases are timed by.
// Private to the covplan_store target.
//
//   for (const Migration& m : pg::Migrations()) ...
#ifndef COVPLAN_SERVER_SRC_STORE_PG_SCHEMA_H_
#define COVPLAN_SERVER_SRC_STORE_PG_SCHEMA_H_

#include <cstdint>
#include <vector>

#include "store_internal.h"

namespace covplan::store_internal::pg {

// pg_advisory_xact_lock key of the migrations: any constant no other lock uses ("cvpl").
constexpr int64_t kMigrationLock = 0x6376706c;

// The schema. Ids sort bytewise (COLLATE "C", as SQLite's default); bodies and maps are BYTEA,
// so that any bytes round-trip; maps are stored uncompressed (doubles do not compress, and a
// map is read whole).
const std::vector<Migration>& Migrations();

// The database's clock in Unix milliseconds: every server's leases are timed by one clock.
#define COVPLAN_PG_NOW_MS "(extract(epoch from clock_timestamp()) * 1000)::bigint"

}  // namespace covplan::store_internal::pg

#endif  // COVPLAN_SERVER_SRC_STORE_PG_SCHEMA_H_
