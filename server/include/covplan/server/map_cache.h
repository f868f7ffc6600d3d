// The server's in-memory cache of built annulus maps: at most one build per key however many
// requests ask at once (single flight: the others wait for the first one's result), and a memory
// budget kept by evicting the least recently used maps. What a miss does (load from the store,
// else build and persist) is the loader's business, so the cache knows nothing of SQLite.
//
//   MapCache cache(512 << 20);
//   absl::StatusOr<std::shared_ptr<const AnnulusMap>> map =
//       cache.GetOrLoad(key, [&] { return LoadOrBuild(key); });
#ifndef COVPLAN_SERVER_MAP_CACHE_H_
#define COVPLAN_SERVER_MAP_CACHE_H_

#include <cstddef>
#include <cstdint>
#include <functional>
#include <list>
#include <memory>
#include <string>
#include <unordered_map>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "covplan/conformal/annulus_map.h"
#include "covplan/sync/mutex.h"

namespace covplan {

class MapCache {
 public:
  using MapPtr = std::shared_ptr<const AnnulusMap>;
  using Loader = std::function<absl::StatusOr<MapPtr>()>;

  // budget_bytes  the most the cached maps may hold (estimated by MapBytes); the newest map is
  //               kept even when it alone exceeds the budget.
  explicit MapCache(size_t budget_bytes);

  // The cached map for `key`, or the loader's result. Concurrent calls for one key run the loader
  // once; a failed load is returned to every waiter and not cached. `hit`, when given, tells
  // whether the map was already cached.
  absl::StatusOr<MapPtr> GetOrLoad(const std::string& key, const Loader& load, bool* hit = nullptr);
  // Drops `key` (the region was deleted); waiters of a build in flight still get its result.
  void Erase(const std::string& key);
  // Drops every key that starts with `prefix` (all mesh sizes of one region).
  void ErasePrefix(const std::string& prefix);

  struct Stats {
    int64_t hits = 0, misses = 0, loads = 0, evictions = 0;
    size_t bytes = 0;
    int entries = 0;
  };
  Stats stats() const;

  // Estimated resident size of a map: its mesh in both coordinate systems, the point index and,
  // when held, the factorisation (about 48 bytes per vertex for the nonzeros of L).
  static size_t MapBytes(const AnnulusMap& map);

 private:
  struct Flight;
  struct Entry {
    MapPtr map;
    size_t bytes = 0;
    std::list<std::string>::iterator lru;
  };
  void Insert(const std::string& key, MapPtr map) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const size_t budget_;
  mutable Mutex mu_;
  std::list<std::string> lru_ ABSL_GUARDED_BY(mu_);  // most recently used first
  std::unordered_map<std::string, Entry> entries_ ABSL_GUARDED_BY(mu_);
  std::unordered_map<std::string, std::shared_ptr<Flight>> flights_ ABSL_GUARDED_BY(mu_);
  Stats stats_ ABSL_GUARDED_BY(mu_);
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_MAP_CACHE_H_
