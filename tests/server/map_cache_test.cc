#include "covplan/server/map_cache.h"

#include <atomic>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "testing/maps.h"
#include "testing/regions.h"

namespace covplan {
namespace {

MapCache::MapPtr Build(int vertices) { return testing::MustMap(testing::SquareFrame(0.5), vertices); }

TEST(MapCache, ConcurrentRequestsForOneKeyBuildOnce) {
  MapCache cache(1 << 30);
  std::atomic<int> builds{0};
  std::atomic<int> hits{0};
  std::vector<std::thread> threads;
  std::vector<MapCache::MapPtr> got(8);
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&, t] {
      bool hit = false;
      absl::StatusOr<MapCache::MapPtr> map = cache.GetOrLoad("frame", [&]() -> absl::StatusOr<MapCache::MapPtr> {
        ++builds;
        return Build(3000);
      }, &hit);
      ASSERT_TRUE(map.ok());
      got[t] = *map;
      if (hit) ++hits;
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(builds.load(), 1);
  for (const MapCache::MapPtr& m : got) EXPECT_EQ(m.get(), got[0].get());
  EXPECT_EQ(cache.stats().loads, 1);
  EXPECT_EQ(cache.stats().hits + cache.stats().misses, 8);
  bool hit = false;
  ASSERT_TRUE(cache.GetOrLoad("frame", [] { return absl::StatusOr<MapCache::MapPtr>(nullptr); }, &hit).ok());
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
  ASSERT_TRUE(cache.GetOrLoad("c", give(c)).ok());        // over budget: b goes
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
