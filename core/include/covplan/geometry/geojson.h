// Reads a Region from GeoJSON text (RFC 7946): a Polygon geometry, a Feature holding one, or a
// FeatureCollection holding exactly one Polygon feature. ParseGeoJsonRegion takes the coordinates
// as planar metres; ParseGeoJsonPolygon gives them raw with the CRS the document declares, for
// covplan::SiteFrame to place (longitude/latitude or a projected CRS). Errors name the JSON path
// of the offending member, e.g. "geometry.coordinates[1][4]: ...".
//
//   absl::StatusOr<Region> region = ParseGeoJsonRegion(text);
#ifndef COVPLAN_GEOMETRY_GEOJSON_H_
#define COVPLAN_GEOMETRY_GEOJSON_H_

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "covplan/geometry/region.h"

namespace covplan {

absl::StatusOr<Region> ParseGeoJsonRegion(std::string_view text);

struct GeoJsonPolygon {
  std::vector<std::vector<Eigen::Vector2d>> rings;  // as written: exterior first, then the holes
  // Declared by a GeoJSON 2008 "crs" member ({"type": "name", "properties": {"name": ...}}, or a
  // bare string) or a "crs" string in the feature's properties; empty when none is.
  std::string crs;
  std::string path;  // JSON path of the polygon ("geometry", "features[0].geometry", ...)
};
absl::StatusOr<GeoJsonPolygon> ParseGeoJsonPolygon(std::string_view text);

// The region as a GeoJSON Feature (exterior counter-clockwise, hole clockwise, rings closed),
// coordinates written with 17 significant digits so that parsing it back gives the same doubles.
std::string RegionToGeoJson(const Region& region);

}  // namespace covplan

#endif  // COVPLAN_GEOMETRY_GEOJSON_H_
