#include <gtest/gtest.h>

#include "covplan/conformal/annulus_map.h"
#include "testing/regions.h"

namespace covplan {
namespace {

AnnulusMap YardMap() {
  MapOptions options;
  options.mesh.target_vertices = 3000;
  return *AnnulusMap::Build(testing::Yard(), options);
}

TEST(MapIo, RoundTripsThroughTheBinaryFormat) {
  const AnnulusMap map = YardMap();
  EXPECT_TRUE(map.has_factorization());
  absl::StatusOr<AnnulusMap> back = AnnulusMap::Deserialize(map.Serialize());
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_FALSE(back->has_factorization());
  EXPECT_EQ(back->modulus(), map.modulus());
  EXPECT_EQ(back->stats().modulus.upper, map.stats().modulus.upper);
  EXPECT_EQ(back->stats().distortion.mean, map.stats().distortion.mean);
  EXPECT_EQ(back->stats().stages.size(), map.stats().stages.size());
  EXPECT_EQ(back->AnnulusVertices(), map.AnnulusVertices());
  const Eigen::MatrixX2d x = testing::SamplePoints(testing::Yard(), 100, 11);
  EXPECT_EQ(*back->ToAnnulus(x), *map.ToAnnulus(x));
  EXPECT_EQ(back->RectangleCorners(), map.RectangleCorners());
}

TEST(MapIo, SavesAndLoadsFiles) {
  const AnnulusMap map = YardMap();
  const std::string path = ::testing::TempDir() + "/yard.cvpmap";
  ASSERT_TRUE(map.Save(path).ok());
  absl::StatusOr<AnnulusMap> back = AnnulusMap::Load(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->modulus(), map.modulus());
  EXPECT_EQ(AnnulusMap::Load(path + ".missing").status().code(), absl::StatusCode::kNotFound);
}

TEST(MapIo, RejectsCorruptTruncatedAndForeignData) {
  const std::string bytes = YardMap().Serialize();
  std::string corrupt = bytes;
  corrupt[bytes.size() / 2] ^= 0x40;
  EXPECT_EQ(AnnulusMap::Deserialize(corrupt).status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(AnnulusMap::Deserialize(bytes.substr(0, bytes.size() - 9)).status().code(),
            absl::StatusCode::kInvalidArgument);
  std::string future = bytes;
  future[8] = 99;  // version field
  const absl::Status s = AnnulusMap::Deserialize(future).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("version 99 is not supported"), absl::string_view::npos);
  EXPECT_EQ(AnnulusMap::Deserialize("not a map at all, just text").status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace covplan
