#include "covplan/server/store.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>

namespace covplan {
namespace {

std::string FreshDir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/covplan_store_" + name;
  std::filesystem::remove_all(dir);
  return dir;
}

std::unique_ptr<Store> MustOpen(const std::string& dir) {
  absl::StatusOr<std::unique_ptr<Store>> store = Store::Open(dir);
  EXPECT_TRUE(store.ok()) << store.status();
  return std::move(*store);
}

TEST(Store, RecordsSurviveAReopen) {
  const std::string dir = FreshDir("reopen");
  {
    std::unique_ptr<Store> store = MustOpen(dir);
    ASSERT_TRUE(store->Put(RecordKind::kRegion, "rg_1", R"({"type": "Polygon"})").ok());
    ASSERT_TRUE(store->Put(RecordKind::kDensity, "dn_1", R"({"type": "uniform"})").ok());
    ASSERT_TRUE(store->PutMap("rg_1/20000", "rg_1", std::string("\0bin\xff", 5)).ok());
  }
  std::unique_ptr<Store> store = MustOpen(dir);
  absl::StatusOr<StoredRecord> region = store->Get(RecordKind::kRegion, "rg_1");
  ASSERT_TRUE(region.ok()) << region.status();
  EXPECT_EQ(region->body, R"({"type": "Polygon"})");
  EXPECT_GT(region->created_unix_ms, 0);
  EXPECT_EQ(store->Get(RecordKind::kDensity, "dn_1")->body, R"({"type": "uniform"})");
  absl::StatusOr<std::optional<std::string>> map = store->GetMap("rg_1/20000");
  ASSERT_TRUE(map.ok() && map->has_value());
  EXPECT_EQ(**map, std::string("\0bin\xff", 5));  // binary-safe
}

TEST(Store, PutReplacesTheBodyAndKeepsTheCreatedTime) {
  std::unique_ptr<Store> store = MustOpen(FreshDir("replace"));
  ASSERT_TRUE(store->Put(RecordKind::kSession, "ss_1", "a").ok());
  const int64_t created = store->Get(RecordKind::kSession, "ss_1")->created_unix_ms;
  ASSERT_TRUE(store->Put(RecordKind::kSession, "ss_1", "b").ok());
  EXPECT_EQ(store->Get(RecordKind::kSession, "ss_1")->body, "b");
  EXPECT_EQ(store->Get(RecordKind::kSession, "ss_1")->created_unix_ms, created);
}

TEST(Store, ListsInPages) {
  std::unique_ptr<Store> store = MustOpen(FreshDir("pages"));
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

TEST(Store, DeletingARegionDeletesItsMapsOnly) {
  std::unique_ptr<Store> store = MustOpen(FreshDir("delete"));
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

TEST(Store, ARegionKeepsItsNewestMaps) {
  std::unique_ptr<Store> store = MustOpen(FreshDir("evict"));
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
  EXPECT_TRUE(store->GetMap("rg_b/1")->has_value());   // other regions' maps stay
}

TEST(Store, RefusesBadIdsAndUnusableDirectories) {
  std::unique_ptr<Store> store = MustOpen(FreshDir("ids"));
  EXPECT_EQ(store->Put(RecordKind::kRegion, "", "{}").message(), "region id: must be 1 to 128 bytes, got 0");
  EXPECT_EQ(store->Put(RecordKind::kDensity, std::string(129, 'x'), "{}").code(), absl::StatusCode::kInvalidArgument);
  const std::string file = ::testing::TempDir() + "/covplan_store_plain_file";
  { std::ofstream(file) << "not a directory"; }
  absl::StatusOr<std::unique_ptr<Store>> bad = Store::Open(file + "/sub");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message().rfind("data_dir: cannot create", 0), 0u) << bad.status();
}

}  // namespace
}  // namespace covplan
