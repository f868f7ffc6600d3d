#include "covplan/server/report_inbox.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "covplan/api/convert.h"
#include "covplan/geometry/nearest_free_point.h"
#include "covplan/server/untrusted_text.h"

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

ReportInbox::ReportInbox(Region region, std::shared_ptr<const AnnulusMap> map, double tolerance, double max_age_s)
    : region_(std::move(region)),
      map_(std::move(map)),
      // Far below any report's noise, far above the rounding of a point location.
      inset_(1e-6 * BoundingDiagonal(region_.outer)),
      tolerance_(tolerance),
      max_age_s_(max_age_s) {}

void ReportInbox::SetLimits(double tolerance, double max_age_s) {
  MutexLock lock(&mu_);
  tolerance_ = tolerance;
  max_age_s_ = max_age_s;
}

void ReportInbox::AddAgent(const std::string& id) {
  MutexLock lock(&mu_);
  known_.emplace(id, 0);
}

namespace {

std::string Utc(int64_t unix_ms) {
  return absl::FormatTime("%Y-%m-%dT%H:%M:%E3SZ", absl::FromUnixMillis(unix_ms), absl::UTCTimeZone());
}

}  // namespace

std::string ReportInbox::CheckSelf(const v1::AgentReport& report, const std::string& at, Report* taken) const {
  if (report.has_time()) {
    const google::protobuf::Timestamp& t = report.time();
    // The Timestamp's own range (years 1 to 9999), as its JSON form has it.
    if (t.seconds() < -62135596800 || t.seconds() > 253402300799 || t.nanos() < 0 || t.nanos() > 999999999) {
      return at + ".time: not a valid timestamp";
    }
    const int64_t ms = t.seconds() * 1000 + t.nanos() / 1000000;
    const double ahead_s = 1e-3 * static_cast<double>(ms - taken->unix_ms);
    if (ahead_s > kMaxReportLeadS) {
      return absl::StrFormat(
          "%s.time: %s is %.3f s ahead of the server's clock (%s), more than %g s: check the "
          "robot's clock",
          at, Utc(ms), ahead_s, Utc(taken->unix_ms), kMaxReportLeadS);
    }
    if (-ahead_s > max_age_s_) {
      return absl::StrFormat(
          "%s.time: %s is %.3f s old, older than the session's lost_after_s (%g s): the agent "
          "would be lost on it",
          at, Utc(ms), -ahead_s, max_age_s_);
    }
    const int64_t last = known_.at(report.agent_id());
    if (ms < last) {
      return absl::StrFormat("%s.time: %s is older than agent \"%s\"'s last accepted report (%s)", at, Utc(ms),
                             report.agent_id(), Utc(last));
    }
    // Ahead of the server's clock (within the lead): taken as now, so that the agent is not kept
    // alive by its clock's drift.
    const int64_t taken_ms = std::min(ms, taken->unix_ms);
    taken->at -= std::chrono::milliseconds(taken->unix_ms - taken_ms);
    taken->unix_ms = taken_ms;
  }
  if (report.has_heading() && !std::isfinite(report.heading())) return at + ".heading: not a finite number";
  if (report.has_covariance()) {
    const v1::PositionCovariance& c = report.covariance();
    if (!std::isfinite(c.xx()) || !std::isfinite(c.xy()) || !std::isfinite(c.yy())) {
      return at + ".covariance: has a NaN or infinite entry";
    }
    // Positive semi-definite, to rounding: both variances and the determinant not negative.
    if (c.xx() < 0 || c.yy() < 0 || c.xx() * c.yy() - c.xy() * c.xy() < -1e-12 * (c.xx() * c.yy() + 1e-300)) {
      return absl::StrFormat("%s.covariance: [[%g, %g], [%g, %g]] is not a covariance (positive semi-definite)", at,
                             c.xx(), c.xy(), c.xy(), c.yy());
    }
    taken->variance = 0.5 * (c.xx() + c.yy());
  }
  if (report.has_battery() && !(report.battery() >= 0 && report.battery() <= 1)) {
    return absl::StrFormat("%s.battery: %g is not a state of charge in [0, 1]", at, report.battery());
  }
  if (report.operating_mode().size() > kMaxOperatingModeBytes) {
    return absl::StrCat(at, ".operating_mode: ", report.operating_mode().size(), " bytes, more than ",
                        kMaxOperatingModeBytes);
  }
  if (report.error().size() > kMaxReportErrorBytes) {
    return absl::StrCat(at, ".error: ", report.error().size(), " bytes, more than ", kMaxReportErrorBytes);
  }
  if (!IsValidUtf8(report.operating_mode())) return at + ".operating_mode: not valid UTF-8";
  if (!IsValidUtf8(report.error())) return at + ".error: not valid UTF-8";
  taken->self.set_agent_id(report.agent_id());
  if (report.has_heading()) taken->self.set_heading(report.heading());
  if (report.has_covariance()) *taken->self.mutable_covariance() = report.covariance();
  if (report.has_battery()) taken->self.set_battery(report.battery());
  taken->self.set_operating_mode(report.operating_mode());
  taken->self.set_error(report.error());
  return "";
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
  if (std::string problem = CheckSelf(report, at, taken); !problem.empty()) {
    out.set_error(std::move(problem));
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
  // The server's clock at `at`, UTC.
  const int64_t unix_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                              std::chrono::system_clock::now().time_since_epoch() - (Clock::now() - at))
                              .count();
  for (int i = 0; i < request.reports_size(); ++i) {
    Report taken;
    taken.at = at;
    taken.unix_ms = unix_ms;
    results.push_back(Check(request.reports(i), i, message, &taken));
    if (results.back().outcome() == v1::REPORT_REJECTED) continue;
    const std::string& id = request.reports(i).agent_id();
    int64_t& last = known_[id];
    last = std::max(last, taken.unix_ms);
    // The newest measurement of the agent waits (reports without a time are newest as received).
    auto [it, inserted] = pending_.try_emplace(id, taken);
    if (!inserted && taken.unix_ms >= it->second.unix_ms) it->second = std::move(taken);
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
