#include "covplan/crs/site_frame.h"

#include <proj.h>

#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "covplan/sync/mutex.h"

namespace covplan {
namespace {

constexpr double kDegree = M_PI / 180;

struct ContextDeleter {
  void operator()(PJ_CONTEXT* c) const { proj_context_destroy(c); }
};
struct PjDeleter {
  void operator()(PJ* p) const { proj_destroy(p); }
};
using Context = std::unique_ptr<PJ_CONTEXT, ContextDeleter>;
using Pj = std::unique_ptr<PJ, PjDeleter>;

std::string ProjError(PJ_CONTEXT* ctx) {
  const int code = proj_context_errno(ctx);
  return code ? proj_context_errno_string(ctx, code) : "unknown error";
}

// A transformation from `from` to `to` with longitude/latitude in that order whatever the CRS's
// own axis order (EPSG:4326 is latitude first).
absl::StatusOr<Pj> Transformation(PJ_CONTEXT* ctx, const std::string& from, const std::string& to) {
  Pj raw(proj_create_crs_to_crs(ctx, from.c_str(), to.c_str(), nullptr));
  if (!raw)
    return absl::InvalidArgumentError(absl::StrCat("frame.crs: PROJ does not know \"", from, "\": ", ProjError(ctx)));
  Pj normalized(proj_normalize_for_visualization(ctx, raw.get()));
  if (!normalized) return absl::InvalidArgumentError(absl::StrCat("frame.crs: \"", from, "\": ", ProjError(ctx)));
  return normalized;
}

}  // namespace

struct SiteFrame::Impl {
  FrameSpec spec;
  bool local = true;
  double cos_r = 1, sin_r = 0;
  Context ctx;
  Pj to_tmerc;       // input -> transverse Mercator centred on the origin (not for "local")
  mutable Mutex mu;  // PROJ objects are not for concurrent use
};

SiteFrame::SiteFrame(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SiteFrame::SiteFrame(SiteFrame&&) noexcept = default;
SiteFrame& SiteFrame::operator=(SiteFrame&&) noexcept = default;
SiteFrame::~SiteFrame() = default;

absl::StatusOr<SiteFrame> SiteFrame::Create(const FrameSpec& spec) {
  if (spec.crs.empty()) return absl::InvalidArgumentError("frame.crs: missing");
  if (!spec.origin || !spec.origin->allFinite())
    return absl::InvalidArgumentError("frame.origin: missing or not finite");
  if (!std::isfinite(spec.rotation_deg)) return absl::InvalidArgumentError("frame.rotation_deg: not a finite number");
  auto impl = std::make_unique<Impl>();
  impl->spec = spec;
  impl->cos_r = std::cos(spec.rotation_deg * kDegree);
  impl->sin_r = std::sin(spec.rotation_deg * kDegree);
  impl->local = spec.crs == "local";
  if (!impl->local) {
    impl->ctx.reset(proj_context_create());
    if (!impl->ctx) return absl::InternalError("PROJ: no context");
    // The origin in longitude/latitude centres the transverse Mercator.
    Eigen::Vector2d lon_lat = *spec.origin;
    if (spec.crs != "EPSG:4326") {
      absl::StatusOr<Pj> to_geographic = Transformation(impl->ctx.get(), spec.crs, "EPSG:4326");
      if (!to_geographic.ok()) return to_geographic.status();
      PJ_COORD c = proj_trans(to_geographic->get(), PJ_FWD, proj_coord(spec.origin->x(), spec.origin->y(), 0, 0));
      if (!std::isfinite(c.xy.x) || !std::isfinite(c.xy.y) || c.xy.x == HUGE_VAL) {
        return absl::InvalidArgumentError(absl::StrCat("frame.origin: not a point of ", spec.crs));
      }
      lon_lat = Eigen::Vector2d(c.xy.x, c.xy.y);
    }
    if (!(std::abs(lon_lat.y()) <= 89.9 && std::abs(lon_lat.x()) <= 360)) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "frame.origin: longitude %.9g, latitude %.9g is not a site covplan can place (|latitude| above 89.9)",
          lon_lat.x(), lon_lat.y()));
    }
    const std::string tmerc =
        absl::StrFormat("+proj=tmerc +lat_0=%.12f +lon_0=%.12f +k=1 +x_0=0 +y_0=0 +ellps=WGS84 +units=m +type=crs",
                        lon_lat.y(), lon_lat.x());
    absl::StatusOr<Pj> to_tmerc = Transformation(impl->ctx.get(), spec.crs, tmerc);
    if (!to_tmerc.ok()) return to_tmerc.status();
    impl->to_tmerc = std::move(*to_tmerc);
  }
  return SiteFrame(std::move(impl));
}

