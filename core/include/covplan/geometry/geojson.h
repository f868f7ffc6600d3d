// Reads a Region from GeoJSON text (RFC 7946): a Polygon geometry, a Feature holding one, or a
// FeatureCollection holding exactly one Polygon feature. Coordinates are planar, in metres. Errors
// name the JSON path of the offending member, e.g. "geometry.coordinates[1][4]: ...".
//
//   absl::StatusOr<Region> region = ParseGeoJsonRegion(text);
#ifndef COVPLAN_GEOMETRY_GEOJSON_H_
#define COVPLAN_GEOMETRY_GEOJSON_H_

#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "covplan/geometry/region.h"

namespace covplan {

absl::StatusOr<Region> ParseGeoJsonRegion(std::string_view text);

// The region as a GeoJSON Feature (exterior counter-clockwise, hole clockwise, rings closed),
// coordinates written with 17 significant digits so that parsing it back gives the same doubles.
std::string RegionToGeoJson(const Region& region);

}  // namespace covplan

#endif  // COVPLAN_GEOMETRY_GEOJSON_H_
