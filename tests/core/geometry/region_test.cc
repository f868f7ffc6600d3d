#include "covplan/geometry/region.h"

#include <gtest/gtest.h>

#include "testing/regions.h"

namespace covplan {
namespace {

using testing::Points;
using testing::SquarePoints;

std::string ErrorOf(const std::vector<Points>& rings, const std::vector<std::string>& names = {}) {
  absl::StatusOr<Region> region = MakeRegion(rings, names);
  EXPECT_FALSE(region.ok());
  EXPECT_EQ(region.status().code(), absl::StatusCode::kInvalidArgument);
  return std::string(region.status().message());
}

TEST(MakeRegion, NormalisesClosingPointRepeatsAndOrientation) {
  // Exterior clockwise with a closing point and a repeated vertex; hole counter-clockwise.
  Points outer = {{0, 0}, {0, 4}, {0, 4}, {4, 4}, {4, 0}, {0, 0}};
  Points hole = {{1, 1}, {2, 1}, {2, 2}, {1, 2}, {1, 1}};
  absl::StatusOr<Region> region = MakeRegion({outer, hole});
  ASSERT_TRUE(region.ok()) << region.status();
  EXPECT_EQ(region->outer.rows(), 4);
  EXPECT_EQ(region->hole.rows(), 4);
  EXPECT_GT(SignedArea(region->outer), 0);
  EXPECT_LT(SignedArea(region->hole), 0);
  EXPECT_DOUBLE_EQ(RegionArea(*region), 15.0);
}

TEST(MakeRegion, RejectsFewerThanThreeDistinctPoints) {
  EXPECT_NE(ErrorOf({{{0, 0}, {1, 0}, {1, 0}, {0, 0}}, SquarePoints(0.1)}).find("fewer than 3 distinct points"),
            std::string::npos);
}

TEST(MakeRegion, RejectsNonFiniteCoordinates) {
  Points outer = SquarePoints(1);
  outer[2].x() = std::numeric_limits<double>::infinity();
  const std::string e = ErrorOf({outer, SquarePoints(0.5)});
  EXPECT_NE(e.find("exterior ring point 2 has a non-finite coordinate"), std::string::npos) << e;
}

TEST(MakeRegion, RejectsSelfIntersectingRing) {
  Points bowtie = {{-1, -1}, {2, 2}, {2, -1}, {-1, 1}};
  const std::string e = ErrorOf({bowtie, {{1.5, -0.5}, {1.8, -0.5}, {1.8, 0.0}}});
  EXPECT_NE(e.find("exterior ring intersects itself"), std::string::npos) << e;
}

TEST(MakeRegion, RejectsSelfTouchingRing) {
  // Vertex (0, 1) of the exterior lies on its own edge from (-2, 1) to (2, 1).
  Points outer = {{-2, -2}, {2, -2}, {2, 1}, {0, 1}, {1, 0}, {-1, 0}, {0, 1}, {-2, 1}};
  const std::string e = ErrorOf({outer, {{-1.5, -1.5}, {-1, -1.5}, {-1, -1}}});
  EXPECT_NE(e.find("exterior ring touches itself"), std::string::npos) << e;
}

TEST(MakeRegion, RejectsSpike) {
  Points outer = {{-1, -1}, {1, -1}, {1, 1}, {2, 1}, {1, 1}, {-1, 1}};
  const std::string e = ErrorOf({outer, SquarePoints(0.5)});
  EXPECT_NE(e.find("touches itself"), std::string::npos) << e;
}

TEST(MakeRegion, RejectsZeroArea) {
  const std::string e = ErrorOf({{{0, 0}, {1, 0}, {2, 0}}, SquarePoints(0.5)});
  EXPECT_NE(e.find("exterior ring has zero area"), std::string::npos) << e;
}

TEST(MakeRegion, RejectsHoleOutside) {
  Points hole = {{3, 3}, {4, 3}, {4, 4}};
  const std::string e = ErrorOf({SquarePoints(1), hole});
  EXPECT_NE(e.find("interior ring lies outside the exterior ring"), std::string::npos) << e;
  EXPECT_NE(e.find("must overlap the site"), std::string::npos) << e;
}

TEST(MakeRegion, AnObstacleCrossingTheFenceMakesTheFenceGoRoundIt) {
  // A 2 x 0.5 block over the square's right side: the part inside is cut out of the site, which
  // then has no obstacle of its own (a virtual one is added).
  absl::StatusOr<Region> region = MakeRegion({SquarePoints(1), {{0, 0}, {2, 0}, {2, 0.5}, {0, 0.5}}});
  ASSERT_TRUE(region.ok()) << region.status();
  EXPECT_NEAR(RegionArea(*region), 4.0 - 0.5 - std::abs(SignedArea(region->hole)), 1e-12);
  EXPECT_EQ(ObstacleCount(*region), 0);
  EXPECT_TRUE(region->virtual_hole);
  EXPECT_FALSE(PointInRegion(*region, {0.5, 0.25}));
  EXPECT_TRUE(PointInRegion(*region, {0.5, -0.25}));
}

TEST(MakeRegion, AnObstacleTouchingTheFenceAtOnePointIsAPinchNamedWhere) {
  const std::string e = ErrorOf({SquarePoints(1), {{0, 0}, {1, 0}, {0, 0.5}}});
  EXPECT_NE(e.find("pinch"), std::string::npos) << e;
  EXPECT_NE(e.find("(1, 0)"), std::string::npos) << e;
}

TEST(MakeRegion, AnOpenSiteGetsAVirtualObstacleAtItsFarthestPointFromTheFence) {
  // An L-shaped yard: the point farthest from its fence is the centre of the largest inscribed
  // circle, in the corner square at (10, 10) with clearance 10 (checked on a 0.05 m grid below).
  const Points yard = {{0, 0}, {40, 0}, {40, 20}, {20, 20}, {20, 40}, {0, 40}};
  absl::StatusOr<Region> region = MakeRegion({yard});
  ASSERT_TRUE(region.ok()) << region.status();
  EXPECT_TRUE(region->virtual_hole);
  EXPECT_EQ(ObstacleCount(*region), 0);
  EXPECT_EQ(region->hole.rows(), 16);
  EXPECT_LT(SignedArea(region->hole), 0);
  const Eigen::Vector2d pivot = region->hole.colwise().mean().transpose();
  const double clearance = DistanceToRing(region->outer, pivot);
  double best = 0;
  for (double x = 0.025; x < 40; x += 0.05) {
    for (double y = 0.025; y < 40; y += 0.05) {
      if (PointInRing(region->outer, {x, y})) best = std::max(best, DistanceToRing(region->outer, {x, y}));
    }
  }
  // To the search's precision, 1e-5 of the diagonal.
  EXPECT_GE(clearance, best - 1e-5 * std::sqrt(3200.0)) << pivot.transpose();
  // The virtual obstacle is kVirtualObstacleFraction of the diagonal across.
  EXPECT_NEAR((region->hole.row(0).transpose() - pivot).norm(), kVirtualObstacleFraction * std::sqrt(3200.0), 1e-9);
}

TEST(MakeRegion, ManyObstaclesAreKeptWithTheLargestAsTheCentreInAnOrderThatDoesNotDependOnTheInput) {
  const Points a = {{-0.5, -0.5}, {-0.4, -0.5}, {-0.4, -0.4}};
  const Points b = {{0.5, 0.5}, {0.4, 0.5}, {0.4, 0.4}};
  const Points big = testing::CirclePoints({0.1, 0}, 0.2, 12);
  absl::StatusOr<Region> one = MakeRegion({SquarePoints(1), a, b, big});
  absl::StatusOr<Region> two = MakeRegion({SquarePoints(1), big, b, a});
  ASSERT_TRUE(one.ok()) << one.status();
  ASSERT_TRUE(two.ok()) << two.status();
  EXPECT_EQ(ObstacleCount(*one), 3);
  EXPECT_EQ(one->hole.rows(), 12);
  ASSERT_EQ(one->other_holes.size(), 2u);
  EXPECT_EQ(one->other_holes, two->other_holes);
  EXPECT_EQ(one->hole, two->hole);
  EXPECT_LT(one->other_holes[0].col(1).minCoeff(), one->other_holes[1].col(1).minCoeff());
  for (const Ring& r : one->other_holes) EXPECT_LT(SignedArea(r), 0);
  EXPECT_NEAR(RegionArea(*one), 4.0 - 2 * 0.005 - std::abs(SignedArea(one->hole)), 1e-12);
}

TEST(ChooseCentre, TheObstacleHoldingThePointBecomesTheCentreTheOthersStayInCanonicalOrder) {
  const Points a = {{-0.5, -0.5}, {-0.4, -0.5}, {-0.4, -0.4}};
  const Points b = {{0.5, 0.5}, {0.4, 0.5}, {0.4, 0.4}};
  const Points big = testing::CirclePoints({0.1, 0}, 0.2, 12);
  absl::StatusOr<Region> region = MakeRegion({SquarePoints(1), a, b, big});
  ASSERT_TRUE(region.ok()) << region.status();
  const Ring largest = region->hole;
  // Inside the small triangle b, then on a's boundary (its vertex).
  ASSERT_TRUE(ChooseCentre(*region, {0.47, 0.48}).ok());
  EXPECT_EQ(region->hole.rows(), 3);
  EXPECT_TRUE(PointInRing(region->hole, {0.47, 0.48}));
  ASSERT_EQ(region->other_holes.size(), 2u);
  EXPECT_LT(region->other_holes[0].col(1).minCoeff(), region->other_holes[1].col(1).minCoeff());
  EXPECT_EQ(region->other_holes[1], largest);
  ASSERT_TRUE(region->centre.has_value());
  EXPECT_EQ(*region->centre, Eigen::Vector2d(0.47, 0.48));
  ASSERT_TRUE(ChooseCentre(*region, {-0.4, -0.4}).ok());
  EXPECT_TRUE(region->hole.isApprox(MakeRegion({SquarePoints(1), a})->hole));
  EXPECT_EQ(ObstacleCount(*region), 3);
  EXPECT_NEAR(RegionArea(*region), 4.0 - 2 * 0.005 - std::abs(SignedArea(largest)), 1e-12);
}

TEST(ChooseCentre, APointInNoObstacleOrOutsideTheFenceIsRefusedNamingWhy) {
  absl::StatusOr<Region> region = MakeRegion({SquarePoints(1), {{0.5, 0.5}, {0.4, 0.5}, {0.4, 0.4}}});
  ASSERT_TRUE(region.ok()) << region.status();
  const Region before = *region;
  absl::Status free = ChooseCentre(*region, {0, 0});
  EXPECT_EQ(free.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(free.message().find("(0, 0) lies in no obstacle"), std::string::npos) << free;
  EXPECT_NE(free.message().find("the nearest is"), std::string::npos) << free;
  absl::Status outside = ChooseCentre(*region, {3, 0});
  EXPECT_NE(outside.message().find("(3, 0) lies outside the site"), std::string::npos) << outside;
  absl::Status nan = ChooseCentre(*region, {std::nan(""), 0});
  EXPECT_NE(nan.message().find("finite"), std::string::npos) << nan;
  // Nothing changed.
  EXPECT_EQ(region->hole, before.hole);
  EXPECT_FALSE(region->centre.has_value());
}

TEST(ChooseCentre, AnOpenSiteIsPivotedAboutThePointAndNotTooNearTheFence) {
  const Points yard = {{0, 0}, {40, 0}, {40, 20}, {20, 20}, {20, 40}, {0, 40}};
  absl::StatusOr<Region> region = MakeRegion({yard});
  ASSERT_TRUE(region.ok()) << region.status();
  ASSERT_TRUE(ChooseCentre(*region, {30, 8}).ok());
  EXPECT_TRUE(region->virtual_hole);
  EXPECT_EQ(ObstacleCount(*region), 0);
  const Eigen::Vector2d pivot = region->hole.colwise().mean().transpose();
  EXPECT_NEAR((pivot - Eigen::Vector2d(30, 8)).norm(), 0, 1e-12);
  EXPECT_LT(SignedArea(region->hole), 0);
  // 1e-3 of the diagonal (0.057 m) is the least clearance.
  absl::Status near = ChooseCentre(*region, {39.99, 8});
  EXPECT_EQ(near.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(near.message().find("the pivot (39.99, 8) lies 0.01"), std::string::npos) << near;
  EXPECT_NE(near.message().find("from the fence"), std::string::npos) << near;
  EXPECT_TRUE(ChooseCentre(*region, {39.9, 8}).ok());
}

TEST(MakeRegion, OverlappingObstaclesAndKeepOutsAreMergedIntoOne) {
  // Two rack blocks side by side with no aisle between them, and a keep-out zone inside one.
  const Points rack1 = {{-0.6, -0.2}, {0, -0.2}, {0, 0.2}, {-0.6, 0.2}};
  const Points rack2 = {{0, -0.2}, {0.6, -0.2}, {0.6, 0.2}, {0, 0.2}};
  const Points inside = {{-0.5, -0.1}, {-0.4, -0.1}, {-0.4, 0.1}};
  const Points across = {{0.5, 0}, {0.7, 0}, {0.7, 0.5}, {0.5, 0.5}};
  absl::StatusOr<Region> region = MakeRegion({SquarePoints(1), rack1, rack2, inside, across});
  ASSERT_TRUE(region.ok()) << region.status();
  EXPECT_EQ(ObstacleCount(*region), 1);
  EXPECT_NEAR(RegionArea(*region), 4.0 - 1.2 * 0.4 - 0.2 * 0.5 + 0.1 * 0.2, 1e-12);
  EXPECT_FALSE(PointInRegion(*region, {0, 0}));
  EXPECT_FALSE(PointInRegion(*region, {0.65, 0.45}));
  EXPECT_TRUE(PointInRegion(*region, {0.8, 0.45}));
}

TEST(MakeRegion, ObstaclesThatSplitTheSiteAreRefusedNamingEachPart) {
  const std::string e =
      ErrorOf({SquarePoints(1), {{-2, -0.1}, {2, -0.1}, {2, 0.1}, {-2, 0.1}}}, {"", "keep-out zone features[1]"});
  EXPECT_NE(e.find("split the site into 2 parts"), std::string::npos) << e;
  EXPECT_NE(e.find("(1.8 m2)"), std::string::npos) << e;
  const std::string all = ErrorOf({SquarePoints(1), SquarePoints(2)});
  EXPECT_NE(all.find("the whole site: nothing is left to cover"), std::string::npos) << all;
}

TEST(MakeRegion, NamesTheRingAtFault) {
  const Points bow = {{0.1, 0.1}, {0.4, 0.3}, {0.4, 0.1}, {0.1, 0.2}};
  const std::string e = ErrorOf({SquarePoints(1), SquarePoints(0.05), bow}, {"", "", "keep-out zone features[3]"});
  EXPECT_NE(e.find("keep-out zone features[3] intersects itself"), std::string::npos) << e;
  const std::string unnamed = ErrorOf({SquarePoints(1), SquarePoints(0.05), bow});
  EXPECT_NE(unnamed.find("interior ring 2 intersects itself"), std::string::npos) << unnamed;
}

TEST(MakeRegion, RefusesMoreThanSixtyFourObstacles) {
  std::vector<Points> rings = {{{0, 0}, {100, 0}, {100, 100}, {0, 100}}};
  for (int i = 0; i < 65; ++i) {
    const double x = 5 + 10 * (i % 9), y = 5 + 10 * (i / 9);
    rings.push_back({{x, y}, {x + 1, y}, {x + 1, y + 1}, {x, y + 1}});
  }
  const std::string e = ErrorOf(rings);
  EXPECT_NE(e.find("65 obstacles after merging; at most 64"), std::string::npos) << e;
  rings.pop_back();
  EXPECT_TRUE(MakeRegion(rings).ok());
}

TEST(MakeRegion, WorksFarFromTheOrigin) {
  const Eigen::Vector2d utm(500000.0, 5000000.0);
  Points outer, hole;
  for (const auto& p : SquarePoints(1)) outer.push_back(utm + p);
  for (const auto& p : SquarePoints(0.5)) hole.push_back(utm + p);
  absl::StatusOr<Region> region = MakeRegion({outer, hole});
  ASSERT_TRUE(region.ok()) << region.status();
  EXPECT_NEAR(RegionArea(*region), 3.0, 1e-6);
}

TEST(PointInRing, InsideAndOutside) {
  const Region r = testing::SquareFrame(0.5);
  EXPECT_TRUE(PointInRing(r.outer, {0.9, 0.9}));
  EXPECT_FALSE(PointInRing(r.outer, {1.1, 0}));
  EXPECT_TRUE(PointInRing(r.hole, {0, 0}));
  EXPECT_NEAR(DistanceToRing(r.hole, {0.75, 0}), 0.25, 1e-15);
}

}  // namespace
}  // namespace covplan

namespace covplan {
namespace {

// Issue 12: a 40,000-point zigzag took 10 s in an all-pairs-in-x-range check. Every edge here
// spans the whole width, so a scan by x extent alone is quadratic; boxes meet only their
// neighbours. Valid, then with one tooth pushed through its neighbour.
std::vector<Eigen::Vector2d> Zigzag(int teeth) {
  std::vector<Eigen::Vector2d> ring;
  for (int i = 0; i < teeth; ++i) {
    ring.emplace_back(0, 2.0 * i);
    ring.emplace_back(1000, 2.0 * i + 1);
  }
  ring.emplace_back(1000, 2.0 * teeth + 10);
  ring.emplace_back(-10, 2.0 * teeth + 10);
  ring.emplace_back(-10, -10);
  return ring;
}

TEST(MakeRegion, AnOpenSiteOfAnyShapeGetsItsPivotInBoundedTime) {
  // A 40,000-point zigzag without an obstacle, and a sliver a million times longer than wide: the
  // pivot's search starts from at most 64 cells along the longer side and stops at 20,000 cells
  // or 2e7 edge visits (500 cells here).
  absl::StatusOr<Region> zigzag = MakeRegion({Zigzag(20000)});
  ASSERT_TRUE(zigzag.ok()) << zigzag.status();
  const Eigen::Vector2d centre = zigzag->hole.colwise().mean().transpose();
  EXPECT_TRUE(PointInRing(zigzag->outer, centre));
  // The virtual obstacle lies inside, clear of the fence.
  for (Eigen::Index i = 0; i < zigzag->hole.rows(); ++i) {
    EXPECT_TRUE(PointInRing(zigzag->outer, zigzag->hole.row(i).transpose()));
  }
  EXPECT_GT(DistanceToRing(zigzag->outer, centre), 1.0);
  absl::StatusOr<Region> sliver = MakeRegion({{{0, 0}, {1e6, 0}, {1e6, 1}, {0, 1}}});
  ASSERT_TRUE(sliver.ok()) << sliver.status();
  const Eigen::Vector2d pivot = sliver->hole.colwise().mean().transpose();
  EXPECT_NEAR(pivot.y(), 0.5, 0.05);
  EXPECT_TRUE(PointInRing(sliver->outer, sliver->hole.row(0).transpose()));
}

TEST(MakeRegion, LongZigzagRingsAreCheckedAndFaultsStillFound) {
  const std::vector<Eigen::Vector2d> hole = {{-8, 10}, {-8, 20}, {-2, 20}, {-2, 10}};
  std::vector<Eigen::Vector2d> outer = Zigzag(20000);
  absl::StatusOr<Region> ok = MakeRegion({outer, hole});
  EXPECT_TRUE(ok.ok()) << ok.status();
  outer[2 * 7000 + 1].y() += 5;  // tooth 7000 now crosses the next ones
  absl::StatusOr<Region> bad = MakeRegion({outer, hole});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("exterior ring intersects itself"), std::string::npos) << bad.status();
}

}  // namespace
}  // namespace covplan
