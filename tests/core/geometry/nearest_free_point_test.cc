// NearestFreePoint: points inside stay, points outside the fence or inside the obstacle go to
// the nearest boundary point and just inside, whatever the corner.
#include "covplan/geometry/nearest_free_point.h"

#include <random>

#include <gtest/gtest.h>

#include "testing/regions.h"

namespace covplan {
namespace {

TEST(NearestFreePoint, InsideStaysAndOutsideGoesToTheNearestBoundaryPoint) {
  const Region yard = testing::Yard();
  const FreePoint inside = NearestFreePoint(yard, {10, 10}, 1e-6);
  EXPECT_FALSE(inside.moved);
  EXPECT_EQ(inside.distance, 0);
  EXPECT_EQ(inside.point, Eigen::Vector2d(10, 10));
  // 5 cm beyond the south fence, 5 cm inside the building's west wall (x = 35, y 26 to 34).
  const FreePoint fence = NearestFreePoint(yard, {60, -0.05}, 1e-6);
  EXPECT_TRUE(fence.moved);
  EXPECT_NEAR(fence.distance, 0.05, 1e-12);
  EXPECT_NEAR(fence.point.x(), 60, 1e-12);
  EXPECT_NEAR(fence.point.y(), 1e-6, 1e-12);
  const FreePoint wall = NearestFreePoint(yard, {35.05, 30}, 1e-6);
  EXPECT_NEAR(wall.distance, 0.05, 1e-12);
  EXPECT_NEAR(wall.point.x(), 35 - 1e-6, 1e-12);
  EXPECT_TRUE(testing::InsideRegion(yard, wall.point));
}

TEST(NearestFreePoint, EveryOutsidePointLandsInsideAtItsDistance) {
  const Region yard = testing::Yard();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> x(-20, 140), y(-20, 90);
  int outside = 0;
  for (int k = 0; k < 20000; ++k) {
    const Eigen::Vector2d p(x(rng), y(rng));
    const FreePoint q = NearestFreePoint(yard, p, 1e-6);
    ASSERT_TRUE(testing::InsideRegion(yard, q.point)) << p.transpose();
    if (!q.moved) continue;
    ++outside;
    // Independent check: the distance to the nearer ring is the distance reported, and the
    // point moved that far (plus the inset).
    const double d = PointInRing(yard.outer, p) ? DistanceToRing(yard.hole, p) : DistanceToRing(yard.outer, p);
    EXPECT_NEAR(q.distance, d, 1e-9);
    EXPECT_NEAR((q.point - p).norm(), d, 1.01e-6);
  }
  EXPECT_GT(outside, 5000);
}

}  // namespace
}  // namespace covplan
