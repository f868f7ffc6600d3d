#include "covplan/server/session_spec.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "absl/strings/str_cat.h"
#include "covplan/api/convert.h"

namespace covplan {
namespace {

absl::Status Invalid(const std::string& field, const std::string& problem) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", problem));
}

// `value` in [lo, hi] (lo excluded when open); NaN fails every comparison and is refused.
absl::Status InRange(double value, double lo, double hi, bool open, const std::string& field, const char* unit) {
  const bool ok = (open ? value > lo : value >= lo) && value <= hi;
  if (ok) return absl::OkStatus();
  return Invalid(field, absl::StrCat("must be ", open ? "above " : "", lo, open ? " and at most " : " to ", hi, unit,
                                     ", got ", value));
}

}  // namespace

absl::Status CheckAgentId(const std::string& id, const std::string& field) {
  if (id.empty()) return Invalid(field, "missing");
  if (id.size() > 64) return Invalid(field, "longer than 64 characters");
  return absl::OkStatus();
}

absl::Status CheckAgentSpec(const v1::AgentSpec& agent, const std::string& field) {
  if (absl::Status s = CheckAgentId(agent.id(), field + ".id"); !s.ok()) return s;
  if (agent.has_position() && !(std::isfinite(agent.position().x()) && std::isfinite(agent.position().y()))) {
    return Invalid(field + ".position", "has a NaN or infinite coordinate");
  }
  if (agent.max_speed() != 0) {
    if (absl::Status s = InRange(agent.max_speed(), 0, 100, true, field + ".max_speed", " m/s"); !s.ok()) return s;
  }
  if (absl::Status s = InRange(agent.robot_radius(), 0, 50, false, field + ".robot_radius", " m"); !s.ok()) return s;
  if (absl::Status s = InRange(agent.max_acceleration(), 0, 100, false, field + ".max_acceleration", " m/s^2");
      !s.ok()) {
    return s;
  }
  if (absl::Status s = InRange(agent.max_turn_rate(), 0, 100, false, field + ".max_turn_rate", " rad/s"); !s.ok()) {
    return s;
  }
  return absl::OkStatus();
}

