#include "covplan/api/input_coordinates.h"

#include <limits>
#include <vector>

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

}  // namespace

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
