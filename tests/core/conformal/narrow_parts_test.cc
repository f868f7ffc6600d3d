// Narrow parts: bays so deep that the conformal map would crowd them past double precision are
// cut off at a mouth and swept lengthwise; the rest stays a conformal chart without a fold.
#include <cmath>

#include <gtest/gtest.h>

#include "covplan/conformal/annulus_map.h"
#include "testing/maps.h"
#include "testing/regions.h"

namespace covplan {
namespace {

TEST(NarrowParts, DrivewaysAndCourtyardsMapWithoutAFoldAtAnyDepth) {
  for (int ratio : {2, 4, 6, 8, 10, 12, 16}) {
    for (bool driveway : {true, false}) {
      const Region site = driveway ? testing::DrivewaySite(6, ratio) : testing::CourtyardSite(4, ratio);
      for (int vertices : {3000, 20000}) {
        const std::shared_ptr<const AnnulusMap> map = testing::MustMap(site, vertices);
        SCOPED_TRACE(std::string(driveway ? "driveway " : "courtyard ") + std::to_string(ratio) + " at " +
                     std::to_string(vertices));
        EXPECT_EQ(map->stats().distortion.flipped, 0);
        // Shallow bays stay in the chart; deep ones are cut off, one each.
        if (ratio <= 2) {
          EXPECT_TRUE(map->narrow_parts().empty());
        }
        if (ratio >= 8) {
          ASSERT_EQ(map->narrow_parts().size(), 1u);
          const NarrowPart& part = map->narrow_parts()[0];
          EXPECT_EQ(part.ring, driveway ? kOuter : kInner);
          EXPECT_NEAR(part.location.x(), 50, 1.5);
          EXPECT_NEAR(part.width, driveway ? 6 : 4, 0.6);
          EXPECT_GT(part.depth, part.width);
          EXPECT_GT(std::abs(part.angle_end - part.angle_start), 1e-9);  // resolvable in double
        }
      }
    }
  }
}

TEST(NarrowParts, PointsOfAPartGoToItsMouthsArc) {
  const Region site = testing::DrivewaySite(6, 10);
  const std::shared_ptr<const AnnulusMap> map = testing::MustMap(site, 20000);
  ASSERT_EQ(map->narrow_parts().size(), 1u);
  const NarrowPart& part = map->narrow_parts()[0];
  Eigen::MatrixX2d deep(3, 2);
  deep << 48, -58, 50, -50, 52.9, -40;  // all beyond the mouth
  const Eigen::MatrixX2d image = *map->ToAnnulus(deep);
  const double lo = std::min(part.angle_start, part.angle_end), hi = std::max(part.angle_start, part.angle_end);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(image.row(i).norm(), 1, 1e-15);
    const double angle = lo + std::remainder(std::atan2(image(i, 1), image(i, 0)) - lo, 2 * M_PI);
    EXPECT_GE(angle, lo - 1e-15);
    EXPECT_LE(angle, hi + 1e-15);
  }
  // Across the driveway the sweep coordinate runs from one wall to the other.
  Eigen::MatrixX2d across(2, 2);
  across << 47.1, -45, 52.9, -45;
  const Eigen::MatrixX2d ends = *map->ToAnnulus(across);
  EXPECT_GT(std::abs(std::atan2(ends(0, 1), ends(0, 0)) - std::atan2(ends(1, 1), ends(1, 0))), 0.3 * (hi - lo));
  // The chart maps back exactly; the parts' faces are not in the chart.
  const int faces = static_cast<int>(map->WorldMesh().F.rows());
  EXPECT_LT(map->main_faces(), faces);
  for (int f = 0; f < faces; ++f) EXPECT_EQ(map->FacePart(f) >= 0, f >= map->main_faces());
}

TEST(NarrowParts, SurviveSerialisation) {
  const std::shared_ptr<const AnnulusMap> map = testing::MustMap(testing::CourtyardSite(4, 10), 3000);
  ASSERT_EQ(map->narrow_parts().size(), 1u);
  const absl::StatusOr<AnnulusMap> back = AnnulusMap::Deserialize(map->Serialize());
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->narrow_parts().size(), 1u);
  EXPECT_EQ(back->main_faces(), map->main_faces());
  EXPECT_EQ(back->narrow_parts()[0].angle_start, map->narrow_parts()[0].angle_start);
  Eigen::MatrixX2d points(2, 2);
  points << 50, 16, 10, 10;
  EXPECT_EQ(*back->ToAnnulus(points), *map->ToAnnulus(points));
}

}  // namespace
}  // namespace covplan
