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
    return FieldError(path + ".type",
                      "a site must be one Polygon (its interior rings the obstacles); a MultiPolygon is allowed for "
                      "keep-out zones (\"properties\": {\"role\": \"keep-out\"})");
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

// The feature's "centre" (or "center") property: a position of 2 numbers.
absl::Status ParseCentre(const json& feature, const std::string& path, GeoJsonPolygon& out) {
  const auto properties = feature.find("properties");
  if (properties == feature.end() || !properties->is_object()) return absl::OkStatus();
  for (const char* name : {"centre", "center"}) {
    const auto centre = properties->find(name);
    if (centre == properties->end() || centre->is_null()) continue;
    const std::string at = absl::StrCat(path, ".properties.", name);
    if (out.centre) return FieldError(at, "give the centre once (\"centre\" or \"center\")");
    if (!centre->is_array() || centre->size() != 2 || !(*centre)[0].is_number() || !(*centre)[1].is_number()) {
      return FieldError(at, "must be a position [x, y] of 2 numbers, in the site's coordinates");
    }
    const Eigen::Vector2d p((*centre)[0].get<double>(), (*centre)[1].get<double>());
    if (!p.allFinite()) return FieldError(at, "coordinate is not finite");
    out.centre = p;
    out.centre_path = at;
  }
  return absl::OkStatus();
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
  if (absl::Status s = ParseCentre(feature, path, out); !s.ok()) return s;
  return out;
}

// The feature's role: "site" (the default) or "keep-out".
absl::StatusOr<bool> IsKeepOut(const json& feature, const std::string& path) {
  const auto properties = feature.find("properties");
  if (properties == feature.end() || !properties->is_object()) return false;
  const auto role = properties->find("role");
  if (role == properties->end() || role->is_null()) return false;
  if (!role->is_string() || (role->get<std::string>() != "keep-out" && role->get<std::string>() != "site")) {
    return FieldError(path + ".properties.role", "must be \"site\" or \"keep-out\"");
  }
  return role->get<std::string>() == "keep-out";
}

// A keep-out feature's polygons (a Polygon or a MultiPolygon), each one exterior ring.
absl::Status AppendKeepOut(const json& feature, const std::string& path, GeoJsonPolygon& out) {
  const auto geometry = feature.find("geometry");
  if (geometry == feature.end() || !geometry->is_object())
    return FieldError(path + ".geometry", "missing or not an object");
  const std::string at = path + ".geometry";
  const auto type = geometry->find("type");
  if (type == geometry->end() || !type->is_string()) return FieldError(at + ".type", "missing or not a string");
  const std::string kind = type->get<std::string>();
  const auto coordinates = geometry->find("coordinates");
  if (coordinates == geometry->end() || !coordinates->is_array()) {
    return FieldError(at + ".coordinates", "missing or not an array");
  }
  std::vector<std::pair<const json*, std::string>> polygons;
  if (kind == "Polygon") {
    polygons.emplace_back(&*coordinates, at + ".coordinates");
  } else if (kind == "MultiPolygon") {
    for (size_t i = 0; i < coordinates->size(); ++i) {
      polygons.emplace_back(&(*coordinates)[i], absl::StrCat(at, ".coordinates[", i, "]"));
    }
  } else {
    return FieldError(at + ".type",
                      absl::StrCat("a keep-out zone must be a Polygon or a MultiPolygon, got \"", kind, "\""));
  }
  for (const auto& [polygon, where] : polygons) {
    if (!polygon->is_array() || polygon->empty())
      return FieldError(where, "a polygon must be an array of linear rings");
    if (polygon->size() > 1) {
      return FieldError(where,
                        "a keep-out zone with interior rings is not supported: give the zone as rings of its own");
    }
    absl::StatusOr<std::vector<Eigen::Vector2d>> ring = ParseRing((*polygon)[0], where + "[0]");
    if (!ring.ok()) return ring.status();
    out.rings.push_back(*std::move(ring));
    out.ring_names.push_back("keep-out zone " + where + "[0]");
  }
  return absl::OkStatus();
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
    // One site feature; the others keep-out zones.
    int site = -1;
    for (size_t i = 0; i < features->size(); ++i) {
      const std::string at = absl::StrCat("features[", i, "]");
      if (!(*features)[i].is_object()) return FieldError(at, "a feature must be an object");
      absl::StatusOr<bool> keep_out = IsKeepOut((*features)[i], at);
      if (!keep_out.ok()) return keep_out.status();
      if (*keep_out) continue;
      if (site >= 0) {
        return FieldError(at, absl::StrCat("a second site feature (features[", site,
                                           "] is the first): mark keep-out zones with \"properties\": {\"role\": "
                                           "\"keep-out\"}, give obstacles as interior rings of the site"));
      }
      site = static_cast<int>(i);
    }
    if (site < 0) {
      return FieldError("features", absl::StrCat("expected one Polygon feature for the site, got ", features->size(),
                                                 " features and none of them is the site"));
    }
    absl::StatusOr<GeoJsonPolygon> out = ParseFeature((*features)[site], absl::StrCat("features[", site, "]"));
    if (!out.ok()) return out;
    out->ring_names.assign(out->rings.size(), "");
    for (size_t i = 0; i < features->size(); ++i) {
      if (static_cast<int>(i) == site) continue;
      if (absl::Status s = AppendKeepOut((*features)[i], absl::StrCat("features[", i, "]"), *out); !s.ok()) return s;
    }
    if (!out->crs.empty()) return out;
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
  absl::StatusOr<Region> region = MakeRegion(polygon->rings, polygon->ring_names);
  if (!region.ok()) return FieldError(polygon->path + ".coordinates", region.status().message());
  if (polygon->centre) {
    if (absl::Status s = ChooseCentre(*region, *polygon->centre); !s.ok()) {
      return FieldError(polygon->centre_path, s.message());
    }
  }
  return region;
}

std::string RegionToGeoJson(const Region& region) {
  std::string out = R"({"type":"Feature","properties":{)";
  if (region.centre) {
    char buffer[96];
    std::snprintf(buffer, sizeof buffer, "\"centre\":[%.17g,%.17g]", region.centre->x(), region.centre->y());
    out += buffer;
  }
  out += R"(},"geometry":{"type":"Polygon","coordinates":[)";
  AppendRing(out, region.outer);
  if (!region.virtual_hole) {
    out += ",";
    AppendRing(out, region.hole);
  }
  for (const Ring& ring : region.other_holes) {
    out += ",";
    AppendRing(out, ring);
  }
  out += "]}}";
  return out;
}

}  // namespace covplan
