// A session's record: its description, its saved state, and the saves to the store.
#include "covplan/server/session.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "covplan/api/convert.h"
#include "covplan/coverage/length_metric.h"
#include "session/session_parts.h"
#include "spdlog/spdlog.h"

#include <google/protobuf/util/json_util.h>

namespace covplan {

using session_internal::Now;

v1::Session Session::DescribeLocked() const {
  v1::Session out;
  out.set_id(id_);
  *out.mutable_spec() = spec_;
  out.set_revision(revision_);
  SetTimestamp(created_unix_ms_, out.mutable_create_time());
  out.set_running(failure_.ok());
  if (!failure_.ok()) out.set_failure(std::string(failure_.message()));
  *out.mutable_state() = StateLocked();
  if (!failure_.ok()) out.mutable_state()->set_failure(std::string(failure_.message()));
  return out;
}

v1::Session Session::Describe() const {
  v1::Session out;
  {
    MutexLock lock(&state_mu_);
    out = DescribeLocked();
  }
  out.set_runner(deps_.lease_owner);  // not in the stored record: it changes with the lease
  out.mutable_state()->set_saved_tick(SavedTick());
  return out;
}

v1::SessionState Session::StateLocked() const {
  v1::SessionState out;
  out.set_tick(tick_);  // the step the dynamics stand at: a resumed session's next frame is tick_ + 1
  Now(out.mutable_save_time());
  out.set_driven(driven_since_.has_value());
  out.set_resumed_from_tick(resumed_from_tick_);
  out.set_resumed_at_tick(resumed_at_tick_);
  const LiveSnapshot snap = plan_->live->Snapshot(false);
  out.set_sim_time(snap.time);
  if (dormant_.empty()) {
    for (size_t i = 0; i < snap.ids.size(); ++i) {
      v1::BarState* bar = out.add_bars();
      bar->set_angle(WrapAngle(snap.bars[i]));
      bar->set_agent_id(snap.ids[i]);
    }
  }
  for (const Agent& a : agents_) {
    v1::AgentState* s = out.add_agents();
    s->set_id(a.view.id);
    s->set_mode(a.view.active ? v1::AGENT_ACTIVE : v1::AGENT_LOST);
    // A lost agent is kept where it was last known, as frames show it.
    *s->mutable_position() = ToPoint(a.view.active || !a.view.has_report ? a.view.setpoint.world : a.view.reported);
    s->set_heading(a.view.setpoint.heading);
    s->set_control(a.view.control);
    s->set_max_speed(a.view.max_speed);
    if (a.view.has_report) {
      *s->mutable_reported() = ToPoint(a.view.reported);
      s->set_last_report(a.view.last_report);
      s->set_report_offset(a.view.report_offset);
      SetTimestamp(a.view.last_report_unix_ms, s->mutable_last_report_time());
      SelfReportFields(a.view.self, s);
    }
  }
  return out;
}

Session::Record Session::RecordLocked(bool final) {
  v1::Session session = DescribeLocked();
  session.mutable_state()->set_final(final);
  Record out;
  out.seq = ++records_built_;
  out.tick = tick_;
  (void)google::protobuf::util::MessageToJsonString(session, &out.json);
  return out;
}

void Session::SaveNow() {
  Record record;
  {
    MutexLock lock(&state_mu_);
    record = RecordLocked();
  }
  Save(record).IgnoreError();  // logged; a drain goes on
}

absl::Status Session::Save(const Record& record) {
  MutexLock lock(&save_mu_);
  if (save_closed_ || record.seq <= saved_seq_) return absl::OkStatus();
  if (handed_over_) {
    return absl::UnavailableError("the server is handing this session over to another one; retry");
  }
  const std::string key = TenantContext().Scoped(id_);
  absl::Status stored = deps_.lease_owner.empty() ? deps_.store->Put(RecordKind::kSession, key, record.json)
                                                  : deps_.store->PutLeased(key, record.json, deps_.lease_owner);
  if (absl::Status s = stored; !s.ok()) {
    spdlog::error("session {}: state not stored: {}", id_, std::string(s.message()));
    return s;
  }
  saved_seq_ = record.seq;
  saved_tick_.store(record.tick);
  return absl::OkStatus();
}

}  // namespace covplan
