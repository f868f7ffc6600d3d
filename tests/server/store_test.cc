// The store's contract, run against both backends: the embedded SQLite file and a real
// PostgreSQL server (started by the test, testing/postgres_server.h). Then what only one backend
// has: SQLite's directory and pre-migration files; PostgreSQL's reconnection, map build locks
// and URLs.
#include "covplan/server/store.h"

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "testing/postgres_server.h"
#include "testing/store_sql.h"

namespace covplan {
namespace {

using ::covplan::testing::SharedPostgres;

std::string FreshDir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/covplan_store_" + name + "_" + std::to_string(::getpid());
  std::filesystem::remove_all(dir);
  return dir;
}

std::unique_ptr<Store> MustOpen(const std::string& location) {
  absl::StatusOr<std::unique_ptr<Store>> store = Store::Open(location);
  EXPECT_TRUE(store.ok()) << store.status();
  return store.ok() ? std::move(*store) : nullptr;
}

// A fresh, empty database of a backend; `name` keeps one test's apart from another's.
std::string FreshLocation(const std::string& backend, const std::string& name) {
  if (backend == "sqlite") return FreshDir(name);
  const std::string db = "store_" + name;
  EXPECT_TRUE(SharedPostgres().DropDatabase(db).ok());
  absl::StatusOr<std::string> url = SharedPostgres().Database(db);
  EXPECT_TRUE(url.ok()) << url.status();
  return url.ok() ? *url : "";
}

// Runs SQL on the store's own database beside the store (as an operator or another server
// version would): the first column of the first row, "" for none.
std::string QueryBeside(const std::string& backend, const std::string& location, const std::string& sql) {
  if (backend == "sqlite") return ::covplan::testing::SqliteSql(location + "/covplan.sqlite3", sql);
  const std::string name = location.substr(location.rfind('/') + 1);
  absl::StatusOr<std::string> r = SharedPostgres().Query(name, sql);
  EXPECT_TRUE(r.ok()) << r.status();
  return r.ok() ? *r : "";
}

class StoreTest : public ::testing::TestWithParam<std::string> {
 protected:
  std::unique_ptr<Store> Fresh(const std::string& name) {
    location_ = FreshLocation(GetParam(), name);
    return MustOpen(location_);
  }
  std::unique_ptr<Store> Reopen() { return MustOpen(location_); }
  std::string location_;
};

INSTANTIATE_TEST_SUITE_P(Backends, StoreTest, ::testing::Values("sqlite", "postgresql"),
                         [](const ::testing::TestParamInfo<std::string>& info) { return info.param; });

TEST_P(StoreTest, RecordsSurviveAReopen) {
  {
    std::unique_ptr<Store> store = Fresh("reopen");
    ASSERT_TRUE(store->Put(RecordKind::kRegion, "rg_1", R"({"type": "Polygon"})").ok());
    ASSERT_TRUE(store->Put(RecordKind::kDensity, "dn_1", R"({"type": "uniform"})").ok());
    ASSERT_TRUE(store->PutMap("rg_1/20000", "rg_1", std::string("\0bin\xff", 5)).ok());
  }
  std::unique_ptr<Store> store = Reopen();
  absl::StatusOr<StoredRecord> region = store->Get(RecordKind::kRegion, "rg_1");
  ASSERT_TRUE(region.ok()) << region.status();
  EXPECT_EQ(region->body, R"({"type": "Polygon"})");
  EXPECT_GT(region->created_unix_ms, 0);
  EXPECT_EQ(store->Get(RecordKind::kDensity, "dn_1")->body, R"({"type": "uniform"})");
  absl::StatusOr<std::optional<std::string>> map = store->GetMap("rg_1/20000");
  ASSERT_TRUE(map.ok() && map->has_value());
  EXPECT_EQ(**map, std::string("\0bin\xff", 5));  // binary-safe
}

TEST_P(StoreTest, PutReplacesTheBodyAndKeepsTheCreatedTime) {
  std::unique_ptr<Store> store = Fresh("replace");
  ASSERT_TRUE(store->Put(RecordKind::kSession, "ss_1", "a").ok());
  const int64_t created = store->Get(RecordKind::kSession, "ss_1")->created_unix_ms;
  ASSERT_TRUE(store->Put(RecordKind::kSession, "ss_1", "b").ok());
  EXPECT_EQ(store->Get(RecordKind::kSession, "ss_1")->body, "b");
  EXPECT_EQ(store->Get(RecordKind::kSession, "ss_1")->created_unix_ms, created);
}

TEST_P(StoreTest, ListsInPages) {
  std::unique_ptr<Store> store = Fresh("pages");
  for (int i = 0; i < 7; ++i) ASSERT_TRUE(store->Put(RecordKind::kDensity, "dn_" + std::to_string(i), "{}").ok());
  std::vector<std::string> seen;
  std::string after;
  int pages = 0;
  do {
    absl::StatusOr<StoredPage> page = store->List(RecordKind::kDensity, after, 3);
    ASSERT_TRUE(page.ok()) << page.status();
    for (const StoredRecord& r : page->records) seen.push_back(r.id);
    after = page->next_after;
    ++pages;
  } while (!after.empty());
  EXPECT_EQ(pages, 3);
  EXPECT_EQ(seen, (std::vector<std::string>{"dn_0", "dn_1", "dn_2", "dn_3", "dn_4", "dn_5", "dn_6"}));
  EXPECT_EQ(store->List(RecordKind::kDensity, "", 0).status().message(), "page_size: must be 1 to 1000, got 0");
}

TEST_P(StoreTest, DeletingARegionDeletesItsMapsOnly) {
  std::unique_ptr<Store> store = Fresh("delete");
  ASSERT_TRUE(store->Put(RecordKind::kRegion, "rg_a", "{}").ok());
  ASSERT_TRUE(store->Put(RecordKind::kRegion, "rg_b", "{}").ok());
  ASSERT_TRUE(store->PutMap("rg_a/1", "rg_a", "x").ok());
  ASSERT_TRUE(store->PutMap("rg_b/1", "rg_b", "y").ok());
  ASSERT_TRUE(store->Delete(RecordKind::kRegion, "rg_a").ok());
  EXPECT_EQ(store->Get(RecordKind::kRegion, "rg_a").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store->Get(RecordKind::kRegion, "rg_a").status().message(), "region rg_a not found");
  EXPECT_FALSE(store->GetMap("rg_a/1")->has_value());
  EXPECT_TRUE(store->GetMap("rg_b/1")->has_value());
  EXPECT_EQ(*store->CountMaps(), 1);
  EXPECT_EQ(store->Delete(RecordKind::kRegion, "rg_a").code(), absl::StatusCode::kNotFound);
  // A map whose region went during its build is not stored (no orphan row).
  absl::Status orphan = store->PutMap("rg_a/2", "rg_a", "z");
  EXPECT_EQ(orphan.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(orphan.message(), "region rg_a was deleted while its map was built");
  EXPECT_EQ(*store->CountMaps(), 1);
}

TEST_P(StoreTest, ARegionKeepsItsNewestMaps) {
  std::unique_ptr<Store> store = Fresh("evict");
  ASSERT_TRUE(store->Put(RecordKind::kRegion, "rg_a", "{}").ok());
  ASSERT_TRUE(store->Put(RecordKind::kRegion, "rg_b", "{}").ok());
  ASSERT_TRUE(store->PutMap("rg_b/1", "rg_b", "b").ok());
  for (int i = 0; i < Store::kMapsPerRegion + 3; ++i) {
    ASSERT_TRUE(store->PutMap("rg_a/" + std::to_string(i), "rg_a", "x").ok());
    std::this_thread::sleep_for(std::chrono::milliseconds(2));  // distinct creation times
  }
  EXPECT_EQ(*store->CountMaps(), Store::kMapsPerRegion + 1);
  EXPECT_FALSE(store->GetMap("rg_a/0")->has_value());  // the oldest went
  EXPECT_TRUE(store->GetMap("rg_a/" + std::to_string(Store::kMapsPerRegion + 2))->has_value());
  EXPECT_TRUE(store->GetMap("rg_b/1")->has_value());  // other regions' maps stay
}

TEST_P(StoreTest, RefusesBadIds) {
  std::unique_ptr<Store> store = Fresh("ids");
  EXPECT_EQ(store->Put(RecordKind::kRegion, "", "{}").message(), "region id: must be 1 to 128 bytes, got 0");
  EXPECT_EQ(store->Put(RecordKind::kDensity, std::string(129, 'x'), "{}").code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(store->Put(RecordKind::kSession, std::string("a\0b", 3), "{}").message(),
            "session id: must not contain NUL");
  EXPECT_EQ(store->Get(RecordKind::kSession, std::string("a\0b", 3)).status().code(), absl::StatusCode::kNotFound);
}

TEST_P(StoreTest, IdsSortBytewiseAndNamespacesSeparateTenants) {
  std::unique_ptr<Store> store = Fresh("order");
  // UTF-8 bytes: 'B' 0x42 < 'Z' 0x5a < '_' 0x5f < 'a' 0x61 < 0xc3 (e acute); a locale's collation
  // would put "a" before "B" and PostgreSQL's pages would differ from SQLite's.
  for (const char* id : {"a", "\xc3\xa9", "Z", "_x", "B"}) ASSERT_TRUE(store->Put(RecordKind::kRegion, id, "{}").ok());
  absl::StatusOr<StoredPage> page = store->List(RecordKind::kRegion, "", 10);
  ASSERT_TRUE(page.ok()) << page.status();
  std::vector<std::string> ids;
  for (const StoredRecord& r : page->records) ids.push_back(r.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"B", "Z", "_x", "a", "\xc3\xa9"}));

  for (const char* id : {"acme:r1", "acme:sub:r2", "acmex:r3", "r4"}) {
    ASSERT_TRUE(store->Put(RecordKind::kDensity, id, "{}").ok());
  }
  auto ids_in = [&](const std::string& ns) {
    std::vector<std::string> out;
    absl::StatusOr<StoredPage> p = store->List(RecordKind::kDensity, "", 10, ns);
    EXPECT_TRUE(p.ok()) << p.status();
    if (p.ok()) {
      for (const StoredRecord& r : p->records) out.push_back(r.id);
    }
    return out;
  };
  EXPECT_EQ(ids_in("acme:"), (std::vector<std::string>{"acme:r1"}));
  EXPECT_EQ(ids_in(""), (std::vector<std::string>{"r4"}));
  EXPECT_EQ(ids_in("acmex:"), (std::vector<std::string>{"acmex:r3"}));
}

TEST_P(StoreTest, ConcurrentCallersLoseNothing) {
  std::unique_ptr<Store> store = Fresh("concurrent");
  ASSERT_TRUE(store->Put(RecordKind::kRegion, "rg", "{}").ok());
  constexpr int kThreads = 8, kEach = 40;  // more threads than PostgreSQL's pool has connections
  std::atomic<int> failures{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < kEach; ++i) {
        const std::string id = "ss_" + std::to_string(t) + "_" + std::to_string(i);
        if (!store->Put(RecordKind::kSession, id, id).ok()) ++failures;
        absl::StatusOr<StoredRecord> back = store->Get(RecordKind::kSession, id);
        if (!back.ok() || back->body != id) ++failures;
        if (i % 10 == 0 && !store->PutMap("rg/" + std::to_string(t), "rg", std::string(1000, 'm')).ok()) ++failures;
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(failures.load(), 0);
  std::set<std::string> seen;
  std::string after;
  do {
    absl::StatusOr<StoredPage> page = store->List(RecordKind::kSession, after, 100);
    ASSERT_TRUE(page.ok()) << page.status();
    for (const StoredRecord& r : page->records) seen.insert(r.id);
    after = page->next_after;
  } while (!after.empty());
  EXPECT_EQ(seen.size(), static_cast<size_t>(kThreads * kEach));
  EXPECT_EQ(*store->CountMaps(), Store::kMapsPerRegion);
}

TEST_P(StoreTest, AppliesItsMigrationsOnceAndRefusesANewerSchema) {
  {
    std::unique_ptr<Store> store = Fresh("migrations");
    ASSERT_TRUE(store->Put(RecordKind::kRegion, "rg_kept", "{}").ok());
    EXPECT_EQ(*store->SchemaVersion(), Store::kSchemaVersion);
  }
  // Servers starting together: each opens the store, one applies what is missing.
  std::vector<std::thread> starts;
  std::atomic<int> opened{0};
  for (int i = 0; i < 3; ++i) {
    starts.emplace_back([&] {
      if (Store::Open(location_).ok()) ++opened;
    });
  }
  for (std::thread& t : starts) t.join();
  EXPECT_EQ(opened.load(), 3);
  EXPECT_EQ(QueryBeside(GetParam(), location_, "SELECT COUNT(*) FROM schema_migrations"),
            std::to_string(Store::kSchemaVersion));
  // A database a newer server migrated: this one must not write into a layout it does not know.
  QueryBeside(GetParam(), location_,
              "INSERT INTO schema_migrations (version, name, applied) VALUES (999, 'future', 0)");
  absl::StatusOr<std::unique_ptr<Store>> older = Store::Open(location_);
  ASSERT_FALSE(older.ok());
  EXPECT_EQ(older.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(older.status().message(), "store: the database's schema is version 999, newer than this server's " +
                                          std::to_string(Store::kSchemaVersion) + "; run a newer covplan-server");
  QueryBeside(GetParam(), location_, "DELETE FROM schema_migrations WHERE version = 999");
  std::unique_ptr<Store> store = Reopen();
  ASSERT_NE(store, nullptr);
  EXPECT_TRUE(store->Get(RecordKind::kRegion, "rg_kept").ok());  // nothing was lost on the way
}

TEST_P(StoreTest, ALeaseHasOneOwnerUntilItExpiresOrIsReleased) {
  std::unique_ptr<Store> store = Fresh("leases");
  using Ids = std::vector<std::string>;
  ASSERT_TRUE(store->Put(RecordKind::kSession, "ss_a", "{}").ok());
  ASSERT_TRUE(store->Put(RecordKind::kSession, "ss_b", "{}").ok());
  EXPECT_EQ(*store->UnownedSessions(10), (Ids{"ss_a", "ss_b"}));
  EXPECT_TRUE(*store->ClaimLease("ss_a", "one", 500));
  EXPECT_FALSE(*store->ClaimLease("ss_a", "two", 500));
  EXPECT_TRUE(*store->ClaimLease("ss_a", "one", 500));  // its own again: extended
  EXPECT_EQ(*store->UnownedSessions(10), (Ids{"ss_b"}));
  EXPECT_EQ(*store->RenewLeases("one", 500), (Ids{"ss_a"}));
  EXPECT_EQ(*store->RenewLeases("two", 500), Ids{});
  // The owner stops renewing (it died): the lease runs out (polled: the event is the store's
  // clock passing the expiry, not ours) and another server takes it.
  const auto renewed = std::chrono::steady_clock::now();
  while (*store->UnownedSessions(10) != Ids{"ss_a", "ss_b"} &&
         std::chrono::steady_clock::now() - renewed < std::chrono::seconds(10)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_GE(std::chrono::steady_clock::now() - renewed, std::chrono::milliseconds(400)) << "expired early";
  EXPECT_EQ(*store->UnownedSessions(10), (Ids{"ss_a", "ss_b"}));
  EXPECT_TRUE(*store->ClaimLease("ss_a", "two", 60000));
  EXPECT_EQ(*store->RenewLeases("one", 500), Ids{});     // the old owner learns it lost the session
  EXPECT_TRUE(store->ReleaseLease("ss_a", "one").ok());  // not its lease: nothing changes
  EXPECT_FALSE(*store->ClaimLease("ss_a", "three", 60000));
  EXPECT_TRUE(store->ReleaseLease("ss_a", "two").ok());  // a drain hands it over at once
  EXPECT_TRUE(*store->ClaimLease("ss_a", "three", 60000));
  EXPECT_EQ(*store->UnownedSessions(10), (Ids{"ss_b"}));
  // Only the holder's records are stored.
  EXPECT_TRUE(store->PutLeased("ss_a", "three's", "three").ok());
  absl::Status stale = store->PutLeased("ss_a", "two's", "two");
  EXPECT_EQ(stale.code(), absl::StatusCode::kFailedPrecondition) << stale;
  EXPECT_EQ(store->Get(RecordKind::kSession, "ss_a")->body, "three's");
  ASSERT_TRUE(store->Delete(RecordKind::kSession, "ss_a").ok());  // its lease goes with it
  EXPECT_EQ(*store->RenewLeases("three", 60000), Ids{});
  // The old holder saving late (its saver had not heard yet) does not bring it back.
  EXPECT_EQ(store->PutLeased("ss_a", "late", "three").code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(store->Get(RecordKind::kSession, "ss_a").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(*store->UnownedSessions(10), (Ids{"ss_b"}));
}

TEST(SqliteStore, RefusesAnUnusableDirectory) {
  const std::string file = ::testing::TempDir() + "/covplan_store_plain_file";
  { std::ofstream(file) << "not a directory"; }
  absl::StatusOr<std::unique_ptr<Store>> bad = Store::Open(file + "/sub");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message().rfind("data_dir: cannot create", 0), 0u) << bad.status();
}

// A file written before the schema was versioned (no schema_migrations table) is adopted with
// its records.
TEST(SqliteStore, AdoptsAFileFromBeforeMigrations) {
  const std::string dir = FreshDir("premigration");
  std::filesystem::create_directories(dir);
  QueryBeside("sqlite", dir,
              "CREATE TABLE regions (id TEXT PRIMARY KEY, body TEXT NOT NULL, created INTEGER NOT NULL);"
              "CREATE TABLE densities (id TEXT PRIMARY KEY, body TEXT NOT NULL, created INTEGER NOT NULL);"
              "CREATE TABLE sessions (id TEXT PRIMARY KEY, body TEXT NOT NULL, created INTEGER NOT NULL);"
              "CREATE TABLE maps (key TEXT PRIMARY KEY, region_id TEXT NOT NULL, bytes BLOB NOT NULL, "
              "created INTEGER NOT NULL);"
              "INSERT INTO regions VALUES ('rg_old', '{\"old\": true}', 7)");
  std::unique_ptr<Store> store = MustOpen(dir);
  ASSERT_NE(store, nullptr);
  EXPECT_EQ(*store->SchemaVersion(), Store::kSchemaVersion);
  absl::StatusOr<StoredRecord> old = store->Get(RecordKind::kRegion, "rg_old");
  ASSERT_TRUE(old.ok()) << old.status();
  EXPECT_EQ(old->body, R"({"old": true})");
  EXPECT_EQ(old->created_unix_ms, 7);
}

// The database restarting under the store (an upgrade, a failover): calls meanwhile fail
// UNAVAILABLE at once, and the store carries on with fresh connections once it is back.
TEST(PostgresStore, CarriesOnAfterTheDatabaseRestarts) {
  const std::string url = FreshLocation("postgresql", "restart");
  std::unique_ptr<Store> store = MustOpen(url);
  ASSERT_NE(store, nullptr);
  ASSERT_TRUE(store->Put(RecordKind::kRegion, "rg_1", "{}").ok());
  ASSERT_TRUE(SharedPostgres().Stop().ok());
  const auto t0 = std::chrono::steady_clock::now();
  absl::Status down = store->Put(RecordKind::kRegion, "rg_2", "{}");
  EXPECT_EQ(down.code(), absl::StatusCode::kUnavailable) << down;
  EXPECT_EQ(down.message().rfind("store: ", 0), 0u) << down;
  EXPECT_EQ(store->Get(RecordKind::kRegion, "rg_1").status().code(), absl::StatusCode::kUnavailable);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  ASSERT_TRUE(SharedPostgres().Restart().ok());
  absl::StatusOr<StoredRecord> back = store->Get(RecordKind::kRegion, "rg_1");
  EXPECT_TRUE(back.ok()) << back.status();
  EXPECT_TRUE(store->Put(RecordKind::kRegion, "rg_2", "{}").ok());
  EXPECT_EQ(store->List(RecordKind::kRegion, "", 10)->records.size(), 2u);
}

// Two servers on one database: while one builds a map, the other waits (cancellably); a
// different map is not held up.
TEST(PostgresStore, AMapBuildLockIsHeldByOneServerAtATime) {
  const std::string url = FreshLocation("postgresql", "buildlock");
  std::unique_ptr<Store> a = MustOpen(url), b = MustOpen(url);
  ASSERT_TRUE(a && b);
  absl::StatusOr<std::unique_ptr<StoreLock>> held = a->LockMapBuild("rg/3000", nullptr);
  ASSERT_TRUE(held.ok()) << held.status();
  std::atomic<bool> b_has_it{false};
  std::thread waiter([&] {
    absl::StatusOr<std::unique_ptr<StoreLock>> mine = b->LockMapBuild("rg/3000", nullptr);
    EXPECT_TRUE(mine.ok()) << mine.status();
    b_has_it = true;
  });
  absl::StatusOr<std::unique_ptr<StoreLock>> other = b->LockMapBuild("rg/6000", nullptr);
  EXPECT_TRUE(other.ok()) << other.status();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_FALSE(b_has_it.load());
  // A waiter whose callers left gives up.
  std::atomic<int> asked{0};
  absl::StatusOr<std::unique_ptr<StoreLock>> given_up = b->LockMapBuild("rg/3000", [&] { return ++asked >= 3; });
  EXPECT_EQ(given_up.status().code(), absl::StatusCode::kCancelled);
  const auto released = std::chrono::steady_clock::now();
  held->reset();
  waiter.join();
  EXPECT_TRUE(b_has_it.load());
  EXPECT_LT(std::chrono::steady_clock::now() - released, std::chrono::seconds(1));
}

TEST(PostgresStore, ABadOrUnreachableUrlSaysSoWithoutItsPassword) {
  absl::StatusOr<std::unique_ptr<Store>> bad = Store::Open("postgresql://covplan:s3cret@127.0.0.1/x?nosuchoption=1");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument) << bad.status();
  EXPECT_EQ(bad.status().message().find("s3cret"), std::string::npos) << bad.status();
  EXPECT_NE(bad.status().message().find("nosuchoption"), std::string::npos) << bad.status();
  // A port nothing listens on (the test's own server, stopped for the moment, would do too).
  absl::StatusOr<std::unique_ptr<Store>> down =
      Store::Open("postgresql://covplan:s3cret@127.0.0.1:1/x?connect_timeout=2");
  ASSERT_FALSE(down.ok());
  EXPECT_EQ(down.status().code(), absl::StatusCode::kUnavailable) << down.status();
  EXPECT_EQ(down.status().message().find("s3cret"), std::string::npos) << down.status();
  EXPECT_NE(down.status().message().find("postgresql://covplan@127.0.0.1:1/x"), std::string::npos) << down.status();
}

}  // namespace
}  // namespace covplan
