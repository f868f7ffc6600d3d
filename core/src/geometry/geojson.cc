#include "covplan/geometry/geojson.h"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace covplan {
namespace {

using nlohmann::json;

absl::Status FieldError(const std::string& path, absl::string_view problem) {
  return absl::InvalidArgumentError(absl::StrCat(path, ": ", problem));
}

absl::StatusOr<std::vector<Eigen::Vector2d>> ParseRing(const json& ring, const std::string& path) {
  if (!ring.is_array()) return FieldError(path, "a linear ring must be an array of positions");
  std::vector<Eigen::Vector2d> points;
  points.reserve(ring.size());
  for (size_t i = 0; i < ring.size(); ++i) {
    const json& position = ring[i];
    const std::string at = absl::StrCat(path, "[", i, "]");
    if (!position.is_array() || position.size() < 2 || position.size() > 3) {
      return FieldError(at, "a position must be an array of 2 or 3 numbers");
    }
    for (const json& c : position) {
      if (!c.is_number()) return FieldError(at, "a position must hold numbers only");
    }
    if (position.size() == 3 && position[2].get<double>() != 0.0) {
      return FieldError(at, "the region must be planar: elevation must be absent or 0");
    }
    const Eigen::Vector2d p(position[0].get<double>(), position[1].get<double>());
    if (!p.allFinite()) return FieldError(at, "coordinate is not finite");
    points.push_back(p);
  }
  return points;
}

using Rings = std::vector<std::vector<Eigen::Vector2d>>;

absl::StatusOr<Rings> ParsePolygon(const json& geometry, const std::string& path) {
  if (!geometry.is_object()) return FieldError(path, "geometry must be an object");
  const auto type = geometry.find("type");
  if (type == geometry.end() || !type->is_string()) {
    return FieldError(path + ".type", "missing or not a string");
  }
  const std::string kind = type->get<std::string>();
  if (kind == "MultiPolygon") {
    return FieldError(path + ".type", "MultiPolygon is not supported: give one Polygon with one interior ring");
  }
  if (kind != "Polygon") {
    return FieldError(path + ".type", absl::StrCat("expected \"Polygon\", got \"", kind, "\""));
  }
  const auto coordinates = geometry.find("coordinates");
  if (coordinates == geometry.end() || !coordinates->is_array()) {
    return FieldError(path + ".coordinates", "missing or not an array of linear rings");
  }
  std::vector<std::vector<Eigen::Vector2d>> rings;
  for (size_t r = 0; r < coordinates->size(); ++r) {
    absl::StatusOr<std::vector<Eigen::Vector2d>> ring =
        ParseRing((*coordinates)[r], absl::StrCat(path, ".coordinates[", r, "]"));
    if (!ring.ok()) return ring.status();
    rings.push_back(*std::move(ring));
  }
  return rings;
}

// A declared CRS: GeoJSON 2008's named "crs" member, or a "crs" string in the properties.
absl::StatusOr<std::string> DeclaredCrs(const json& object, const std::string& path) {
  if (const auto crs = object.find("crs"); crs != object.end() && !crs->is_null()) {
    const auto properties = crs->is_object() ? crs->find("properties") : crs->end();
    if (crs->is_string()) return crs->get<std::string>();
    if (properties == crs->end() || !properties->is_object() || !properties->contains("name") ||
        !(*properties)["name"].is_string()) {
      return FieldError(path + "crs", "must be {\"type\": \"name\", \"properties\": {\"name\": \"EPSG:...\"}}");
    }
    return (*properties)["name"].get<std::string>();
  }
  if (const auto properties = object.find("properties"); properties != object.end() && properties->is_object()) {
    if (const auto crs = properties->find("crs"); crs != properties->end()) {
      if (!crs->is_string()) return FieldError(path + "properties.crs", "must be a string such as \"EPSG:4326\"");
      return crs->get<std::string>();
    }
  }
  return std::string();
}

absl::StatusOr<GeoJsonPolygon> ParseFeature(const json& feature, const std::string& path) {
  const auto geometry = feature.find("geometry");
  if (geometry == feature.end() || geometry->is_null()) {
    return FieldError(path + ".geometry", "missing: the feature has no geometry");
  }
  GeoJsonPolygon out;
  out.path = path + ".geometry";
  absl::StatusOr<Rings> rings = ParsePolygon(*geometry, out.path);
  if (!rings.ok()) return rings.status();
  out.rings = *std::move(rings);
  absl::StatusOr<std::string> crs = DeclaredCrs(feature, path + ".");
  if (!crs.ok()) return crs.status();
  out.crs = *crs;
  return out;
}

void AppendRing(std::string& out, const Ring& ring) {
  out += "[";
  char buffer[64];
  for (Eigen::Index i = 0; i <= ring.rows(); ++i) {
    const Eigen::Index k = i % ring.rows();
    std::snprintf(buffer, sizeof buffer, "%s[%.17g,%.17g]", i ? "," : "", ring(k, 0), ring(k, 1));
    out += buffer;
  }
  out += "]";
}

}  // namespace

absl::StatusOr<GeoJsonPolygon> ParseGeoJsonPolygon(std::string_view text) {
  json doc = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return absl::InvalidArgumentError("GeoJSON: not valid JSON");
  if (!doc.is_object()) return absl::InvalidArgumentError("GeoJSON: the document must be an object");
  const auto type = doc.find("type");
  if (type == doc.end() || !type->is_string()) return FieldError("type", "missing or not a string");
  const std::string kind = type->get<std::string>();
  if (kind == "Feature") return ParseFeature(doc, "feature");
  if (kind == "FeatureCollection") {
    const auto features = doc.find("features");
    if (features == doc.end() || !features->is_array()) {
      return FieldError("features", "missing or not an array");
    }
    if (features->size() != 1) {
      return FieldError("features", absl::StrCat("expected exactly one Polygon feature, got ", features->size()));
    }
    absl::StatusOr<GeoJsonPolygon> out = ParseFeature((*features)[0], "features[0]");
    if (!out.ok() || !out->crs.empty()) return out;
    absl::StatusOr<std::string> crs = DeclaredCrs(doc, "");  // the collection's own "crs"
    if (!crs.ok()) return crs.status();
    out->crs = *crs;
    return out;
  }
  GeoJsonPolygon out;
  out.path = "geometry";
  absl::StatusOr<Rings> rings = ParsePolygon(doc, out.path);
  if (!rings.ok()) return rings.status();
  out.rings = *std::move(rings);
  absl::StatusOr<std::string> crs = DeclaredCrs(doc, "");
  if (!crs.ok()) return crs.status();
  out.crs = *crs;
  return out;
}

absl::StatusOr<Region> ParseGeoJsonRegion(std::string_view text) {
  absl::StatusOr<GeoJsonPolygon> polygon = ParseGeoJsonPolygon(text);
  if (!polygon.ok()) return polygon.status();
  absl::StatusOr<Region> region = MakeRegion(polygon->rings);
  if (!region.ok()) return FieldError(polygon->path + ".coordinates", region.status().message());
  return region;
}

std::string RegionToGeoJson(const Region& region) {
  std::string out = R"({"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[)";
  AppendRing(out, region.outer);
  out += ",";
  AppendRing(out, region.hole);
  out += "]}}";
  return out;
}

}  // namespace covplan
