// Reads a Region from GeoJSON text (RFC 7946): a Polygon geometry (its interior rings the
// obstacles), a Feature holding one, or a FeatureCollection holding one such site feature and any
// number of keep-out zones (features with "properties": {"role": "keep-out"}, a Polygon or a
// MultiPolygon each, subtracted from the site); the site feature's "properties": {"centre": [x, y]}
// names the centre obstacle (or an open site's pivot). ParseGeoJsonRegion takes the coordinates
// as planar metres; ParseGeoJsonPolygon gives them raw with the CRS the document declares, for
// covplan::SiteFrame to place (longitude/latitude or a projected CRS). Errors name the JSON path
// of the offending member, e.g. "geometry.coordinates[1][4]: ...".
//
//   absl::StatusOr<Region> region = ParseGeoJsonRegion(text);
#ifndef COVPLAN_GEOMETRY_GEOJSON_H_
#define COVPLAN_GEOMETRY_GEOJSON_H_

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "covplan/geometry/region.h"

namespace covplan {

absl::StatusOr<Region> ParseGeoJsonRegion(std::string_view text);

struct GeoJsonPolygon {
  // As written: the site's exterior first, then its holes, then every keep-out zone's ring.
  std::vector<std::vector<Eigen::Vector2d>> rings;
  // Per ring, its name in errors ("keep-out zone features[2].geometry.coordinates[0]"); empty for
  // the site's own rings (MakeRegion's default names). May be shorter than `rings`.
  std::vector<std::string> ring_names;
  // Declared by a GeoJSON 2008 "crs" member ({"type": "name", "properties": {"name": ...}}, or a
  // bare string) or a "crs" string in the feature's properties; empty when none is.
  std::string crs;
  std::string path;  // JSON path of the polygon ("geometry", "features[0].geometry", ...)
  // The site feature's "properties": {"centre": [x, y]} (or "center"), in the rings' coordinates:
  // a point inside the obstacle to map to the inner circle, or the pivot of a site without one
  // (ChooseCentre); `centre_path` its JSON path for errors.
  std::optional<Eigen::Vector2d> centre;
  std::string centre_path;
};
absl::StatusOr<GeoJsonPolygon> ParseGeoJsonPolygon(std::string_view text);

// The region as a GeoJSON Feature (exterior counter-clockwise, the obstacles clockwise, the
// virtual obstacle left out, rings closed, a named centre as "properties": {"centre": [x, y]}),
// coordinates written with 17 significant digits so that parsing it back gives the same doubles.
std::string RegionToGeoJson(const Region& region);

}  // namespace covplan

#endif  // COVPLAN_GEOMETRY_GEOJSON_H_
