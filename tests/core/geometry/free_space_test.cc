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

TEST(FreeSpace, AnObstacleAlmostTouchingTheFenceIsRefusedNamingWhere) {
  // The building 1 mm from the fence's top side, x from 30 to 70.
  const Region site =
      testing::MustRegion({{{0, 0}, {100, 0}, {100, 60}, {0, 60}}, {{30, 20}, {30, 59.999}, {70, 59.999}, {70, 20}}});
  absl::StatusOr<Region> stuck = FreeSpace(site, 0.35);
  ASSERT_FALSE(stuck.ok());
  EXPECT_EQ(stuck.status().code(), absl::StatusCode::kInvalidArgument);
  const std::string message(stuck.status().message());
  double x = 0, y = 0, gap = 0;
  const size_t near = message.find("near (");
  ASSERT_NE(near, std::string::npos) << message;
  ASSERT_EQ(std::sscanf(message.c_str() + near, "near (%lf, %lf), where they are %lf m apart", &x, &y, &gap), 3)
      << message;
  EXPECT_GE(x, 30 - 1e-9);
  EXPECT_LE(x, 70 + 1e-9);
  EXPECT_NEAR(y, 59.9995, 1e-6) << message;
  EXPECT_NEAR(gap, 0.001, 1e-9) << message;
}

}  // namespace
}  // namespace covplan
