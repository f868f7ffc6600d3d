// Assembles a live session's frame from the dynamics' snapshot and each agent's setpoint and
// last report: bars with their simplified world polylines (recomputed only for bars that moved,
// since a bar's preimage crosses every mesh edge once), agents in sector order then the lost ones.
//
//   FrameAssembler frames(1e-3 * diagonal);
//   std::shared_ptr<v1::Frame> f = frames.Assemble(id, revision, snapshot, agents, model);
#ifndef COVPLAN_SERVER_SESSION_FRAME_H_
#define COVPLAN_SERVER_SESSION_FRAME_H_

#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "covplan/coverage/coverage_model.h"
#include "covplan/coverage/live_coverage.h"
#include "covplan/coverage/setpoint_tracker.h"
#include "covplan/v1/covplan.pb.h"

namespace covplan {

// One agent as a frame shows it.
struct AgentView {
  std::string id;
  bool active = true;
  bool has_report = false;
  Eigen::Vector2d reported = Eigen::Vector2d::Zero();  // world metres, after projection
  v1::ReportOutcome last_report = v1::REPORT_OUTCOME_UNSPECIFIED;
  double report_offset = 0;                       // metres
  Setpoint setpoint;                              // active agents; a lost one's last (frames show it where it was)
  double max_speed = 0;                           // m/s
  v1::ControlMode control = v1::CONTROL_RUNNING;  // paused and stopped agents hold their setpoints
  int64_t last_report_unix_ms = 0;                // when the report behind `reported` was measured
  v1::AgentReport self;                           // what that report said of the robot (heading, battery, ...)
};

class FrameAssembler {
 public:
  // simplify_tolerance  metres a sent bar polyline may deviate from the exact preimage
  explicit FrameAssembler(double simplify_tolerance) : tolerance_(simplify_tolerance) {}

  // snapshot  the dynamics after the step, with targets; its ids are the active agents
  // agents    every agent of the session, in any order (active ones are looked up by id)
  // partition false when every agent is lost: no bars, no workloads
  std::shared_ptr<v1::Frame> Assemble(const std::string& session_id, int64_t revision, const LiveSnapshot& snapshot,
                                      const std::vector<AgentView>& agents, const CoverageModel& model, bool partition);
  // The agent left or was lost: its bar is gone.
  void Forget(const std::string& agent) { bars_.erase(agent); }

 private:
  struct BarCache {
    double angle = 0;
    std::vector<std::vector<v1::Point>> pieces;  // simplified, first piece first
  };
  const double tolerance_;
  std::map<std::string, BarCache> bars_;  // by the agent whose sector the bar starts
};

v1::SetpointMode SetpointModeOf(TrackMode mode);
// An agent's report's self-description (heading, covariance, battery, mode, error) into its
// state, and back (a resumed session's record).
void SelfReportFields(const v1::AgentReport& self, v1::AgentState* out);
void SelfReportFrom(const v1::AgentState& state, v1::AgentReport* self);

}  // namespace covplan

#endif  // COVPLAN_SERVER_SESSION_FRAME_H_
