#include "covplan/mesh/point_locator.h"

#include <random>

#include <gtest/gtest.h>

#include "testing/regions.h"

namespace covplan {
namespace {

TEST(PointLocator, FindsTheContainingTriangle) {
  const TriMesh mesh = testing::StructuredAnnulus(2.0, 1.0, 6, 40);
  const PointLocator locator(mesh.V, mesh.F);
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> face(0, static_cast<int>(mesh.F.rows()) - 1);
  std::uniform_real_distribution<double> u(0.01, 0.98);
  for (int i = 0; i < 500; ++i) {
    const int f = face(rng);
    double a = u(rng), b = u(rng) * (1 - a);
    const Eigen::Vector3d l(a, b, 1 - a - b);
    const Eigen::Vector2d p =
        l[0] * mesh.V.row(mesh.F(f, 0)) + l[1] * mesh.V.row(mesh.F(f, 1)) + l[2] * mesh.V.row(mesh.F(f, 2));
    const std::optional<Location> hit = locator.Locate(p, 0.0);
    ASSERT_TRUE(hit.has_value());
    EXPECT_EQ(hit->face, f);
    EXPECT_LT((hit->barycentric - l).norm(), 1e-12);
  }
}

TEST(PointLocator, RejectsFarPointsAndSnapsNearOnes) {
  const TriMesh mesh = testing::StructuredAnnulus(2.0, 1.0, 2, 16);
  const PointLocator locator(mesh.V, mesh.F);
  EXPECT_FALSE(locator.Locate({0, 0}, 1e-6).has_value());  // in the hole
  EXPECT_FALSE(locator.Locate({3, 0}, 1e-6).has_value());  // outside
  const std::optional<Location> near = locator.Locate({2.0 + 1e-8, 0}, 1e-6);
  ASSERT_TRUE(near.has_value());
  EXPECT_LT(near->distance, 1e-7);
}

}  // namespace
}  // namespace covplan
