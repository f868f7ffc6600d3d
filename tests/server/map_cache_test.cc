#include "covplan/server/map_cache.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <future>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "testing/maps.h"
#include "testing/regions.h"

namespace covplan {
namespace {

MapCache::MapPtr Build(int vertices) { return testing::MustMap(testing::SquareFrame(0.5), vertices); }

// Waits, without sleeping, until `done` holds or `seconds` have passed; whether it holds.
template <typename Done>
bool WaitFor(Done done, double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::yield();
  }
  return true;
}

// Single flight, shown by its events rather than by timing: the first load is held until the
// test lets it go, and before that every other request for the key has arrived (counted as a miss)
// and a request for another key has been served. A memo that loads under its lock fails the
// first (the other requests cannot arrive) and the second; one that loads outside any flight runs
// the loader once per request.
TEST(MapCache, ConcurrentRequestsForOneKeyBuildOnce) {
  MapCache cache(1 << 30);
  std::atomic<int> builds{0};
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  std::vector<std::thread> threads;
  std::vector<MapCache::MapPtr> got(8);
  std::vector<char> hits(8, 0);
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&, t] {
      bool hit = false;
      absl::StatusOr<MapCache::MapPtr> map = cache.GetOrLoad(
          "frame",
          [&]() -> absl::StatusOr<MapCache::MapPtr> {
            ++builds;
            released.wait();
            return Build(300);
          },
          &hit);
      if (map.ok()) got[t] = *map;
      hits[t] = hit;
    });
  }
  const bool all_arrived = WaitFor([&] { return cache.stats().misses == 8; }, 60);
  EXPECT_TRUE(all_arrived) << cache.stats().misses << " of 8 requests arrived while the first load ran";
  // Another key is served while the first key's load is in flight.
  std::future<bool> other = std::async(std::launch::async, [&] {
    return cache.GetOrLoad("other", [] { return absl::StatusOr<MapCache::MapPtr>(Build(100)); }).ok();
  });
  const bool other_served = other.wait_for(std::chrono::seconds(60)) == std::future_status::ready;
  EXPECT_TRUE(other_served) << "a load of one key held up another key";
  EXPECT_EQ(builds.load(), 1);  // the others wait on the flight
  release.set_value();
  for (std::thread& t : threads) t.join();
  if (other_served) {
    EXPECT_TRUE(other.get());
  }
  EXPECT_EQ(builds.load(), 1);
  for (const MapCache::MapPtr& m : got) {
    ASSERT_NE(m, nullptr);
    EXPECT_EQ(m.get(), got[0].get());
  }
  EXPECT_EQ(std::count(hits.begin(), hits.end(), 1), 0);  // none was cached when it asked
  EXPECT_EQ(cache.stats().loads, 2);
  EXPECT_EQ(cache.stats().misses, 9);
  bool hit = false;
  ASSERT_TRUE(cache
                  .GetOrLoad(
                      "frame", [] { return absl::StatusOr<MapCache::MapPtr>(nullptr); }, &hit)
                  .ok());
  EXPECT_TRUE(hit);
}

TEST(MapCache, FailedLoadsReachEveryWaiterAndAreNotCached) {
  MapCache cache(1 << 30);
  int calls = 0;
  auto failing = [&]() -> absl::StatusOr<MapCache::MapPtr> {
    ++calls;
    return absl::InvalidArgumentError("geometry: bad");
  };
  EXPECT_EQ(cache.GetOrLoad("k", failing).status().message(), "geometry: bad");
  EXPECT_EQ(cache.GetOrLoad("k", failing).status().message(), "geometry: bad");
  EXPECT_EQ(calls, 2);
  EXPECT_EQ(cache.stats().entries, 0);
}

TEST(MapCache, EvictsTheLeastRecentlyUsedUnderTheBudget) {
  const MapCache::MapPtr a = Build(1000), b = Build(1200), c = Build(1400);
  const size_t budget = MapCache::MapBytes(*a) + MapCache::MapBytes(*b) + MapCache::MapBytes(*c) / 2;
  MapCache cache(budget);
  auto give = [](MapCache::MapPtr m) { return [m] { return absl::StatusOr<MapCache::MapPtr>(m); }; };
  ASSERT_TRUE(cache.GetOrLoad("a", give(a)).ok());
  ASSERT_TRUE(cache.GetOrLoad("b", give(b)).ok());
  bool hit = false;
  ASSERT_TRUE(cache.GetOrLoad("a", give(a), &hit).ok());  // a is now the most recent
  EXPECT_TRUE(hit);
  ASSERT_TRUE(cache.GetOrLoad("c", give(c)).ok());  // over budget: b goes
  EXPECT_EQ(cache.stats().evictions, 1);
  EXPECT_LE(cache.stats().bytes, budget);
  ASSERT_TRUE(cache.GetOrLoad("a", give(a), &hit).ok());
  EXPECT_TRUE(hit);
  ASSERT_TRUE(cache.GetOrLoad("b", give(b), &hit).ok());
  EXPECT_FALSE(hit);
  cache.Erase("b");
  EXPECT_EQ(cache.stats().entries, 1);
}

TEST(MapCache, SizeEstimateGrowsWithTheMesh) {
  EXPECT_LT(MapCache::MapBytes(*Build(1000)), MapCache::MapBytes(*Build(4000)));
}

}  // namespace
}  // namespace covplan
