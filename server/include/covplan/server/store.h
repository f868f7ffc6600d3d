// The server's embedded database: regions, densities, built maps and session definitions in one
// SQLite file (WAL journal) under the data directory, so a restart rebuilds nothing and loses
// nothing that was acknowledged. Every Put is durable when it returns OK. Thread-safe: one
// connection behind a mutex (SQLite serialises writers anyway; reads are short).
//
//   absl::StatusOr<std::unique_ptr<Store>> store = Store::Open("/var/lib/covplan");
//   absl::Status s = (*store)->PutRegion({id, geojson});
#ifndef COVPLAN_SERVER_STORE_H_
#define COVPLAN_SERVER_STORE_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace covplan {

struct StoredRecord {
  std::string id;
  std::string body;            // the record's text (GeoJSON for regions, JSON otherwise)
  int64_t created_unix_ms = 0;  // set by the store on first insertion
};

// A page of records in id order, and the id to continue after ("" on the last page).
struct StoredPage {
  std::vector<StoredRecord> records;
  std::string next_after;
};

// The record kinds, one table each.
enum class RecordKind { kRegion, kDensity, kSession };

class Store {
 public:
  // Creates the directory and the database file (data_dir/covplan.sqlite3) when missing.
  static absl::StatusOr<std::unique_ptr<Store>> Open(const std::string& data_dir);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  // Inserts or replaces (keeping the first created time). Ids are non-empty, at most 128 bytes.
  absl::Status Put(RecordKind kind, const std::string& id, const std::string& body);
  // NotFound "<kind> <id> not found".
  absl::StatusOr<StoredRecord> Get(RecordKind kind, const std::string& id) const;
  // Records with id > after, at most `limit` (1 to 1000), in id order. With `ns`, only the ids of
  // that namespace: "<ns>" followed by no further ':' ("" for the default tenant's plain ids,
  // "acme:" for tenant acme's); without, every record.
  absl::StatusOr<StoredPage> List(RecordKind kind, const std::string& after, int limit,
                                  const std::optional<std::string>& ns = std::nullopt) const;
  // NotFound when absent. Deleting a region deletes its maps too.
  absl::Status Delete(RecordKind kind, const std::string& id);

  // Serialized maps (AnnulusMap::Serialize), keyed by the cache key (region + mesh options).
  // NotFound when the region (its store key) is gone: no map outlives its region. A region keeps
  // its kMapsPerRegion newest maps; storing another evicts its oldest.
  static constexpr int kMapsPerRegion = 4;
  absl::Status PutMap(const std::string& key, const std::string& region_id, const std::string& bytes);
  // nullopt when absent.
  absl::StatusOr<std::optional<std::string>> GetMap(const std::string& key) const;
  absl::StatusOr<int> CountMaps() const;

  const std::string& path() const { return path_; }

 private:
  struct Db;
  Store(std::string path, std::unique_ptr<Db> db);
  std::string path_;
  std::unique_ptr<Db> db_;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_STORE_H_
