#include "covplan/server/report_inbox.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "covplan/api/convert.h"
#include "covplan/geometry/nearest_free_point.h"

namespace covplan {

int MaxReportsPerMessage(int agents) {
  if (agents < 0) return kMaxReportsPerMessage;
  return std::min(kMaxReportsPerMessage, std::max(kMinReportsPerMessage, kReportsPerAgent * agents));
}

absl::Status CheckReportCount(int reports, int agents) {
  const int limit = MaxReportsPerMessage(agents);
  if (reports <= limit) return absl::OkStatus();
  if (agents < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("reports: ", reports, " in one message; a message takes at most ", limit));
  }
  return absl::InvalidArgumentError(absl::StrCat("reports: ", reports, " in one message; a session of ", agents,
                                                 " agents takes at most ", limit, " (", kReportsPerAgent,
                                                 " an agent, at least ", kMinReportsPerMessage, ")"));
}

ReportInbox::ReportInbox(Region region, std::shared_ptr<const AnnulusMap> map, double tolerance)
    : region_(std::move(region)),
      map_(std::move(map)),
      // Far below any report's noise, far above the rounding of a point location.
      inset_(1e-6 * BoundingDiagonal(region_.outer)),
      tolerance_(tolerance) {}

void ReportInbox::SetTolerance(double tolerance) {
  MutexLock lock(&mu_);
  tolerance_ = tolerance;
}

void ReportInbox::AddAgent(const std::string& id) {
  MutexLock lock(&mu_);
  known_.insert(id);
}

void ReportInbox::RemoveAgent(const std::string& id) {
  MutexLock lock(&mu_);
  known_.erase(id);
  pending_.erase(id);
}

v1::ReportResult ReportInbox::Check(const v1::AgentReport& report, int index, int64_t message, Report* taken) const {
  v1::ReportResult out;
  out.set_message(message);
  out.set_index(index);
  out.set_agent_id(report.agent_id());
  out.set_outcome(v1::REPORT_REJECTED);
  const std::string at = absl::StrCat("reports[", index, "]");
  if (!known_.count(report.agent_id())) {
    out.set_error(absl::StrCat(at, ".agent_id: no agent \"", report.agent_id(), "\" in this session"));
    return out;
  }
  if (!report.has_position()) {
    out.set_error(at + ".position: missing");
    return out;
  }
  const Eigen::Vector2d p(report.position().x(), report.position().y());
  if (!p.allFinite()) {
    out.set_error(at + ".position: has a NaN or infinite coordinate");
    return out;
  }
  const FreePoint free = NearestFreePoint(region_, p, inset_);
  out.set_distance(free.distance);
  if (free.moved && free.distance > tolerance_) {
    out.set_error(absl::StrFormat("%s.position: (%.3f, %.3f) is %.3f m outside the region, beyond the %.3g m tolerance",
                                  at, p.x(), p.y(), free.distance, tolerance_));
    return out;
  }
  Eigen::MatrixX2d q(1, 2);
  q.row(0) = free.point.transpose();
  absl::StatusOr<Eigen::MatrixX2d> w = map_->ToAnnulus(q);
  if (!w.ok()) {
    // Inside the polygon but not in the map's mesh: only a point within rounding of the boundary.
    out.set_error(absl::StrFormat("%s.position: (%.3f, %.3f) cannot be placed on the map", at, p.x(), p.y()));
    return out;
  }
  out.set_outcome(free.moved ? v1::REPORT_PROJECTED : v1::REPORT_ACCEPTED);
  *out.mutable_position() = ToPoint(free.point);
  taken->world = free.point;
  taken->annulus = w->row(0).transpose();
  taken->outcome = out.outcome();
  taken->offset = free.distance;
  return out;
}

absl::Status ReportInbox::CheckCount(int reports) const {
  MutexLock lock(&mu_);
  return CheckReportCount(reports, static_cast<int>(known_.size()));
}

std::vector<v1::ReportResult> ReportInbox::Post(const v1::DriveRequest& request, int64_t message,
                                                Clock::time_point at) {
  std::vector<v1::ReportResult> results;
  MutexLock lock(&mu_);
  if (absl::Status count = CheckReportCount(request.reports_size(), static_cast<int>(known_.size())); !count.ok()) {
    return RejectMessage(message, count);
  }
  results.reserve(request.reports_size());
  for (int i = 0; i < request.reports_size(); ++i) {
    Report taken;
    taken.at = at;
    results.push_back(Check(request.reports(i), i, message, &taken));
    if (results.back().outcome() != v1::REPORT_REJECTED) pending_[request.reports(i).agent_id()] = taken;
  }
  return results;
}

std::map<std::string, ReportInbox::Report> ReportInbox::TakeAll() {
  std::map<std::string, Report> out;
  MutexLock lock(&mu_);
  out.swap(pending_);
  return out;
}

std::vector<v1::ReportResult> RejectAll(const v1::DriveRequest& request, int64_t message, const std::string& error) {
  if (absl::Status count = CheckReportCount(request.reports_size(), -1); !count.ok()) {
    return RejectMessage(message, count);
  }
  std::vector<v1::ReportResult> out;
  out.reserve(request.reports_size());
  for (int i = 0; i < request.reports_size(); ++i) {
    v1::ReportResult r;
    r.set_message(message);
    r.set_index(i);
    r.set_agent_id(request.reports(i).agent_id());
    r.set_outcome(v1::REPORT_REJECTED);
    r.set_error(error);
    out.push_back(std::move(r));
  }
  return out;
}

std::vector<v1::ReportResult> RejectMessage(int64_t message, const absl::Status& why) {
  v1::ReportResult r;
  r.set_message(message);
  r.set_index(-1);
  r.set_outcome(v1::REPORT_REJECTED);
  r.set_error(std::string(why.message()));
  std::vector<v1::ReportResult> out;
  out.push_back(std::move(r));
  return out;
}

}  // namespace covplan
