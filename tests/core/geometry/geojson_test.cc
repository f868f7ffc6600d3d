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
  EXPECT_NE(ErrorOf(R"({"type":"MultiPolygon","coordinates":[]})").find("a site must be one Polygon"),
            std::string::npos);
}

TEST(GeoJson, RejectsCollectionsWithoutExactlyOneSite) {
  const std::string e = ErrorOf(R"({"type":"FeatureCollection","features":[]})");
  EXPECT_NE(e.find("features: expected one Polygon feature for the site, got 0"), std::string::npos) << e;
  const std::string feature = std::string(R"({"type":"Feature","properties":{},"geometry":)") + kPolygon + "}";
  const std::string two = ErrorOf(R"({"type":"FeatureCollection","features":[)" + feature + "," + feature + "]}");
  EXPECT_NE(two.find("features[1]: a second site feature"), std::string::npos) << two;
  const std::string role = ErrorOf(R"({"type":"FeatureCollection","features":[)" + feature +
                                   R"(,{"type":"Feature","properties":{"role":"keepout"},"geometry":null}]})");
  EXPECT_NE(role.find("features[1].properties.role: must be \"site\" or \"keep-out\""), std::string::npos) << role;
}

TEST(GeoJson, KeepOutZonesAreSubtractedFromTheSite) {
  // A 2 x 2 site with its 1 x 1 obstacle, a keep-out Polygon overlapping the obstacle and a
  // keep-out MultiPolygon of two squares, one of them over the fence.
  const std::string text = std::string(R"({"type":"FeatureCollection","features":[)") +
                           R"({"type":"Feature","properties":{"role":"keep-out"},"geometry":{"type":"Polygon",)" +
                           R"("coordinates":[[[0.4,-0.1],[0.7,-0.1],[0.7,0.1],[0.4,0.1]]]}},)" +
                           R"({"type":"Feature","properties":{"name":"yard"},"geometry":)" + kPolygon + "}," +
                           R"({"type":"Feature","properties":{"role":"keep-out"},"geometry":{"type":"MultiPolygon",)" +
                           R"("coordinates":[[[[-0.9,0.7],[-0.8,0.7],[-0.8,0.8],[-0.9,0.8]]],)" +
                           R"([[[0.9,0.7],[1.1,0.7],[1.1,0.8],[0.9,0.8]]]]}}]})";
  absl::StatusOr<Region> region = ParseGeoJsonRegion(text);
  ASSERT_TRUE(region.ok()) << region.status();
  EXPECT_EQ(ObstacleCount(*region), 2);
  EXPECT_NEAR(RegionArea(*region), 4.0 - 1.0 - 0.2 * 0.2 - 0.01 - 0.01, 1e-12);
  EXPECT_FALSE(PointInRegion(*region, {0.65, 0}));
  EXPECT_FALSE(PointInRegion(*region, {-0.85, 0.75}));
  EXPECT_FALSE(PointInRegion(*region, {0.95, 0.75}));
  // Written back, it reads the same (the keep-outs are now part of the rings).
  absl::StatusOr<Region> back = ParseGeoJsonRegion(RegionToGeoJson(*region));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->outer, region->outer);
  EXPECT_EQ(back->hole, region->hole);
  EXPECT_EQ(back->other_holes, region->other_holes);
}

TEST(GeoJson, AKeepOutZoneAtFaultIsNamedByItsPath) {
  const std::string feature = std::string(R"({"type":"Feature","properties":{},"geometry":)") + kPolygon + "}";
  const std::string outside = ErrorOf(
      R"({"type":"FeatureCollection","features":[)" + feature +
      R"(,{"type":"Feature","properties":{"role":"keep-out"},"geometry":{"type":"Polygon","coordinates":[[[5,5],[6,5],[6,6]]]}}]})");
  EXPECT_NE(outside.find("keep-out zone features[1].geometry.coordinates[0] lies outside"), std::string::npos)
      << outside;
  const std::string holed = ErrorOf(
      R"({"type":"FeatureCollection","features":[)" + feature +
      R"(,{"type":"Feature","properties":{"role":"keep-out"},"geometry":{"type":"Polygon","coordinates":[[[0,0],[1,0],[1,1]],[[0.1,0.1],[0.2,0.1],[0.2,0.2]]]}}]})");
  EXPECT_NE(holed.find("features[1].geometry.coordinates: a keep-out zone with interior rings"), std::string::npos)
      << holed;
}

