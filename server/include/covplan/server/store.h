// The server's database: regions, densities, built maps and session definitions, so a restart
// rebuilds nothing and loses nothing that was acknowledged. Two backends behind one interface:
// the embedded SQLite file under the data directory (the default, one server), and PostgreSQL
// (several servers sharing one store). Every Put is durable when it returns OK. Thread-safe.
// The schema is versioned: Open applies the migrations the database lacks, once, whichever
// servers start at the same time, and refuses a database newer than this build.
//
//   absl::StatusOr<std::unique_ptr<Store>> store = Store::Open("/var/lib/covplan");
//   absl::StatusOr<std::unique_ptr<Store>> shared = Store::Open("postgresql://covplan@db/covplan");
//   absl::Status s = (*store)->Put(RecordKind::kRegion, id, geojson);
#ifndef COVPLAN_SERVER_STORE_H_
#define COVPLAN_SERVER_STORE_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace covplan {

struct StoredRecord {
  std::string id;
  std::string body;             // the record's text (GeoJSON for regions, JSON otherwise)
  int64_t created_unix_ms = 0;  // set by the store on first insertion
};

// A page of records in id order (bytewise), and the id to continue after ("" on the last page).
struct StoredPage {
  std::vector<StoredRecord> records;
  std::string next_after;
};

// The record kinds, one table each.
enum class RecordKind { kRegion, kDensity, kSession };

// Held while this server builds one map: other servers on the same store wait for it (and then
// load the map this one stored). Released when destroyed.
class StoreLock {
 public:
  virtual ~StoreLock() = default;
};

class Store {
 public:
  // location  a postgresql:// (or postgres://) URL, or else a data directory: the embedded store,
  //           data_dir/covplan.sqlite3, created with the directory when missing.
  // InvalidArgument for an unusable directory or URL, Unavailable when the database cannot be
  // reached, FailedPrecondition for a schema newer than this build's.
  static absl::StatusOr<std::unique_ptr<Store>> Open(const std::string& location);
  // Whether `location` names a PostgreSQL database rather than a data directory.
  static bool IsPostgresUrl(const std::string& location);
  virtual ~Store() = default;

  // Inserts or replaces (keeping the first created time). Ids are 1 to 128 bytes without NUL.
  virtual absl::Status Put(RecordKind kind, const std::string& id, const std::string& body) = 0;
  // NotFound "<kind> <id> not found".
  virtual absl::StatusOr<StoredRecord> Get(RecordKind kind, const std::string& id) const = 0;
  // Records with id > after, at most `limit` (1 to 1000), in id order. With `ns`, only the ids of
  // that namespace: "<ns>" followed by no further ':' ("" for the default tenant's plain ids,
  // "acme:" for tenant acme's); without, every record.
  virtual absl::StatusOr<StoredPage> List(RecordKind kind, const std::string& after, int limit,
                                          const std::optional<std::string>& ns = std::nullopt) const = 0;
  // NotFound when absent. Deleting a region deletes its maps too, a session its lease.
  virtual absl::Status Delete(RecordKind kind, const std::string& id) = 0;

  // Serialized maps (AnnulusMap::Serialize), keyed by the cache key (region + mesh options).
  // NotFound when the region (its store key) is gone: no map outlives its region. A region keeps
  // its kMapsPerRegion newest maps; storing another evicts its oldest.
  static constexpr int kMapsPerRegion = 4;
  virtual absl::Status PutMap(const std::string& key, const std::string& region_id, const std::string& bytes) = 0;
  // nullopt when absent.
  virtual absl::StatusOr<std::optional<std::string>> GetMap(const std::string& key) const = 0;
  virtual absl::StatusOr<int> CountMaps() const = 0;

  // The right to build map `key` among every server sharing this store: waits while another
  // server holds it, asking `should_stop` (Cancelled when it says so) about every 50 ms. One
  // process must not ask twice for one key at once (the map cache builds each key once). The
  // embedded store has one server, so its lock is immediate.
  virtual absl::StatusOr<std::unique_ptr<StoreLock>> LockMapBuild(const std::string& key,
                                                                  const std::function<bool()>& should_stop) = 0;

  // Session ownership among the servers of one store: a lease names its owner (a server) and
  // expires unless the owner renews it, so that another server takes over the session of one that
  // died or drained. Times are the database's clock (PostgreSQL) or this machine's (SQLite).
  // Whether several servers may use this store (PostgreSQL); the embedded file has one server.
  virtual bool Shared() const = 0;
  // Takes session `id` for `owner` for ttl_ms when nobody holds it, its lease expired, or `owner`
  // holds it already; whether `owner` holds it now.
  virtual absl::StatusOr<bool> ClaimLease(const std::string& id, const std::string& owner, int ttl_ms) = 0;
  // Extends every lease `owner` holds by ttl_ms from now; the ids of those sessions (one taken
  // over by another server, or deleted, is no longer among them).
  virtual absl::StatusOr<std::vector<std::string>> RenewLeases(const std::string& owner, int ttl_ms) = 0;
  // Put of session `id`'s record only while `owner` holds its lease; FailedPrecondition when it
  // does not (the session was deleted, or another server took it over).
  virtual absl::Status PutLeased(const std::string& id, const std::string& body, const std::string& owner) = 0;
  // Gives the lease up, when `owner` holds it (a drain hands its sessions over at once).
  virtual absl::Status ReleaseLease(const std::string& id, const std::string& owner) = 0;
  // Stored sessions nobody holds (no lease, or an expired one), in id order, at most `limit`.
  virtual absl::StatusOr<std::vector<std::string>> UnownedSessions(int limit) const = 0;

  // The newest schema migration applied (kSchemaVersion once Open returned).
  static constexpr int kSchemaVersion = 2;
  virtual absl::StatusOr<int> SchemaVersion() const = 0;
  // Where the data is, for logs: the SQLite file's path, or the URL without its password.
  virtual std::string Describe() const = 0;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_STORE_H_
