#include "covplan/geometry/geojson.h"

#include <gtest/gtest.h>

#include "testing/regions.h"

namespace covplan {
namespace {

constexpr char kPolygon[] =
    R"({"type":"Polygon","coordinates":[[[-1,-1],[1,-1],[1,1],[-1,1],[-1,-1]],[[-0.5,-0.5],[-0.5,0.5],[0.5,0.5],[0.5,-0.5],[-0.5,-0.5]]]})";

std::string ErrorOf(const std::string& text) {
  absl::StatusOr<Region> region = ParseGeoJsonRegion(text);
  EXPECT_FALSE(region.ok());
  EXPECT_EQ(region.status().code(), absl::StatusCode::kInvalidArgument);
  return std::string(region.status().message());
}

TEST(GeoJson, ParsesGeometryFeatureAndCollection) {
  const std::string feature = std::string(R"({"type":"Feature","properties":null,"geometry":)") + kPolygon + "}";
  const std::string collection = R"({"type":"FeatureCollection","features":[)" + feature + "]}";
  for (const std::string& text : {std::string(kPolygon), feature, collection}) {
    absl::StatusOr<Region> region = ParseGeoJsonRegion(text);
    ASSERT_TRUE(region.ok()) << region.status();
    EXPECT_DOUBLE_EQ(RegionArea(*region), 3.0);
  }
}

TEST(GeoJson, RoundTripsThroughText) {
  const Region yard = testing::Yard();
  absl::StatusOr<Region> back = ParseGeoJsonRegion(RegionToGeoJson(yard));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->outer, yard.outer);
  EXPECT_EQ(back->hole, yard.hole);
}

TEST(GeoJson, RejectsInvalidJson) { EXPECT_NE(ErrorOf("{\"type\":").find("not valid JSON"), std::string::npos); }

TEST(GeoJson, RejectsOtherGeometryTypes) {
  EXPECT_NE(ErrorOf(R"({"type":"Point","coordinates":[0,0]})").find("geometry.type: expected \"Polygon\""),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"type":"MultiPolygon","coordinates":[]})").find("MultiPolygon is not supported"),
            std::string::npos);
}

TEST(GeoJson, RejectsCollectionsWithoutExactlyOnePolygon) {
  const std::string e = ErrorOf(R"({"type":"FeatureCollection","features":[]})");
  EXPECT_NE(e.find("features: expected exactly one Polygon feature, got 0"), std::string::npos) << e;
}

TEST(GeoJson, NamesTheBadPosition) {
  const std::string e =
      ErrorOf(R"({"type":"Polygon","coordinates":[[[0,0],[1,0],[1,1]],[[0.2,0.1],["x",0.2],[0.3,0.2]]]})");
  EXPECT_NE(e.find("geometry.coordinates[1][1]: a position must hold numbers only"), std::string::npos) << e;
}

TEST(GeoJson, RejectsElevation) {
  const std::string e =
      ErrorOf(R"({"type":"Polygon","coordinates":[[[0,0,5],[1,0],[1,1]],[[0.2,0.1],[0.3,0.2],[0.4,0.2]]]})");
  EXPECT_NE(e.find("geometry.coordinates[0][0]: the region must be planar"), std::string::npos) << e;
}

TEST(GeoJson, ReportsRegionProblemsWithThePath) {
  const std::string e = ErrorOf(R"({"type":"Polygon","coordinates":[[[0,0],[1,0],[1,1],[0,1]]]})");
  EXPECT_NE(e.find("geometry.coordinates: polygon has no hole"), std::string::npos) << e;
}

}  // namespace
}  // namespace covplan