TEST(GeoJson, AnOpenSiteIsWrittenWithoutItsVirtualObstacle) {
  absl::StatusOr<Region> open = ParseGeoJsonRegion(R"({"type":"Polygon","coordinates":[[[0,0],[10,0],[10,4],[0,4]]]})");
  ASSERT_TRUE(open.ok()) << open.status();
  EXPECT_TRUE(open->virtual_hole);
  const std::string text = RegionToGeoJson(*open);
  EXPECT_EQ(text.find("]],[["), std::string::npos) << text;  // one ring
  absl::StatusOr<Region> back = ParseGeoJsonRegion(text);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->hole, open->hole);
}

TEST(GeoJson, ACentrePropertyNamesTheCentreObstacleAndIsWrittenBack) {
  // Two buildings: the larger (left) is the default centre; the property names the right one.
  const std::string rings =
      R"("geometry":{"type":"Polygon","coordinates":[[[0,0],[40,0],[40,20],[0,20]],[[4,4],[16,4],[16,16],[4,16]],[[24,6],[30,6],[30,12],[24,12]]]}})";
  absl::StatusOr<Region> plain = ParseGeoJsonRegion(R"({"type":"Feature","properties":{},)" + rings);
  absl::StatusOr<Region> named = ParseGeoJsonRegion(R"({"type":"Feature","properties":{"centre":[27,9]},)" + rings);
  absl::StatusOr<Region> american = ParseGeoJsonRegion(R"({"type":"Feature","properties":{"center":[27,9]},)" + rings);
  ASSERT_TRUE(plain.ok()) << plain.status();
  ASSERT_TRUE(named.ok()) << named.status();
  ASSERT_TRUE(american.ok()) << american.status();
  EXPECT_TRUE(PointInRing(plain->hole, {10, 10}));
  EXPECT_TRUE(PointInRing(named->hole, {27, 9}));
  EXPECT_EQ(named->hole, american->hole);
  const std::string text = RegionToGeoJson(*named);
  EXPECT_NE(text.find(R"("centre":[27,9])"), std::string::npos) << text;
  EXPECT_EQ(RegionToGeoJson(*plain).find("centre"), std::string::npos);
  absl::StatusOr<Region> back = ParseGeoJsonRegion(text);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->hole, named->hole);
  EXPECT_EQ(back->other_holes, named->other_holes);
  // Faults are named by the property's path.
  const std::string free = ErrorOf(R"({"type":"Feature","properties":{"centre":[20,2]},)" + rings);
  EXPECT_NE(free.find("feature.properties.centre: (20, 2) lies in no obstacle"), std::string::npos) << free;
  const std::string shape = ErrorOf(R"({"type":"Feature","properties":{"centre":[27]},)" + rings);
  EXPECT_NE(shape.find("feature.properties.centre: must be a position [x, y]"), std::string::npos) << shape;
  const std::string both = ErrorOf(R"({"type":"Feature","properties":{"centre":[27,9],"center":[27,9]},)" + rings);
  EXPECT_NE(both.find("feature.properties.center: give the centre once"), std::string::npos) << both;
  // An open site's pivot goes round the text too.
  absl::StatusOr<Region> open = ParseGeoJsonRegion(
      R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{"centre":[8,1]},"geometry":{"type":"Polygon","coordinates":[[[0,0],[10,0],[10,4],[0,4]]]}}]})");
  ASSERT_TRUE(open.ok()) << open.status();
  EXPECT_NEAR((open->hole.colwise().mean().transpose() - Eigen::Vector2d(8, 1)).norm(), 0, 1e-12);
  absl::StatusOr<Region> open_back = ParseGeoJsonRegion(RegionToGeoJson(*open));
  ASSERT_TRUE(open_back.ok()) << open_back.status();
  EXPECT_EQ(open_back->hole, open->hole);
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
  const std::string e = ErrorOf(R"({"type":"Polygon","coordinates":[[[0,0],[2,0],[0,1],[1,1]]]})");
  EXPECT_NE(e.find("geometry.coordinates: exterior ring intersects itself"), std::string::npos) << e;
}

}  // namespace
}  // namespace covplan
