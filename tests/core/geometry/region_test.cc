#include "covplan/geometry/region.h"

#include <gtest/gtest.h>

#include "testing/regions.h"

namespace covplan {
namespace {

using testing::Points;
using testing::SquarePoints;

std::string ErrorOf(const std::vector<Points>& rings) {
  absl::StatusOr<Region> region = MakeRegion(rings);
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
  EXPECT_NE(e.find("not strictly inside the exterior ring: it lies outside"), std::string::npos) << e;
}

TEST(MakeRegion, RejectsHoleCrossingExterior) {
  const std::string e = ErrorOf({SquarePoints(1), {{0, 0}, {2, 0}, {2, 0.5}, {0, 0.5}}});
  EXPECT_NE(e.find("interior ring is not strictly inside the exterior ring"), std::string::npos) << e;
  EXPECT_NE(e.find("crosses exterior edge"), std::string::npos) << e;
}

TEST(MakeRegion, RejectsHoleTouchingExterior) {
  const std::string e = ErrorOf({SquarePoints(1), {{0, 0}, {1, 0}, {0, 0.5}}});
  EXPECT_NE(e.find("interior ring touches the exterior ring"), std::string::npos) << e;
}

TEST(MakeRegion, RejectsMissingHole) {
  const std::string e = ErrorOf({SquarePoints(1)});
  EXPECT_NE(e.find("no hole"), std::string::npos) << e;
}

TEST(MakeRegion, RejectsMoreThanOneHoleAsUnsupported) {
  const std::string e =
      ErrorOf({SquarePoints(1), {{-0.5, -0.5}, {-0.4, -0.5}, {-0.4, -0.4}}, {{0.5, 0.5}, {0.4, 0.5}, {0.4, 0.4}}});
  EXPECT_NE(e.find("2 holes: more than one obstacle is not supported"), std::string::npos) << e;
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