absl::Status ResolveSessionSpec(v1::CreateSessionRequest& spec) {
  if (spec.rate_hz() == 0) spec.set_rate_hz(10);
  if (spec.time_scale() == 0) spec.set_time_scale(1);
  if (spec.lost_after_s() == 0) spec.set_lost_after_s(2);
  if (spec.max_speed() == 0) spec.set_max_speed(2);
  if (spec.report_tolerance() == 0) spec.set_report_tolerance(0.5);
  if (spec.hold_after_s() == 0) spec.set_hold_after_s(std::min(0.5, spec.lost_after_s()));
  if (spec.track_tolerance() == 0) spec.set_track_tolerance(1.5);
  if (spec.filter_time_s() == 0) spec.set_filter_time_s(0.25);
  if (absl::Status s = InRange(spec.rate_hz(), 0.5, 100, false, "rate_hz", ""); !s.ok()) return s;
  if (absl::Status s = InRange(spec.time_scale(), 0, 1000, true, "time_scale", ""); !s.ok()) return s;
  if (absl::Status s = InRange(spec.max_speed(), 0, 100, true, "max_speed", " m/s"); !s.ok()) return s;
  if (absl::Status s = InRange(spec.lost_after_s(), 0.1, 3600, false, "lost_after_s", " s"); !s.ok()) return s;
  if (absl::Status s = InRange(spec.report_tolerance(), 0, 10, true, "report_tolerance", " m"); !s.ok()) return s;
  if (absl::Status s = InRange(spec.hold_after_s(), 0, spec.lost_after_s(), true, "hold_after_s", " s (lost_after_s)");
      !s.ok()) {
    return s;
  }
  if (absl::Status s = InRange(spec.track_tolerance(), 0, 1000, true, "track_tolerance", " m"); !s.ok()) return s;
  if (absl::Status s = InRange(spec.filter_time_s(), 0, 60, true, "filter_time_s", " s"); !s.ok()) return s;
  if (absl::Status s = InRange(spec.robot_radius(), 0, 50, false, "robot_radius", " m"); !s.ok()) return s;
  if (absl::Status s = InRange(spec.max_acceleration(), 0, 100, false, "max_acceleration", " m/s^2"); !s.ok()) {
    return s;
  }
  if (absl::Status s = InRange(spec.max_turn_rate(), 0, 100, false, "max_turn_rate", " rad/s"); !s.ok()) return s;
  if (spec.agents_size() == 0) return Invalid("agents", "at least one agent is needed");
  if (spec.agents_size() > kMaxSessionAgents) {
    return Invalid("agents", absl::StrCat("at most ", kMaxSessionAgents, " agents"));
  }
  std::set<std::string> ids;
  for (int i = 0; i < spec.agents_size(); ++i) {
    const std::string at = absl::StrCat("agents[", i, "]");
    if (absl::Status s = CheckAgentSpec(spec.agents(i), at); !s.ok()) return s;
    if (!ids.insert(spec.agents(i).id()).second) {
      return Invalid(at + ".id", absl::StrCat("\"", spec.agents(i).id(), "\" is repeated"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<LiveParams> LiveParamsOf(const v1::CreateSessionRequest& spec) {
  absl::StatusOr<PlanOptions> o = PlanOptionsFromProto(spec.strategy(), spec.parameters());
  if (!o.ok()) return o.status();
  if (o->strategy != Strategy::kSectorial && o->strategy != Strategy::kSectorialCbf) {
    return Invalid("strategy", absl::StrCat("live sessions run sectorial or sectorial-cbf, not ", spec.strategy()));
  }
  if (!std::isfinite(o->separation) || o->separation < 0) {
    return Invalid("parameters.separation",
                   absl::StrCat("must be 0 or a positive number of metres, got ", o->separation));
  }
  LiveParams p;
  p.sector.k_psi = o->k_psi;
  p.sector.k_p = o->k_p;
  p.sector.barrier_rate = o->barrier_rate;
  p.sector.metric = o->strategy == Strategy::kSectorialCbf ? SectorMetric::kEuclideanBarrier : SectorMetric::kLength;
  p.dt = o->dt;
  // World placement by default, as plans: the targets are searched off the loop (TargetWorker).
  p.placement = o->placement;
  p.separation = SetpointSeparation(spec);
  // A frame's steps run in one go on the session's thread, under its lock: bound them, so one
  // definition cannot hold the session (and a restart that resumes it) for hours.
  const double dt = p.dt > 0 ? p.dt : kDefaultDt;
  const double steps = std::ceil(spec.time_scale() / spec.rate_hz() / dt - 1e-9);
  const double work = steps * std::max(1, spec.agents_size());
  if (!(steps <= kMaxStepsPerFrame && work <= kMaxAgentStepsPerFrame)) {
    const std::string count = steps < 1e15 ? absl::StrCat(static_cast<int64_t>(steps)) : absl::StrCat(steps);
    return Invalid(
        "dt", absl::StrCat(dt, " gives ", count, " steps of the dynamics per frame (time_scale ", spec.time_scale(),
                           " / rate_hz ", spec.rate_hz(), " / dt) for ", spec.agents_size(), " agents; at most ",
                           kMaxStepsPerFrame, " steps and ", kMaxAgentStepsPerFrame,
                           " agent-steps a frame: raise dt or rate_hz, or lower time_scale"));
  }
  return p;
}

double FreeSpaceRadius(const v1::CreateSessionRequest& spec) {
  double r = spec.robot_radius();
  for (const v1::AgentSpec& a : spec.agents()) r = std::max(r, a.robot_radius());
  return r;
}

double SetpointSeparation(const v1::CreateSessionRequest& spec) {
  const double separation = spec.parameters().has_separation() ? spec.parameters().separation() : 0.1;
  return 2 * FreeSpaceRadius(spec) + separation;
}

SetpointRules SetpointRulesOf(const v1::CreateSessionRequest& spec) {
  SetpointRules r;
  r.period = 1.0 / spec.rate_hz();
  r.max_speed = spec.max_speed();
  r.filter_time = spec.filter_time_s();
  r.track_tolerance = spec.track_tolerance();
  r.hold_after = spec.hold_after_s();
  r.max_acceleration = spec.max_acceleration();
  r.max_turn_rate = spec.max_turn_rate();
  return r;
}

}  // namespace covplan
