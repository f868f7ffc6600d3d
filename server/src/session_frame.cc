#include "covplan/server/session_frame.h"

#include <algorithm>
#include <cmath>

#include "covplan/api/convert.h"
#include "covplan/coverage/length_metric.h"
#include "covplan/geometry/polyline_simplify.h"

namespace covplan {

v1::SetpointMode SetpointModeOf(TrackMode mode) {
  switch (mode) {
    case TrackMode::kSimulated:
      return v1::SETPOINT_SIMULATED;
    case TrackMode::kFollowing:
      return v1::SETPOINT_FOLLOWING;
    case TrackMode::kReturning:
      return v1::SETPOINT_RETURNING;
    case TrackMode::kHolding:
      return v1::SETPOINT_HOLDING;
  }
  return v1::SETPOINT_MODE_UNSPECIFIED;
}

void SelfReportFields(const v1::AgentReport& self, v1::AgentState* out) {
  if (self.has_heading()) out->set_reported_heading(self.heading());
  if (self.has_covariance()) *out->mutable_report_covariance() = self.covariance();
  if (self.has_battery()) out->set_battery(self.battery());
  out->set_operating_mode(self.operating_mode());
  out->set_error(self.error());
}

void SelfReportFrom(const v1::AgentState& state, v1::AgentReport* self) {
  self->set_agent_id(state.id());
  if (state.has_reported_heading()) self->set_heading(state.reported_heading());
  if (state.has_report_covariance()) *self->mutable_covariance() = state.report_covariance();
  if (state.has_battery()) self->set_battery(state.battery());
  self->set_operating_mode(state.operating_mode());
  self->set_error(state.error());
}

std::shared_ptr<v1::Frame> FrameAssembler::Assemble(const std::string& session_id, int64_t revision,
                                                    const LiveSnapshot& snap, const std::vector<AgentView>& agents,
                                                    const CoverageModel& model, bool partition) {
  auto frame = std::make_shared<v1::Frame>();
  frame->set_session_id(session_id);
  frame->set_revision(revision);
  frame->set_full_state(true);
  frame->set_sim_time(snap.time);
  frame->set_total_mass(snap.total_mass);
  auto view = [&](const std::string& id) {
    return std::find_if(agents.begin(), agents.end(), [&](const AgentView& a) { return a.id == id; });
  };
  auto report_fields = [](const AgentView& a, v1::AgentState* out) {
    out->set_control(a.control);
    if (!a.has_report) return;
    *out->mutable_reported() = ToPoint(a.reported);
    out->set_last_report(a.last_report);
    out->set_report_offset(a.report_offset);
    SetTimestamp(a.last_report_unix_ms, out->mutable_last_report_time());
    SelfReportFields(a.self, out);
  };
  if (partition) {
    frame->set_imbalance(snap.imbalance);
    frame->set_cost(snap.cost);
    const int n = static_cast<int>(snap.ids.size());
    for (int i = 0; i < n; ++i) {
      BarCache& cache = bars_[snap.ids[i]];
      if (cache.pieces.empty() || std::abs(cache.angle - snap.bars[i]) > 1e-6) {
        cache.angle = snap.bars[i];
        cache.pieces.clear();
        for (const Eigen::MatrixX2d& piece : model.BarPieces(snap.bars[i])) {
          const Eigen::MatrixX2d line = SimplifyPolyline(piece, tolerance_);
          std::vector<v1::Point>& points = cache.pieces.emplace_back();
          for (Eigen::Index k = 0; k < line.rows(); ++k) points.push_back(ToPoint(line.row(k).transpose()));
        }
      }
      v1::BarState* bar = frame->add_bars();
      bar->set_angle(WrapAngle(snap.bars[i]));
      bar->set_agent_id(snap.ids[i]);
      for (size_t k = 0; k < cache.pieces.size(); ++k) {
        auto* points = k == 0 ? bar->mutable_polyline() : bar->add_more_pieces()->mutable_points();
        points->Add(cache.pieces[k].begin(), cache.pieces[k].end());
      }
    }
    for (int i = 0; i < n; ++i) {
      auto a = view(snap.ids[i]);
      if (a == agents.end()) continue;
      v1::AgentState* out = frame->add_agents();
      out->set_id(a->id);
      out->set_mode(v1::AGENT_ACTIVE);
      *out->mutable_position() = ToPoint(a->setpoint.world);
      *out->mutable_velocity() = ToPoint(a->setpoint.velocity);
      out->set_heading(a->setpoint.heading);
      out->set_setpoint_mode(SetpointModeOf(a->setpoint.mode));
      out->set_max_speed(a->max_speed);
      if (snap.centroids_world.rows() == n) *out->mutable_target() = ToPoint(snap.centroids_world.row(i).transpose());
      out->set_workload(snap.workloads[i]);
      report_fields(*a, out);
    }
  }
  for (const AgentView& a : agents) {
    if (a.active && partition) continue;
    v1::AgentState* out = frame->add_agents();
    out->set_id(a.id);
    out->set_mode(v1::AGENT_LOST);
    out->set_max_speed(a.max_speed);
    // Where it was last known, never the frame's origin: its last report, else its last setpoint.
    const v1::Point at = ToPoint(a.has_report ? a.reported : a.setpoint.world);
    *out->mutable_position() = at;
    *out->mutable_target() = at;
    out->set_heading(a.setpoint.heading);
    report_fields(a, out);
  }
  return frame;
}

}  // namespace covplan
