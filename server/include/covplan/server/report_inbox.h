// Where a session's reports wait for its next planning step. Reports arrive on stream and HTTP
// threads; each is checked at once (a known agent, finite numbers, inside the region or within
// the session's tolerance of it, in which case it is moved to the nearest point inside) and gets
// its own result, so one bad report is refused for its agent only. Accepted reports replace the
// agent's earlier pending one: the planner takes the newest per agent.
//
//   ReportInbox inbox(region, map, 0.5);
//   std::vector<v1::ReportResult> results = inbox.Post(request, 1, now);
//   for (auto& [id, report] : inbox.TakeAll()) ...
#ifndef COVPLAN_SERVER_REPORT_INBOX_H_
#define COVPLAN_SERVER_REPORT_INBOX_H_

#include <chrono>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/base/thread_annotations.h"
#include "covplan/conformal/annulus_map.h"
#include "covplan/geometry/region.h"
#include "covplan/sync/mutex.h"
#include "covplan/v1/covplan.pb.h"

namespace covplan {

class ReportInbox {
 public:
  using Clock = std::chrono::steady_clock;
  struct Report {
    Eigen::Vector2d world = Eigen::Vector2d::Zero();    // metres, inside the region
    Eigen::Vector2d annulus = Eigen::Vector2d::Zero();  // its image
    v1::ReportOutcome outcome = v1::REPORT_ACCEPTED;
    double offset = 0;  // metres moved into the region
    Clock::time_point at{};
  };

  // region     the session's region, world metres
  // tolerance  metres outside the region within which a report is projected
  ReportInbox(Region region, std::shared_ptr<const AnnulusMap> map, double tolerance);

  void SetTolerance(double tolerance);
  void AddAgent(const std::string& id);
  void RemoveAgent(const std::string& id);  // drops its pending report too

  // One result per report of `request`; `message` numbers the request on its stream.
  std::vector<v1::ReportResult> Post(const v1::DriveRequest& request, int64_t message, Clock::time_point at);
  // The newest accepted report of every agent since the last call.
  std::map<std::string, Report> TakeAll();

 private:
  v1::ReportResult Check(const v1::AgentReport& report, int index, int64_t message, Report* taken) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const Region region_;
  const std::shared_ptr<const AnnulusMap> map_;
  const double inset_;  // metres a projected report goes inside the boundary
  mutable Mutex mu_;
  double tolerance_ ABSL_GUARDED_BY(mu_);
  std::set<std::string> known_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, Report> pending_ ABSL_GUARDED_BY(mu_);
};

// Every report of message `message` rejected with `error` (a message refused as a whole).
std::vector<v1::ReportResult> RejectAll(const v1::DriveRequest& request, int64_t message, const std::string& error);

}  // namespace covplan

#endif  // COVPLAN_SERVER_REPORT_INBOX_H_
