#include "covplan/geometry/similarity.h"

#include <gtest/gtest.h>

#include "testing/regions.h"

namespace covplan {
namespace {

TEST(Similarity, InverseUndoesApply) {
  Similarity s;
  s.origin = {3, -2};
  s.cos_angle = std::cos(0.3);
  s.sin_angle = std::sin(0.3);
  s.scale = 0.25;
  const Eigen::Vector2d p(10, 7);
  EXPECT_LT((s.ApplyInverse(s.Apply(p)) - p).norm(), 1e-12);
}

TEST(CanonicalFrame, TransformedCopiesGiveBitIdenticalCanonicalRings) {
  const Region yard = testing::Yard();
  const Region base = ToCanonical(yard, CanonicalFrame(yard));
  for (const auto& [angle, scale, shift] :
       {std::tuple{0.7, 1.0, Eigen::Vector2d(0, 0)}, std::tuple{0.0, 1000.0, Eigen::Vector2d(5e5, 5e6)},
        std::tuple{-2.1, 0.01, Eigen::Vector2d(-3, 8)}}) {
    const Region moved = testing::Transformed(yard, angle, scale, shift);
    const Region c = ToCanonical(moved, CanonicalFrame(moved));
    EXPECT_EQ(c.outer, base.outer) << "angle " << angle << " scale " << scale;
    EXPECT_EQ(c.hole, base.hole);
  }
  EXPECT_EQ(base.outer.row(0), Eigen::RowVector2d(0, 0));  // the first vertex is the origin
  EXPECT_LE(base.outer.rowwise().norm().maxCoeff(), 2.0);
}

}  // namespace
}  // namespace covplan
