#include "covplan/api/input_coordinates.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "absl/strings/str_cat.h"

namespace covplan {
namespace {

// Converts every listed point in one batch (one lock and one PROJ pass).
absl::Status ToInput(const SiteFrame& frame, const std::vector<v1::Point*>& points) {
  Eigen::MatrixX2d local(static_cast<Eigen::Index>(points.size()), 2);
  for (size_t i = 0; i < points.size(); ++i) local.row(static_cast<Eigen::Index>(i)) << points[i]->x(), points[i]->y();
  absl::StatusOr<Eigen::MatrixX2d> input = frame.ToInput(local);
  if (!input.ok()) return input.status();
  for (size_t i = 0; i < points.size(); ++i) {
    points[i]->set_x((*input)(static_cast<Eigen::Index>(i), 0));
    points[i]->set_y((*input)(static_cast<Eigen::Index>(i), 1));
  }
  return absl::OkStatus();
}

// Every listed point to local metres in one batch; an error names the first point PROJ cannot
// transform by its entry in `names`.
absl::Status FromInput(const SiteFrame& frame, const std::vector<v1::Point*>& points,
                       const std::vector<std::string>& names) {
  if (points.empty()) return absl::OkStatus();
  Eigen::MatrixX2d input(static_cast<Eigen::Index>(points.size()), 2);
  for (size_t i = 0; i < points.size(); ++i) {
    input.row(static_cast<Eigen::Index>(i)) << points[i]->x(), points[i]->y();
    if (!input.row(static_cast<Eigen::Index>(i)).allFinite()) {
      return absl::InvalidArgumentError(absl::StrCat(names[i], ": has a NaN or infinite coordinate"));
    }
  }
  absl::StatusOr<Eigen::MatrixX2d> local = frame.ToLocal(input);
  if (!local.ok()) {
    // Which one: each alone (the batch's error counts points, not fields).
    for (size_t i = 0; i < points.size(); ++i) {
      if (!frame.ToLocal(input.row(static_cast<Eigen::Index>(i))).ok()) {
        return absl::InvalidArgumentError(absl::StrCat(
            names[i], ": (", input(static_cast<Eigen::Index>(i), 0), ", ", input(static_cast<Eigen::Index>(i), 1),
            ") cannot be transformed from the region's ", frame.spec().crs, " to its local frame"));
      }
    }
    return local.status();
  }
  for (size_t i = 0; i < points.size(); ++i) {
    points[i]->set_x((*local)(static_cast<Eigen::Index>(i), 0));
    points[i]->set_y((*local)(static_cast<Eigen::Index>(i), 1));
  }
  return absl::OkStatus();
}

absl::Status RasterFromInput(const SiteFrame& frame, v1::Raster* raster, const std::string& field, int64_t max_cells) {
  const int w = raster->width(), h = raster->height();
  const int64_t cells = int64_t{w} * h;
  if (max_cells > 0 && cells > max_cells) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": a raster of ", w, " x ", h, " = ", cells,
                                                   " cells, more than the server's ", max_cells,
                                                   " (--max-raster-cells); resample it coarser"));
  }
  // The raster's own checks (shape, values) come later, on the metric raster; only what the
  // resampling needs is checked here.
  if (raster->bounds_size() != 4 || w < 2 || h < 2 || raster->values_size() != w * h) {
    return absl::InvalidArgumentError(
        absl::StrCat(field,
                     ".raster: needs 4 bounds and width x height values (width and height at least 2) to be resampled "
                     "from the input coordinates"));
  }
  const double x0 = raster->bounds(0), y0 = raster->bounds(1), x1 = raster->bounds(2), y1 = raster->bounds(3);
  if (!(x1 > x0) || !(y1 > y0)) {
    return absl::InvalidArgumentError(absl::StrCat(field, ".raster.bounds: xmax and ymax must exceed xmin and ymin"));
  }
  // The local bounding box of the input box's edges, 16 points a side.
  const int k = 16;
  Eigen::MatrixX2d edge(4 * k, 2);
  for (int i = 0; i < k; ++i) {
    const double t = static_cast<double>(i) / k;
    edge.row(i) << x0 + t * (x1 - x0), y0;
    edge.row(k + i) << x1, y0 + t * (y1 - y0);
    edge.row(2 * k + i) << x1 - t * (x1 - x0), y1;
    edge.row(3 * k + i) << x0, y1 - t * (y1 - y0);
  }
  absl::StatusOr<Eigen::MatrixX2d> box = frame.ToLocal(edge);
  if (!box.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ".raster.bounds: cannot be transformed to the local frame: ", box.status().message()));
  }
  const Eigen::Vector2d lo = box->colwise().minCoeff().transpose(), hi = box->colwise().maxCoeff().transpose();
  Eigen::MatrixX2d nodes(static_cast<Eigen::Index>(w) * h, 2);
  for (int i = 0; i < h; ++i) {
    for (int j = 0; j < w; ++j) {
      nodes.row(static_cast<Eigen::Index>(i) * w + j) << lo.x() + (hi.x() - lo.x()) * j / (w - 1),
          lo.y() + (hi.y() - lo.y()) * i / (h - 1);
    }
  }
  absl::StatusOr<Eigen::MatrixX2d> at = frame.ToInput(nodes);
  if (!at.ok()) return at.status();
  std::vector<double> values(static_cast<size_t>(w) * h, 0.0);
  auto sample = [&](int i, int j) { return raster->values(i * w + j); };
  for (Eigen::Index n = 0; n < nodes.rows(); ++n) {
    // Bilinear in the input grid; 0 outside it, as a raster is.
    const double u = ((*at)(n, 0) - x0) / (x1 - x0) * (w - 1), v = ((*at)(n, 1) - y0) / (y1 - y0) * (h - 1);
    if (!(u >= 0 && u <= w - 1 && v >= 0 && v <= h - 1)) continue;
    const int j = std::min(static_cast<int>(u), w - 2), i = std::min(static_cast<int>(v), h - 2);
    const double fu = u - j, fv = v - i;
    values[static_cast<size_t>(n)] = (1 - fv) * ((1 - fu) * sample(i, j) + fu * sample(i, j + 1)) +
                                     fv * ((1 - fu) * sample(i + 1, j) + fu * sample(i + 1, j + 1));
  }
  raster->clear_bounds();
  for (double b : {lo.x(), lo.y(), hi.x(), hi.y()}) raster->add_bounds(b);
  raster->mutable_values()->Assign(values.begin(), values.end());
  return absl::OkStatus();
}

}  // namespace

