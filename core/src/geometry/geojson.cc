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

absl::StatusOr<Region> ParsePolygon(const json& geometry, const std::string& path) {
  if (!geometry.is_object()) return FieldError(path, "geometry must be an object");
  const auto type = geometry.find("type");
  if (type == geometry.end() || !type->is_string()) {
    return FieldError(path + ".type", "missing or not a string");
  }
  const std::string kind = type->get<std::string>();
  if (kind == "MultiPolygon") {
    return FieldError(path + ".type",
                      "MultiPolygon is not supported: give one Polygon with one interior ring");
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
  absl::StatusOr<Region> region = MakeRegion(rings);
  if (!region.ok()) return FieldError(path + ".coordinates", region.status().message());
  return region;
}

absl::StatusOr<Region> ParseFeature(const json& feature, const std::string& path) {
  const auto geometry = feature.find("geometry");
  if (geometry == feature.end() || geometry->is_null()) {
    return FieldError(path + ".geometry", "missing: the feature has no geometry");
  }
  return ParsePolygon(*geometry, path + ".geometry");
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

absl::StatusOr<Region> ParseGeoJsonRegion(std::string_view text) {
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
      return FieldError("features", absl::StrCat("expected exactly one Polygon feature, got ",
                                                 features->size()));
    }
    return ParseFeature((*features)[0], "features[0]");
  }
  return ParsePolygon(doc, "geometry");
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