const FrameSpec& SiteFrame::spec() const { return impl_->spec; }

bool SiteFrame::identity() const {
  return impl_->local && impl_->spec.rotation_deg == 0 && impl_->spec.origin->isZero(0);
}

absl::StatusOr<Eigen::MatrixX2d> SiteFrame::ToLocal(const Eigen::MatrixX2d& points) const {
  const Impl& f = *impl_;
  Eigen::MatrixX2d out(points.rows(), 2);
  MutexLock lock(&f.mu);
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    Eigen::Vector2d p;
    if (f.local) {
      p = points.row(i).transpose() - *f.spec.origin;
    } else {
      PJ_COORD c = proj_trans(f.to_tmerc.get(), PJ_FWD, proj_coord(points(i, 0), points(i, 1), 0, 0));
      if (!std::isfinite(c.xy.x) || !std::isfinite(c.xy.y) || std::abs(c.xy.x) > 1e7) {
        return absl::InvalidArgumentError(absl::StrFormat("points[%d]: (%.9g, %.9g) cannot be placed in %s", i,
                                                          points(i, 0), points(i, 1), f.spec.crs));
      }
      p = Eigen::Vector2d(c.xy.x, c.xy.y);
    }
    // Turned so that the local x axis points rotation_deg counter-clockwise from east.
    out.row(i) << f.cos_r * p.x() + f.sin_r * p.y(), -f.sin_r * p.x() + f.cos_r * p.y();
  }
  return out;
}

absl::StatusOr<Eigen::MatrixX2d> SiteFrame::ToInput(const Eigen::MatrixX2d& points) const {
  const Impl& f = *impl_;
  Eigen::MatrixX2d out(points.rows(), 2);
  MutexLock lock(&f.mu);
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    if (!points.row(i).allFinite()) return absl::InvalidArgumentError(absl::StrFormat("points[%d]: not finite", i));
    const Eigen::Vector2d q = points.row(i).transpose();
    const Eigen::Vector2d p(f.cos_r * q.x() - f.sin_r * q.y(), f.sin_r * q.x() + f.cos_r * q.y());
    if (f.local) {
      out.row(i) = (p + *f.spec.origin).transpose();
      continue;
    }
    PJ_COORD c = proj_trans(f.to_tmerc.get(), PJ_INV, proj_coord(p.x(), p.y(), 0, 0));
    if (!std::isfinite(c.xy.x) || !std::isfinite(c.xy.y) || c.xy.x == HUGE_VAL) {
      return absl::InvalidArgumentError(
          absl::StrFormat("points[%d]: (%.9g, %.9g) m is beyond %s", i, q.x(), q.y(), f.spec.crs));
    }
    out.row(i) << c.xy.x, c.xy.y;
  }
  return out;
}

absl::StatusOr<FrameSpec> ResolveFrame(const std::vector<std::vector<Eigen::Vector2d>>& rings,
                                       const FrameSpec& requested, const std::string& declared,
                                       std::string* detected_by) {
  FrameSpec out = requested;
  std::string by = "request";
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const auto& ring : rings) {
    for (const Eigen::Vector2d& p : ring) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  }
  if (out.crs.empty() && !declared.empty()) {
    out.crs = declared;
    by = "geojson";
  }
  if (out.crs.empty()) {
    by = "coordinates";
    const bool in_range = lo.x() >= -180 && hi.x() <= 180 && lo.y() >= -90 && hi.y() <= 90;
    out.crs = in_range && (hi - lo).maxCoeff() < 1.0 ? "EPSG:4326" : "local";
  }
  // "urn:ogc:def:crs:OGC:1.3:CRS84" and "OGC:CRS84" are longitude/latitude too; one spelling.
  if (out.crs == "urn:ogc:def:crs:OGC:1.3:CRS84" || out.crs == "OGC:CRS84" || out.crs == "CRS84" ||
      out.crs == "urn:ogc:def:crs:EPSG::4326" || out.crs == "epsg:4326" || out.crs == "WGS84") {
    out.crs = "EPSG:4326";
  }
  if (!out.origin) {
    if (out.crs == "local") {
      out.origin = Eigen::Vector2d::Zero();
    } else {
      const double grid = out.crs == "EPSG:4326" ? 1e-7 : 1e-3;
      const Eigen::Vector2d centre = 0.5 * (lo + hi);
      out.origin = Eigen::Vector2d(std::round(centre.x() / grid) * grid, std::round(centre.y() / grid) * grid);
    }
  }
  if (detected_by) *detected_by = by;
  return out;
}

}  // namespace covplan