absl::Status PointFromInput(const SiteFrame& frame, v1::Point* point, const std::string& field) {
  return FromInput(frame, {point}, {field});
}

absl::Status PointsFromInput(const SiteFrame& frame, google::protobuf::RepeatedPtrField<v1::Point>* points,
                             const std::string& field) {
  std::vector<v1::Point*> all;
  std::vector<std::string> names;
  for (int i = 0; i < points->size(); ++i) {
    all.push_back(points->Mutable(i));
    names.push_back(absl::StrCat(field, "[", i, "]"));
  }
  return FromInput(frame, all, names);
}

absl::Status DensityFromInput(const SiteFrame& frame, v1::DensitySpec* density, const std::string& field,
                              int64_t max_raster_cells) {
  if (density->has_gaussian_mixture()) {
    std::vector<v1::Point*> means;
    std::vector<std::string> names;
    auto* components = density->mutable_gaussian_mixture()->mutable_components();
    for (int i = 0; i < components->size(); ++i) {
      means.push_back(components->Mutable(i)->mutable_mean());
      names.push_back(absl::StrCat(field, ".gaussian_mixture.components[", i, "].mean"));
    }
    return FromInput(frame, means, names);
  }
  if (density->has_raster()) return RasterFromInput(frame, density->mutable_raster(), field, max_raster_cells);
  return absl::OkStatus();
}

absl::Status SessionSpecFromInput(const SiteFrame& frame, v1::CreateSessionRequest* spec, int64_t max_raster_cells) {
  std::vector<v1::Point*> points;
  std::vector<std::string> names;
  for (int i = 0; i < spec->agents_size(); ++i) {
    if (!spec->agents(i).has_position()) continue;
    points.push_back(spec->mutable_agents(i)->mutable_position());
    names.push_back(absl::StrCat("agents[", i, "].position"));
  }
  if (absl::Status s = FromInput(frame, points, names); !s.ok()) return s;
  if (spec->has_density()) {
    if (absl::Status s = DensityFromInput(frame, spec->mutable_density(), "density", max_raster_cells); !s.ok()) {
      return s;
    }
  }
  spec->set_input_coordinates(false);
  return absl::OkStatus();
}

absl::Status PlanRequestFromInput(const SiteFrame& frame, v1::CreatePlanRequest* request, int64_t max_raster_cells) {
  if (absl::Status s = PointsFromInput(frame, request->mutable_start(), "start"); !s.ok()) return s;
  if (request->has_density()) {
    if (absl::Status s = DensityFromInput(frame, request->mutable_density(), "density", max_raster_cells); !s.ok()) {
      return s;
    }
  }
  return absl::OkStatus();
}

absl::Status PlanToInput(const SiteFrame& frame, v1::Plan* plan) {
  std::vector<v1::Point*> points;
  for (v1::Bar& bar : *plan->mutable_bars()) {
    for (v1::Point& p : *bar.mutable_polyline()) points.push_back(&p);
    for (v1::Polyline& piece : *bar.mutable_more_pieces()) {
      for (v1::Point& p : *piece.mutable_points()) points.push_back(&p);
    }
  }
  for (v1::Point& p : *plan->mutable_centroids()) points.push_back(&p);
  for (v1::Point& p : *plan->mutable_positions()) points.push_back(&p);
  for (v1::Polyline& path : *plan->mutable_paths()) {
    for (v1::Point& p : *path.mutable_points()) points.push_back(&p);
  }
  return ToInput(frame, points);
}

absl::Status FrameToInput(const SiteFrame& frame, v1::Frame* out) {
  std::vector<v1::Point*> points;
  for (v1::BarState& bar : *out->mutable_bars()) {
    for (v1::Point& p : *bar.mutable_polyline()) points.push_back(&p);
    for (v1::Polyline& piece : *bar.mutable_more_pieces()) {
      for (v1::Point& p : *piece.mutable_points()) points.push_back(&p);
    }
  }
  for (v1::AgentState& a : *out->mutable_agents()) {
    if (a.has_position()) points.push_back(a.mutable_position());
    if (a.has_target()) points.push_back(a.mutable_target());
    if (a.has_reported()) points.push_back(a.mutable_reported());
  }
  for (v1::ReportResult& r : *out->mutable_report_results()) {
    if (r.has_position()) points.push_back(r.mutable_position());
  }
  return ToInput(frame, points);
}

void ReportsFromInput(const SiteFrame& frame, v1::DriveRequest* request) {
  for (v1::AgentReport& r : *request->mutable_reports()) {
    if (!r.has_position()) continue;
    Eigen::MatrixX2d p(1, 2);
    p << r.position().x(), r.position().y();
    absl::StatusOr<Eigen::MatrixX2d> local = frame.ToLocal(p);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    r.mutable_position()->set_x(local.ok() ? (*local)(0, 0) : nan);
    r.mutable_position()->set_y(local.ok() ? (*local)(0, 1) : nan);
  }
}

}  // namespace covplan
