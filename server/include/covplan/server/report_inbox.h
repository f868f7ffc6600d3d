// Where a session's reports wait for its next planning step. Reports arrive on stream and HTTP
// threads; each is checked at once (a known agent, finite numbers, inside the region or within
// the session's tolerance of it, in which case it is moved to the nearest point inside; a
// measurement time no older than the agent's last accepted report, not ahead of the server's
// clock by more than kMaxReportLead, not older than the session's lost_after_s; a covariance that
// is one; a battery in [0, 1]) and gets its own result, so one bad report is refused for its agent
// only. Accepted reports replace the agent's earlier pending one: the planner takes the newest per
// agent.
//
//   ReportInbox inbox(region, map, 0.5, 2.0);
//   std::vector<v1::ReportResult> results = inbox.Post(request, 1, now);
//   for (auto& [id, report] : inbox.TakeAll()) ...
#ifndef COVPLAN_SERVER_REPORT_INBOX_H_
#define COVPLAN_SERVER_REPORT_INBOX_H_

#include <chrono>
#include <cstddef>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "covplan/conformal/annulus_map.h"
#include "covplan/geometry/region.h"
#include "covplan/sync/mutex.h"
#include "covplan/v1/covplan.pb.h"

namespace covplan {

// The reports one message (a Drive message, a unary Report) may carry: kReportsPerAgent for each
// agent of the session, at least kMinReportsPerMessage (a fleet may send a few readings a robot at
// once), and never more than kMaxReportsPerMessage (checked before a message is relayed to the
// replica that runs the session). A message past its limit is refused whole, with one result
// (RejectMessage), so that a large message costs no more than a small one.
inline constexpr int kReportsPerAgent = 4;
inline constexpr int kMinReportsPerMessage = 16;
inline constexpr int kMaxReportsPerMessage = 4096;  // kReportsPerAgent x kMaxSessionAgents
// A REST report request's body, bytes: kMaxReportsPerMessage reports at 1 KiB of JSON each (a time, a
// covariance, a mode and an error included).
inline constexpr size_t kMaxReportBodyBytes = size_t{kMaxReportsPerMessage} * 1024;
// How far a report's time may be ahead of the server's clock (robots' clocks drift; a time further
// ahead is a wrong clock, and would hold the agent's later reports off as older).
inline constexpr double kMaxReportLeadS = 2;
// The filter's weight of a report of position variance v (m^2) is kReportVarianceScale / (that + v).
inline constexpr double kReportVarianceScale = 0.01;  // (0.1 m)^2
inline constexpr size_t kMaxOperatingModeBytes = 64;
inline constexpr size_t kMaxReportErrorBytes = 256;
int MaxReportsPerMessage(int agents);
// OK, or INVALID_ARGUMENT naming `reports`, the count and the limit for a session of `agents`
// agents (agents < 0: whatever the session, kMaxReportsPerMessage).
absl::Status CheckReportCount(int reports, int agents);

class ReportInbox {
 public:
  using Clock = std::chrono::steady_clock;
  struct Report {
    Eigen::Vector2d world = Eigen::Vector2d::Zero();    // metres, inside the region
    Eigen::Vector2d annulus = Eigen::Vector2d::Zero();  // its image
    v1::ReportOutcome outcome = v1::REPORT_ACCEPTED;
    double offset = 0;       // metres moved into the region
    Clock::time_point at{};  // when it was measured (its time), else received, on this clock
    int64_t unix_ms = 0;     // the same, UTC milliseconds
    double variance = 0;     // m^2, the covariance's mean diagonal (0: exact)
    v1::AgentReport self;    // what the robot said of itself: heading, covariance, battery, mode, error
  };

  // region     the session's region, world metres
  // tolerance  metres outside the region within which a report is projected
  // max_age_s  seconds: a report measured longer ago is refused (the session's lost_after_s)
  ReportInbox(Region region, std::shared_ptr<const AnnulusMap> map, double tolerance, double max_age_s);

  void SetLimits(double tolerance, double max_age_s);
  void AddAgent(const std::string& id);
  void RemoveAgent(const std::string& id);  // drops its pending report too

  // OK, or INVALID_ARGUMENT when `reports` is more than the session's agents take in one message.
  absl::Status CheckCount(int reports) const ABSL_LOCKS_EXCLUDED(mu_);
  // One result per report of `request`; `message` numbers the request on its stream. A request
  // past CheckCount gets one result (RejectMessage) and changes nothing.
  std::vector<v1::ReportResult> Post(const v1::DriveRequest& request, int64_t message, Clock::time_point at);
  // The newest accepted report of every agent since the last call.
  std::map<std::string, Report> TakeAll();

 private:
  // `taken` holds the receipt time (at, unix_ms) on entry.
  v1::ReportResult Check(const v1::AgentReport& report, int index, int64_t message, Report* taken) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // "" or the problem of the report's self-description (time, heading, covariance, battery, mode,
  // error), `taken` given its time and variance.
  std::string CheckSelf(const v1::AgentReport& report, const std::string& at, Report* taken) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const Region region_;
  const std::shared_ptr<const AnnulusMap> map_;
  const double inset_;  // metres a projected report goes inside the boundary
  mutable Mutex mu_;
  double tolerance_ ABSL_GUARDED_BY(mu_);
  double max_age_s_ ABSL_GUARDED_BY(mu_);
  // Every known agent, with the UTC milliseconds of its last accepted report (0: none yet).
  std::map<std::string, int64_t> known_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, Report> pending_ ABSL_GUARDED_BY(mu_);
};

// Every report of message `message` rejected with `error` (a message refused as a whole), one
// result each; a message past kMaxReportsPerMessage gets RejectMessage's one result instead.
std::vector<v1::ReportResult> RejectAll(const v1::DriveRequest& request, int64_t message, const std::string& error);
// The one result of message `message` refused whole: index -1, REPORT_REJECTED, the status's
// message as its error.
std::vector<v1::ReportResult> RejectMessage(int64_t message, const absl::Status& why);

}  // namespace covplan

#endif  // COVPLAN_SERVER_REPORT_INBOX_H_
