// FreeSpace: the region shrunk by a robot's radius, checked against distances measured directly.
#include "covplan/geometry/free_space.h"

#include <cstdio>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "testing/regions.h"

namespace covplan {
namespace {

double Perimeter(const Ring& ring) {
  double sum = 0;
  for (Eigen::Index i = 0; i < ring.rows(); ++i) sum += (ring.row((i + 1) % ring.rows()) - ring.row(i)).norm();
  return sum;
}

TEST(FreeSpace, EveryPointKeepsTheRadiusAndLittleMoreIsLost) {
  const Region yard = testing::Yard();
  for (double r : {0.25, 0.5, 2.0}) {
    absl::StatusOr<Region> free = FreeSpace(yard, r);
    ASSERT_TRUE(free.ok()) << free.status();
    std::mt19937 rng(17);
    std::uniform_real_distribution<double> x(0, 120), y(0, 70);
    int in_free = 0;
    for (int k = 0; k < 40000; ++k) {
      const Eigen::Vector2d p(x(rng), y(rng));
      if (!testing::InsideRegion(yard, p)) continue;
      const double clearance = std::min(DistanceToRing(yard.outer, p), DistanceToRing(yard.hole, p));
      if (testing::InsideRegion(*free, p)) {
        ++in_free;
        ASSERT_GE(clearance, r - 1e-9) << p.transpose();  // the robot's body touches nothing
      } else {
        // Mitred corners keep at most r / sin(45 deg) at the yard's right-angled reflex corners and
        // a little more at the building's acute ones; nothing farther than 3 r is given up.
        EXPECT_LT(clearance, 3 * r) << p.transpose();
      }
    }
    EXPECT_GT(in_free, 10000);
    // The area lost is about the perimeter times r.
    const double lost = RegionArea(yard) - RegionArea(*free);
    const double perimeter = Perimeter(yard.outer) + Perimeter(yard.hole);
    EXPECT_GT(lost, 0.9 * perimeter * r) << r;
    EXPECT_LT(lost, 1.1 * perimeter * r) << r;
  }
  EXPECT_EQ(FreeSpace(yard, 0)->outer, yard.outer);
}

TEST(FreeSpace, ARobotThatCannotGoAroundTheObstacleIsAnError) {
  // A 1 x 1 frame around a 0.8 x 0.8 obstacle: passages 0.2 wide.
  const Region frame = testing::SquareFrame(0.8);
  EXPECT_TRUE(FreeSpace(frame, 0.09).ok());
  absl::StatusOr<Region> stuck = FreeSpace(frame, 0.11);
  ASSERT_FALSE(stuck.ok());
  EXPECT_EQ(stuck.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(stuck.status().message().find("robot_radius"), std::string::npos) << stuck.status();
  absl::StatusOr<Region> negative = FreeSpace(frame, -1, "agents[2].radius");
  EXPECT_NE(negative.status().message().find("agents[2].radius"), std::string::npos);
}

TEST(FreeSpace, AnObstacleAlmostTouchingTheFenceBecomesPartOfIt) {
  // The building 1 mm from the fence's top side, x from 30 to 70: no robot passes there,
  // so the free space's fence goes round the building and the site is open (a virtual obstacle).
  const Region site =
      testing::MustRegion({{{0, 0}, {100, 0}, {100, 60}, {0, 60}}, {{30, 20}, {30, 59.999}, {70, 59.999}, {70, 20}}});
  absl::StatusOr<Region> free = FreeSpace(site, 0.35);
  ASSERT_TRUE(free.ok()) << free.status();
  EXPECT_EQ(ObstacleCount(*free), 0);
  EXPECT_TRUE(free->virtual_hole);
  // Every free vertex keeps 0.35 m from the fence and the building.
  for (Eigen::Index i = 0; i < free->outer.rows(); ++i) {
    const Eigen::Vector2d p = free->outer.row(i).transpose();
    EXPECT_GE(DistanceToRing(site.outer, p), 0.35 - 1e-9) << p.transpose();
    EXPECT_GE(DistanceToRing(site.hole, p), 0.35 - 1e-9) << p.transpose();
  }
  EXPECT_FALSE(PointInRegion(*free, {50, 59.9995}));
  // The fence moved in by 0.35 (99.3 x 59.3) less the building grown by 0.35 up to that line
  // (40.7 x (59.65 - 19.65)); straight-skeleton corners are mitred, so square.
  EXPECT_NEAR(RegionArea(*free) + std::abs(SignedArea(free->hole)), 99.3 * 59.3 - 40.7 * 40.0, 1e-3);
}

TEST(FreeSpace, ObstaclesCloserThanTheRobotMergeAndAPassageThatClosesIsNamed) {
  // Three blocks in a row with 0.5 m between the first two and 2 m between the others: a robot
  // of radius 0.35 sees two obstacles.
  const Region site = testing::MustRegion({{{0, 0}, {40, 0}, {40, 20}, {0, 20}},
                                           {{5, 5}, {10, 5}, {10, 15}, {5, 15}},
                                           {{10.5, 5}, {15, 5}, {15, 15}, {10.5, 15}},
                                           {{17, 5}, {22, 5}, {22, 15}, {17, 15}}});
  EXPECT_EQ(ObstacleCount(site), 3);
  absl::StatusOr<Region> free = FreeSpace(site, 0.35);
  ASSERT_TRUE(free.ok()) << free.status();
  EXPECT_EQ(ObstacleCount(*free), 2);
  EXPECT_FALSE(PointInRegion(*free, {10.25, 10}));
  EXPECT_TRUE(PointInRegion(*free, {16, 10}));
  // A wall of blocks from fence to fence: the robot cannot get from one side to the other.
  const Region walled = testing::MustRegion({{{0, 0}, {40, 0}, {40, 20}, {0, 20}},
                                             {{18, 0.3}, {22, 0.3}, {22, 10}, {18, 10}},
                                             {{18, 10.4}, {22, 10.4}, {22, 19.7}, {18, 19.7}}});
  absl::StatusOr<Region> split = FreeSpace(walled, 0.35);
  ASSERT_FALSE(split.ok());
  EXPECT_NE(split.status().message().find("splits the region into 2 parts"), std::string::npos) << split.status();
  EXPECT_NE(split.status().message().find("the parts lie near ("), std::string::npos) << split.status();
}

TEST(FreeSpace, TheNamedCentreIsFoundAgainAmongTheGrownObstaclesAndAPivotIsKept) {
  // The third block (17..22) is named: it stays the centre although the merged pair is larger.
  Region site = testing::MustRegion({{{0, 0}, {40, 0}, {40, 20}, {0, 20}},
                                     {{5, 5}, {10, 5}, {10, 15}, {5, 15}},
                                     {{10.5, 5}, {15, 5}, {15, 15}, {10.5, 15}},
                                     {{17, 5}, {22, 5}, {22, 15}, {17, 15}}});
  ASSERT_TRUE(ChooseCentre(site, {19, 10}).ok());
  absl::StatusOr<Region> free = FreeSpace(site, 0.35);
  ASSERT_TRUE(free.ok()) << free.status();
  EXPECT_TRUE(PointInRing(free->hole, {19, 10}));
  EXPECT_FALSE(PointInRing(free->hole, {7, 10}));
  ASSERT_TRUE(free->centre.has_value());
  // Without the name the merged pair, the largest, is the centre.
  site.centre.reset();
  absl::StatusOr<Region> unnamed =
      FreeSpace(testing::MustRegion({testing::BoxPoints(0, 0, 40, 20), testing::BoxPoints(5, 5, 10, 15),
                                     testing::BoxPoints(10.5, 5, 15, 15), testing::BoxPoints(17, 5, 22, 15)}),
                0.35);
  ASSERT_TRUE(unnamed.ok()) << unnamed.status();
  EXPECT_TRUE(PointInRing(unnamed->hole, {7, 10}));
  // An open yard's pivot is kept; one too near the fence for the robot is refused by name.
  Region open = testing::MustRegion({testing::BoxPoints(0, 0, 40, 20)});
  ASSERT_TRUE(ChooseCentre(open, {35, 4}).ok());
  absl::StatusOr<Region> shrunk = FreeSpace(open, 0.5);
  ASSERT_TRUE(shrunk.ok()) << shrunk.status();
  EXPECT_NEAR((shrunk->hole.colwise().mean().transpose() - Eigen::Vector2d(35, 4)).norm(), 0, 1e-9);
  Region edge = testing::MustRegion({testing::BoxPoints(0, 0, 40, 20)});
  ASSERT_TRUE(ChooseCentre(edge, {39.8, 4}).ok());
  absl::StatusOr<Region> lost = FreeSpace(edge, 0.5, "robot_radius");
  ASSERT_FALSE(lost.ok());
  EXPECT_NE(lost.status().message().find("robot_radius: a robot of radius 0.5 m leaves the named centre no place"),
            std::string::npos)
      << lost.status();
  EXPECT_NE(lost.status().message().find("(39.8, 4) lies outside the site"), std::string::npos) << lost.status();
}

}  // namespace
}  // namespace covplan
