#include "covplan/server/map_cache.h"

#include <optional>

namespace covplan {

// One load in flight for a key; the callers that want the same key wait for its result. Its
// fields are guarded by the cache's mu_.
struct MapCache::Flight {
  bool done = false;
  std::optional<absl::StatusOr<MapPtr>> result;
};

MapCache::MapCache(size_t budget_bytes) : budget_(budget_bytes) {}

size_t MapCache::MapBytes(const AnnulusMap& map) {
  const size_t v = static_cast<size_t>(map.stats().vertices), f = static_cast<size_t>(map.stats().triangles);
  // World and annulus positions (2 x 16 B per vertex), faces (12 B), rectangle corners (48 B per
  // face), the grid index (about 16 B per face), and the factorisation when it is held.
  size_t bytes = 32 * v + (12 + 48 + 16) * f;
  if (map.has_factorization()) bytes += 48 * v;
  return bytes;
}

absl::StatusOr<MapCache::MapPtr> MapCache::GetOrLoad(const std::string& key, const Loader& load, bool* hit) {
  std::shared_ptr<Flight> flight;
  bool leader = false;
  {
    MutexLock lock(&mu_);
    if (auto it = entries_.find(key); it != entries_.end()) {
      lru_.splice(lru_.begin(), lru_, it->second.lru);
      ++stats_.hits;
      if (hit) *hit = true;
      return it->second.map;
    }
    ++stats_.misses;
    if (hit) *hit = false;
    auto [it, inserted] = flights_.try_emplace(key);
    if (inserted) it->second = std::make_shared<Flight>();
    flight = it->second;
    leader = inserted;
    if (!leader) {
      // Waits for the leader (mu_ is released while waiting).
      mu_.Await([&flight]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return flight->done; });
      return *flight->result;
    }
  }
  // The leader loads outside the lock: other keys proceed meanwhile.
  absl::StatusOr<MapPtr> result = load();
  MutexLock lock(&mu_);
  ++stats_.loads;
  if (result.ok() && *result) Insert(key, *result);
  flight->result = result;
  flight->done = true;
  flights_.erase(key);
  return result;
}

void MapCache::Insert(const std::string& key, MapPtr map) {
  const size_t bytes = MapBytes(*map);
  if (auto it = entries_.find(key); it != entries_.end()) {
    stats_.bytes -= it->second.bytes;
    lru_.erase(it->second.lru);
    entries_.erase(it);
  }
  lru_.push_front(key);
  entries_[key] = Entry{std::move(map), bytes, lru_.begin()};
  stats_.bytes += bytes;
  while (stats_.bytes > budget_ && lru_.size() > 1) {
    const std::string& victim = lru_.back();
    auto it = entries_.find(victim);
    stats_.bytes -= it->second.bytes;
    entries_.erase(it);
    lru_.pop_back();
    ++stats_.evictions;
  }
}

void MapCache::ErasePrefix(const std::string& prefix) {
  MutexLock lock(&mu_);
  for (auto it = entries_.begin(); it != entries_.end();) {
    if (it->first.rfind(prefix, 0) != 0) {
      ++it;
      continue;
    }
    stats_.bytes -= it->second.bytes;
    lru_.erase(it->second.lru);
    it = entries_.erase(it);
  }
}

void MapCache::Erase(const std::string& key) {
  MutexLock lock(&mu_);
  auto it = entries_.find(key);
  if (it == entries_.end()) return;
  stats_.bytes -= it->second.bytes;
  lru_.erase(it->second.lru);
  entries_.erase(it);
}

MapCache::Stats MapCache::stats() const {
  MutexLock lock(&mu_);
  Stats s = stats_;
  s.entries = static_cast<int>(entries_.size());
  return s;
}

}  // namespace covplan
