#include "covplan/api/region_record.h"

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "covplan/api/convert.h"
#include "covplan/geometry/geojson.h"

namespace covplan {
namespace {

using nlohmann::json;

std::vector<Eigen::Vector2d> RingPoints(const v1::Polyline& line) {
  std::vector<Eigen::Vector2d> points;
  for (const v1::Point& p : line.points()) points.emplace_back(p.x(), p.y());
  return points;
}

bool Identity(const FrameSpec& f) {
  return f.crs == "local" && f.rotation_deg == 0 && (!f.origin || f.origin->isZero(0));
}

absl::StatusOr<Ring> RingToInput(const SiteFrame& frame, const Ring& ring) {
  absl::StatusOr<Eigen::MatrixX2d> out = frame.ToInput(ring);
  if (!out.ok()) return out.status();
  return Ring(*out);
}

}  // namespace

absl::StatusOr<std::shared_ptr<const SiteFrame>> MakeSiteFrame(const FrameSpec& spec) {
  absl::StatusOr<SiteFrame> frame = SiteFrame::Create(spec);
  if (!frame.ok()) return frame.status();
  return std::make_shared<const SiteFrame>(std::move(*frame));
}

absl::StatusOr<RegionRecord> RegionFromRequest(const v1::CreateRegionRequest& request) {
  std::vector<std::vector<Eigen::Vector2d>> rings;
  std::vector<std::string> names;
  std::string declared, field;
  std::optional<Eigen::Vector2d> centre;
  std::string centre_field;
  Eigen::Vector2d centre_input = Eigen::Vector2d::Zero();  // as given, when a site frame moved it
  bool centre_moved = false;
  switch (request.geometry_case()) {
    case v1::CreateRegionRequest::kGeojson: {
      absl::StatusOr<GeoJsonPolygon> polygon = ParseGeoJsonPolygon(request.geojson());
      if (!polygon.ok()) return absl::InvalidArgumentError(absl::StrCat("geojson: ", polygon.status().message()));
      rings = std::move(polygon->rings);
      names = std::move(polygon->ring_names);
      declared = polygon->crs;
      field = absl::StrCat("geojson: ", polygon->path, ".coordinates");
      centre = polygon->centre;
      centre_field = absl::StrCat("geojson: ", polygon->centre_path);
      break;
    }
    case v1::CreateRegionRequest::kRings:
      rings = {RingPoints(request.rings().outer()), RingPoints(request.rings().hole())};
      field = "rings";
      break;
    default:
      return absl::InvalidArgumentError("geojson: missing (give the region as geojson or rings)");
  }
  if (request.has_centre()) {
    centre = Eigen::Vector2d(request.centre().x(), request.centre().y());
    centre_field = "centre";
  }
  FrameSpec requested;
  requested.crs = request.frame().crs();
  if (request.frame().has_origin())
    requested.origin = Eigen::Vector2d(request.frame().origin().x(), request.frame().origin().y());
  requested.rotation_deg = request.frame().rotation_deg();
  RegionRecord out;
  absl::StatusOr<FrameSpec> frame = ResolveFrame(rings, requested, declared, &out.detected_by);
  if (!frame.ok()) return frame.status();
  out.frame = *frame;
  if (!Identity(out.frame)) {
    absl::StatusOr<std::shared_ptr<const SiteFrame>> site = MakeSiteFrame(out.frame);
    if (!site.ok()) return site.status();
    for (auto& ring : rings) {
      Eigen::MatrixX2d points(static_cast<Eigen::Index>(ring.size()), 2);
      for (size_t i = 0; i < ring.size(); ++i) points.row(static_cast<Eigen::Index>(i)) = ring[i].transpose();
      absl::StatusOr<Eigen::MatrixX2d> local = (*site)->ToLocal(points);
      if (!local.ok()) return absl::InvalidArgumentError(absl::StrCat(field, ": ", local.status().message()));
      for (size_t i = 0; i < ring.size(); ++i) ring[i] = local->row(static_cast<Eigen::Index>(i)).transpose();
    }
    if (centre && centre->allFinite()) {
      centre_input = *centre;
      centre_moved = true;
      absl::StatusOr<Eigen::MatrixX2d> local = (*site)->ToLocal(Eigen::RowVector2d(centre->transpose()));
      if (!local.ok()) return absl::InvalidArgumentError(absl::StrCat(centre_field, ": ", local.status().message()));
      centre = local->row(0).transpose();
    }
  }
  absl::StatusOr<Region> region = MakeRegion(rings, names);
  if (!region.ok()) return absl::InvalidArgumentError(absl::StrCat(field, ": ", region.status().message()));
  if (centre) {
    if (absl::Status s = ChooseCentre(*region, *centre); !s.ok()) {
      // Points in the message are local metres: say what the caller's point was.
      const std::string given = !centre_moved ? ""
                                              : absl::StrCat(" (local metres; given as (", centre_input.x(), ", ",
                                                             centre_input.y(), ") in ", out.frame.crs, ")");
      return absl::InvalidArgumentError(absl::StrCat(centre_field, ": ", s.message(), given));
    }
  }
  out.region = CanonicalRegion(*region);
  return out;
}

std::string RegionRecordBody(const RegionRecord& record) {
  std::string geometry = RegionToGeoJson(record.region);
  if (Identity(record.frame)) return geometry;  // as before frames existed: the same text, the same id
  json doc = json::parse(geometry);
  doc["properties"]["covplan_frame"] = {{"crs", record.frame.crs},
                                        {"origin", {record.frame.origin->x(), record.frame.origin->y()}},
                                        {"rotation_deg", record.frame.rotation_deg}};
  return doc.dump(-1, ' ', false, json::error_handler_t::replace);
}

absl::StatusOr<RegionRecord> ParseRegionRecord(const std::string& body) {
  RegionRecord out;
  absl::StatusOr<Region> region = ParseGeoJsonRegion(body);
  if (!region.ok()) return absl::DataLossError(absl::StrCat("stored region unreadable: ", region.status().message()));
  out.region = *region;
  out.frame.crs = "local";
  out.frame.origin = Eigen::Vector2d::Zero();
  const json doc = json::parse(body, nullptr, false);
  if (doc.is_object() && doc.contains("properties") && doc["properties"].is_object() &&
      doc["properties"].contains("covplan_frame")) {
    const json& f = doc["properties"]["covplan_frame"];
    if (!f.is_object() || !f.value("crs", json()).is_string() || !f.value("origin", json()).is_array() ||
        f["origin"].size() != 2 || !f["origin"][0].is_number() || !f["origin"][1].is_number()) {
      return absl::DataLossError("stored region: covplan_frame unreadable");
    }
    out.frame.crs = f["crs"].get<std::string>();
    out.frame.origin = Eigen::Vector2d(f["origin"][0].get<double>(), f["origin"][1].get<double>());
    out.frame.rotation_deg = f.value("rotation_deg", 0.0);
  }
  return out;
}

std::string RegionRecordId(const RegionRecord& record) { return "rgn_" + Sha256Hex16(RegionRecordBody(record)); }

v1::Region RegionRecordToProto(const std::string& id, const RegionRecord& record, int64_t created_unix_ms) {
  v1::Region out;
  out.set_id(id);
  out.set_geojson(RegionToGeoJson(record.region));
  out.set_area(RegionArea(record.region));
  out.set_outer_vertices(static_cast<int32_t>(record.region.outer.rows()));
  out.set_hole_vertices(record.region.virtual_hole ? 0 : static_cast<int32_t>(record.region.hole.rows()));
  out.set_obstacles(ObstacleCount(record.region));
  if (record.region.centre) *out.mutable_centre() = ToPoint(*record.region.centre);
  SetTimestamp(created_unix_ms, out.mutable_create_time());
  v1::RegionFrame* frame = out.mutable_frame();
  frame->set_crs(record.frame.crs);
  if (record.frame.origin) *frame->mutable_origin() = ToPoint(*record.frame.origin);
  frame->set_rotation_deg(record.frame.rotation_deg);
  frame->set_detected_by(record.detected_by);
  if (!Identity(record.frame)) {
    absl::StatusOr<std::shared_ptr<const SiteFrame>> site = MakeSiteFrame(record.frame);
    if (site.ok()) {
      Region input = record.region;
      bool ok = true;
      for (Ring* ring : std::vector<Ring*>{&input.outer, &input.hole}) {
        absl::StatusOr<Ring> r = RingToInput(**site, *ring);
        ok = ok && r.ok();
        if (r.ok()) *ring = *std::move(r);
      }
      for (Ring& ring : input.other_holes) {
        absl::StatusOr<Ring> r = RingToInput(**site, ring);
        ok = ok && r.ok();
        if (r.ok()) ring = *std::move(r);
      }
      if (input.centre) {
        absl::StatusOr<Eigen::MatrixX2d> c = (*site)->ToInput(Eigen::RowVector2d(input.centre->transpose()));
        ok = ok && c.ok();
        if (c.ok()) input.centre = c->row(0).transpose();
      }
      if (ok) out.set_input_geojson(RegionToGeoJson(input));
    }
  }
  return out;
}

}  // namespace covplan
