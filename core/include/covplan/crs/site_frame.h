// Where a site's coordinates come from and the local metric frame covplan plans in. A region is
// uploaded in its input CRS: WGS 84 longitude/latitude (RFC 7946 GeoJSON, "EPSG:4326"), another
// CRS PROJ knows ("EPSG:32633", UTM metres), or "local" planar metres. covplan maps, plans and
// streams in the local frame: metres east and north of an origin (a transverse Mercator centred
// on it, scale 1, WGS 84 ellipsoid; its scale is off by about x^2 / 2R^2 at x metres east or west
// of the origin, 1.2e-8 at 1 km), its x axis
// turned by a rotation (degrees counter-clockwise from east), so a fleet's own frame can be
// stated. For "local" input the frame is the input shifted to the origin and turned.
//
//   absl::StatusOr<SiteFrame> frame = SiteFrame::Create({"EPSG:4326", Eigen::Vector2d(13.4, 52.5), 0});
//   absl::StatusOr<Eigen::MatrixX2d> metres = frame->ToLocal(lon_lat);
#ifndef COVPLAN_CRS_SITE_FRAME_H_
#define COVPLAN_CRS_SITE_FRAME_H_

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"

namespace covplan {

struct FrameSpec {
  std::string crs;  // "local", "EPSG:4326" or any CRS string PROJ accepts; empty: not stated
  // The local frame's origin in input coordinates (longitude, latitude in degrees for EPSG:4326);
  // unset: ResolveFrame picks the centre of the region's bounding box.
  std::optional<Eigen::Vector2d> origin;
  double rotation_deg = 0;  // the local x axis, counter-clockwise from east (from input x for "local")
};

class SiteFrame {
 public:
  // InvalidArgument naming frame.crs / frame.origin / frame.rotation_deg when PROJ does not know
  // the CRS or the numbers are not finite. The origin must be set.
  static absl::StatusOr<SiteFrame> Create(const FrameSpec& spec);
  SiteFrame(SiteFrame&&) noexcept;
  SiteFrame& operator=(SiteFrame&&) noexcept;
  ~SiteFrame();

  // points  #P x 2 input coordinates -> #P x 2 local metres; InvalidArgument naming the first
  // point PROJ cannot transform.
  absl::StatusOr<Eigen::MatrixX2d> ToLocal(const Eigen::MatrixX2d& points) const;
  // points  #P x 2 local metres -> #P x 2 input coordinates.
  absl::StatusOr<Eigen::MatrixX2d> ToInput(const Eigen::MatrixX2d& points) const;

  const FrameSpec& spec() const;
  bool identity() const;  // "local" with origin (0, 0) and no rotation

 private:
  struct Impl;
  explicit SiteFrame(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The frame of a polygon as written: `requested` (from the API; crs "" = not stated) wins, then
// the CRS the GeoJSON declares, then the coordinates: longitude/latitude when every one lies in
// [-180, 180] x [-90, 90] and the polygon spans less than one degree each way (a site, not a
// continent), planar metres otherwise. An unset origin becomes the bounding box's centre
// (rounded to 1e-7 degrees or 1 mm; (0, 0) for "local" without one). `detected_by` says which
// rule decided: "request", "geojson" or "coordinates".
absl::StatusOr<FrameSpec> ResolveFrame(const std::vector<std::vector<Eigen::Vector2d>>& rings,
                                       const FrameSpec& requested, const std::string& declared,
                                       std::string* detected_by = nullptr);

}  // namespace covplan

#endif  // COVPLAN_CRS_SITE_FRAME_H_
