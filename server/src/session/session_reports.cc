// A session's fleet: reports taken in, agents lost when silent and rejoining when they report.
#include "covplan/server/session.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "covplan/api/convert.h"
#include "covplan/api/input_coordinates.h"
#include "covplan/coverage/length_metric.h"
#include "session/session_parts.h"
#include "spdlog/spdlog.h"

namespace covplan {

std::vector<v1::ReportResult> Session::Report(const v1::DriveRequest& request, int64_t message) {
  return inbox_->Post(request, message, Clock::now());
}

double Session::OwnSpeed(const std::string& agent_id) const {
  for (const v1::AgentSpec& a : spec_.agents()) {
    if (a.id() == agent_id) return a.max_speed();
  }
  return 0;
}

absl::StatusOr<v1::ReportResponse> Session::ReportOnce(v1::DriveRequest request) {
  {
    MutexLock lock(&state_mu_);
    if (absl::Status s = RefuseIfFailed(); !s.ok()) return s;
  }
  // Refused before any conversion or check: a request past its limit costs no more than a small one.
  if (absl::Status count = inbox_->CheckCount(request.reports_size()); !count.ok()) return count;
  if (request.input_coordinates()) ReportsFromInput(*site_frame_, &request);
  v1::ReportResponse out;
  for (v1::ReportResult& r : Report(request, 1)) *out.add_results() = std::move(r);
  if (request.input_coordinates()) {
    for (v1::ReportResult& r : *out.mutable_results()) {
      if (!r.has_position()) continue;
      Eigen::MatrixX2d p(1, 2);
      p << r.position().x(), r.position().y();
      absl::StatusOr<Eigen::MatrixX2d> input = site_frame_->ToInput(p);
      if (input.ok()) *r.mutable_position() = ToPoint(input->row(0).transpose());
    }
  }
  return out;
}

void Session::ApplyOwnKinematics(const std::string& agent_id) {
  for (const v1::AgentSpec& a : spec_.agents()) {
    if (a.id() != agent_id) continue;
    // Checked with the spec (CheckAgentSpec): only an unknown id could fail, and it is known.
    plan_->setpoints->SetKinematics(agent_id, a.max_acceleration(), a.max_turn_rate()).IgnoreError();
    return;
  }
}

bool Session::EveryActiveAgentPaused() const {
  bool any = false;
  for (const Agent& a : agents_) {
    if (!a.view.active) continue;
    if (a.view.control == v1::CONTROL_RUNNING) return false;
    any = true;
  }
  return any;
}

Session::Agent* Session::Find(const std::string& agent_id) {
  auto it = std::find_if(agents_.begin(), agents_.end(), [&](const Agent& a) { return a.view.id == agent_id; });
  return it == agents_.end() ? nullptr : &*it;
}

absl::Status Session::Rejoin(Agent& agent, const Eigen::Vector2d& annulus, const Eigen::Vector2d* world) {
  LiveCoverage& live = *plan_->live;
  if (!dormant_.empty()) {
    // Every agent was lost: the dynamics kept the dormant one. It rejoins in place, or hands the
    // partition over to the agent that reported first.
    if (dormant_ == agent.view.id) {
      if (absl::Status s = live.Report(dormant_, annulus); !s.ok()) return s;
    } else {
      if (absl::Status s = live.Join(agent.view.id, annulus); !s.ok()) return s;
      if (absl::Status s = live.Remove(dormant_); !s.ok()) return s;
    }
    dormant_.clear();
  } else if (absl::Status s = live.Join(agent.view.id, annulus); !s.ok()) {
    return s;
  }
  SetpointTracker& setpoints = *plan_->setpoints;
  // In the world where it is (a narrow part's point has its mouth's annulus image).
  absl::Status added = world && live.world_placement()
                           ? setpoints.AddAt(agent.view.id, annulus, *world, OwnSpeed(agent.view.id))
                           : setpoints.Add(agent.view.id, annulus, OwnSpeed(agent.view.id));
  if (!added.ok()) return added;
  ApplyOwnKinematics(agent.view.id);
  agent.view.active = true;
  agent.joined = Clock::now();
  return absl::OkStatus();
}

void Session::ApplyReports() {
  for (const auto& [agent_id, report] : inbox_->TakeAll()) {
    Agent* agent = Find(agent_id);
    if (!agent) continue;  // left since it reported
    if (!driven_since_) driven_since_ = report.at;
    agent->last_report = report.at;
    agent->view.has_report = true;
    agent->view.reported = report.world;
    agent->view.last_report = report.outcome;
    agent->view.report_offset = report.offset;
    agent->view.last_report_unix_ms = report.unix_ms;
    agent->view.self = report.self;
    if (!agent->view.active) {
      if (absl::Status s = Rejoin(*agent, report.annulus, &report.world); !s.ok()) {
        spdlog::warn("session {}: agent {} could not rejoin: {}", id_, agent_id, std::string(s.message()));
        continue;
      }
      ++revision_;
      spdlog::info("session {}: agent {} rejoined (revision {})", id_, agent_id, revision_);
    }
    if (agent->reanchor && agent->view.active) {
      // The first report since a restart: the setpoint starts from where the robot is, at rest.
      agent->reanchor = false;
      plan_->setpoints->Place(agent_id, report.annulus, report.world,
                              report.self.has_heading() ? report.self.heading() : std::nan(""));
      agent->view.setpoint = plan_->setpoints->Current(agent_id);
    }
    plan_->setpoints->Observe(agent_id, report.world, Seconds(report.at),
                              kReportVarianceScale / (kReportVarianceScale + report.variance));
  }
}

void Session::Lose(Agent& agent) {
  LiveCoverage& live = *plan_->live;
  if (live.size() == 1) {
    dormant_ = agent.view.id;  // the dynamics keep their last agent; frames show it lost
  } else if (absl::Status s = live.Remove(agent.view.id); !s.ok()) {
    spdlog::warn("session {}: agent {} not removed: {}", id_, agent.view.id, std::string(s.message()));
    return;
  }
  plan_->setpoints->Remove(agent.view.id);
  frames_->Forget(agent.view.id);
  agent.view.active = false;
  ++revision_;
}

void Session::CheckLost() {
  if (!driven_since_) return;  // nobody drives the session: every agent is simulated
  const auto now = Clock::now();
  const double lost_after = spec_.lost_after_s();
  for (Agent& a : agents_) {
    if (!a.view.active) continue;
    Clock::time_point since = std::max(*driven_since_, a.joined);
    if (a.view.has_report) since = std::max(since, a.last_report);
    if (std::chrono::duration<double>(now - since).count() <= lost_after) continue;
    Lose(a);
    spdlog::info("session {}: agent {} lost after {:.1f} s silent (revision {})", id_, a.view.id, lost_after,
                 revision_);
  }
}

}  // namespace covplan
