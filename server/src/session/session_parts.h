// What the files of Session's implementation share (server/src/session/): the plan a session
// steps (its map, model, dynamics and setpoints), the undo of an update, the effects an update
// leaves for after it is stored, and small helpers. Private to the covplan_live target.
//
//   MutexLock lock(&state_mu_);   LiveCoverage& live = *plan_->live;
#ifndef COVPLAN_SERVER_SRC_SESSION_SESSION_PARTS_H_
#define COVPLAN_SERVER_SRC_SESSION_SESSION_PARTS_H_

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <google/protobuf/timestamp.pb.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "covplan/server/session.h"

namespace covplan {

struct Session::Plan {
  Backend::RegionMap map;
  std::shared_ptr<const CoverageModel> model;
  std::optional<LiveCoverage> live;
  std::optional<SetpointTracker> setpoints;
};

struct Session::Undo {
  v1::CreateSessionRequest spec;
  std::vector<Agent> agents;
  std::shared_ptr<const CoverageModel> model;
  SetpointTracker setpoints;
  LiveSnapshot live;  // ids, bars, agents and time: LiveCoverage::Resume puts the dynamics back
  double period_s;
  int64_t revision;
  std::string dormant;
  std::optional<Clock::time_point> driven_since;
};

struct Session::Pending {
  std::vector<std::string> joined, left;                 // for the report inbox (and the trails of those who left)
  std::optional<double> report_tolerance, lost_after_s;  // set together
};

namespace session_internal {

// The error of `field`: "field: problem".
inline absl::Status Invalid(const std::string& field, const std::string& problem) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", problem));
}

// The wall clock now, UTC milliseconds.
inline int64_t UnixMillisNow() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// The wall clock now, as a protobuf timestamp.
inline void Now(google::protobuf::Timestamp* t) {
  const auto since = std::chrono::system_clock::now().time_since_epoch();
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(since).count();
  t->set_seconds(ns / 1000000000);
  t->set_nanos(static_cast<int32_t>(ns % 1000000000));
}

// The annulus position of a world start, or the field's error.
inline absl::StatusOr<Eigen::Vector2d> StartOf(const AnnulusMap& map, const v1::Point& p, const std::string& field) {
  Eigen::MatrixX2d q(1, 2);
  q << p.x(), p.y();
  absl::StatusOr<Eigen::MatrixX2d> w = map.ToAnnulus(q);
  if (!w.ok()) return Invalid(field, "is outside the region");
  return Eigen::Vector2d(w->row(0).transpose());
}

}  // namespace session_internal
}  // namespace covplan

#endif  // COVPLAN_SERVER_SRC_SESSION_SESSION_PARTS_H_
