// A session's updates: validated, applied under the state lock, stored, or rolled back whole.
#include "covplan/server/session.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "absl/strings/str_cat.h"
#include "covplan/api/convert.h"
#include "covplan/api/input_coordinates.h"
#include "covplan/coverage/fleet_start.h"
#include "covplan/coverage/length_metric.h"
#include "covplan/server/session_spec.h"
#include "session/session_parts.h"
#include "spdlog/spdlog.h"

namespace covplan {

using session_internal::Invalid;
using session_internal::StartOf;

absl::StatusOr<v1::Session> Session::Update(const v1::UpdateSessionRequest& given) {
  using U = v1::UpdateSessionRequest;
  // A join's position and a density in the region's input CRS, made metric first.
  std::optional<v1::UpdateSessionRequest> metric;
  if (given.input_coordinates()) {
    metric = given;
    absl::Status s = absl::OkStatus();
    if (metric->has_join() && metric->join().has_position()) {
      s = PointFromInput(*site_frame_, metric->mutable_join()->mutable_position(), "join.position");
    } else if (metric->has_density()) {
      s = DensityFromInput(*site_frame_, metric->mutable_density(), "density",
                           deps_.backend->config().max_raster_cells);
    }
    if (!s.ok()) return s;
    metric->set_input_coordinates(false);
  }
  const v1::UpdateSessionRequest& request = metric ? *metric : given;
  // A new density's model (its masses on the map's mesh, the heavy part) is built beside the
  // running one, without the state lock: the frames go on meanwhile, and the lock is held only to
  // swap it in (LiveCoverage::SetModel) and store the record.
  std::shared_ptr<const CoverageModel> built;
  if (request.update_case() == U::kDensity || request.update_case() == U::kDensityId) {
    Backend::RegionMap map;
    {
      MutexLock lock(&state_mu_);
      if (absl::Status s = RefuseIfFailed(); !s.ok()) return s;
      map = plan_->map;  // fixed for the session's life
    }
    absl::StatusOr<DensityModel> density =
        request.update_case() == U::kDensity
            ? DensityFromProto(request.density())
            : deps_.backend->ResolveDensity(TenantContext(), request.density_id(), nullptr);
    if (!density.ok()) return density.status();
    absl::StatusOr<std::shared_ptr<const CoverageModel>> model = deps_.backend->Model(map, *density);
    if (!model.ok()) return model.status();
    built = *std::move(model);
  }
  MutexLock lock(&state_mu_);
  if (absl::Status s = RefuseIfFailed(); !s.ok()) return s;
  // Acknowledged means stored, and an update that is not stored changes nothing: what it changes
  // is kept here and put back if the store refuses the record. The report inbox and the trails,
  // which the Drive threads and the frames see at once, change only once the record is stored.
  Undo undo{spec_,     agents_,   plan_->model, *plan_->setpoints, plan_->live->Snapshot(false),
            period_s_, revision_, dormant_,     driven_since_};
  Pending once_stored;
  if (absl::Status s = ApplyLocked(request, std::move(built), once_stored); !s.ok()) return s;
  ++revision_;
  if (absl::Status s = Persist(); !s.ok()) {
    absl::Status back = RollBackLocked(std::move(undo));
    if (!back.ok()) {
      spdlog::error("session {}: an update that was not stored could not be undone: {}", id_,
                    std::string(back.message()));
      return absl::UnavailableError(absl::StrCat("the update could not be stored (", s.message(),
                                                 ") and runs, but could not be undone (", back.message(),
                                                 "): a restart would lose it"));
    }
    return absl::UnavailableError(
        absl::StrCat("the update could not be stored (", s.message(), "): nothing changed; try again"));
  }
  for (const std::string& id : once_stored.joined) inbox_->AddAgent(id);
  for (const std::string& id : once_stored.left) {
    frames_->Forget(id);
    inbox_->RemoveAgent(id);
  }
  if (once_stored.report_tolerance) inbox_->SetLimits(*once_stored.report_tolerance, *once_stored.lost_after_s);
  v1::Session out = DescribeLocked();
  out.set_runner(deps_.lease_owner);
  return out;
}

absl::Status Session::RollBackLocked(Undo&& undo) {
  absl::StatusOr<LiveParams> params = LiveParamsOf(undo.spec);
  if (!params.ok()) return params.status();
  absl::StatusOr<LiveCoverage> live = LiveCoverage::Resume(undo.model, *params, undo.live);
  if (!live.ok()) return live.status();
  plan_->live = std::move(*live);
  plan_->live->set_external_targets(true);  // its targets come back from targets_ within a few frames
  plan_->model = std::move(undo.model);
  plan_->setpoints = std::move(undo.setpoints);
  spec_ = std::move(undo.spec);
  agents_ = std::move(undo.agents);
  period_s_ = undo.period_s;
  revision_ = undo.revision;
  dormant_ = std::move(undo.dormant);
  driven_since_ = undo.driven_since;
  return absl::OkStatus();
}

absl::Status Session::ApplyLocked(const v1::UpdateSessionRequest& request,
                                  std::shared_ptr<const CoverageModel> density_model, Pending& once_stored) {
  using U = v1::UpdateSessionRequest;
  LiveCoverage& live = *plan_->live;
  switch (request.update_case()) {
    case U::kDensity:
    case U::kDensityId: {
      if (!density_model) return absl::InternalError("a density update without its model");
      if (absl::Status s = live.SetModel(density_model); !s.ok()) return s;
      plan_->model = std::move(density_model);
      if (request.update_case() == U::kDensity) {
        spec_.clear_density_id();
        *spec_.mutable_density() = request.density();
      } else {
        spec_.clear_density();
        spec_.set_density_id(request.density_id());
      }
      break;
    }
    case U::kJoin: {
      const v1::AgentSpec& a = request.join();
      if (absl::Status s = CheckAgentSpec(a, "join"); !s.ok()) return s;
      if (Find(a.id())) {
        return absl::AlreadyExistsError(absl::StrCat("join.id: agent \"", a.id(), "\" is already in the session"));
      }
      if (a.robot_radius() > FreeSpaceRadius(spec_)) {
        return Invalid(
            "join.robot_radius",
            absl::StrCat(a.robot_radius(), " m is larger than the robots this session plans for (",
                         FreeSpaceRadius(spec_), " m): start a session with robot_radius ", a.robot_radius()));
      }
      if (static_cast<int>(agents_.size()) >= kMaxSessionAgents) {
        return Invalid("join", absl::StrCat("the session has ", kMaxSessionAgents, " agents"));
      }
      Eigen::Vector2d p = DepotPositions(plan_->map.map->inner_radius(), 1).row(0).transpose();
      const Eigen::Vector2d at(a.position().x(), a.position().y());
      if (a.has_position()) {
        absl::StatusOr<Eigen::Vector2d> start = StartOf(*plan_->map.map, a.position(), "join.position");
        if (!start.ok()) return start.status();
        p = *start;
      }
      Agent agent;
      agent.view.id = a.id();
      agent.view.active = false;
      *spec_.add_agents() = a;
      agents_.push_back(agent);
      if (absl::Status s = Rejoin(agents_.back(), p, a.has_position() ? &at : nullptr); !s.ok()) {
        agents_.pop_back();
        spec_.mutable_agents()->RemoveLast();
        return s;
      }
      agents_.back().view.setpoint = plan_->setpoints->Current(a.id());
      agents_.back().view.max_speed = plan_->setpoints->MaxSpeed(a.id());
      once_stored.joined.push_back(a.id());
      break;
    }
    case U::kLeave: {
      Agent* agent = Find(request.leave());
      if (!agent)
        return absl::NotFoundError(absl::StrCat("leave: no agent \"", request.leave(), "\" in session ", id_));
      if (agent->view.active) {
        if (absl::Status s = live.Remove(agent->view.id); !s.ok()) return s;
      } else if (dormant_ == agent->view.id) {
        return absl::FailedPreconditionError(
            absl::StrCat("leave: every agent is lost and \"", dormant_,
                         "\" holds the partition; it can leave once another agent reports"));
      }
      plan_->setpoints->Remove(agent->view.id);
      once_stored.left.push_back(agent->view.id);
      agents_.erase(agents_.begin() + (agent - agents_.data()));
      auto* specs = spec_.mutable_agents();
      specs->erase(std::remove_if(specs->begin(), specs->end(),
                                  [&](const v1::AgentSpec& x) { return x.id() == request.leave(); }),
                   specs->end());
      break;
    }
    case U::kPause:
    case U::kResume: {
      const bool pause = request.update_case() == U::kPause;
      const auto& ids = pause ? request.pause().agent_ids() : request.resume().agent_ids();
      const char* field = pause ? "pause.agent_ids" : "resume.agent_ids";
      if (ids.size() > kMaxSessionAgents) {
        return Invalid(field, absl::StrCat(ids.size(), " ids; a session has at most ", kMaxSessionAgents, " agents"));
      }
      std::vector<Agent*> named;
      if (ids.empty()) {
        for (Agent& a : agents_) named.push_back(&a);
      }
      for (int i = 0; i < ids.size(); ++i) {
        Agent* a = Find(ids[i]);
        if (!a) {
          return absl::NotFoundError(absl::StrCat(field, "[", i, "]: no agent \"", ids[i], "\" in session ", id_));
        }
        named.push_back(a);
      }
      const v1::ControlMode to = !pause                        ? v1::CONTROL_RUNNING
                                 : request.pause().emergency() ? v1::CONTROL_STOPPED
                                                               : v1::CONTROL_PAUSED;
      for (Agent* a : named) a->view.control = to;
      break;
    }
    case U::kGains: {
      // On a copy: a refused update leaves the spec as it was (not even an empty parameters).
      v1::PlanParameters p = spec_.parameters();
      absl::StatusOr<PlanOptions> current = PlanOptionsFromProto("", p);
      if (!current.ok()) return current.status();
      const double k_psi = request.gains().has_k_psi() ? request.gains().k_psi() : current->k_psi;
      const double k_p = request.gains().has_k_p() ? request.gains().k_p() : current->k_p;
      if (absl::Status s = live.SetGains(k_psi, k_p); !s.ok()) return s;
      p.set_k_psi(k_psi);
      p.set_k_p(k_p);
      *spec_.mutable_parameters() = std::move(p);
      break;
    }
    case U::kSettings: {
      const v1::SessionSettings& u = request.settings();
      v1::CreateSessionRequest next = spec_;
      if (u.rate_hz() != 0) next.set_rate_hz(u.rate_hz());
      if (u.time_scale() != 0) next.set_time_scale(u.time_scale());
      if (u.lost_after_s() != 0) next.set_lost_after_s(u.lost_after_s());
      if (u.max_speed() != 0) next.set_max_speed(u.max_speed());
      if (u.report_tolerance() != 0) next.set_report_tolerance(u.report_tolerance());
      if (u.hold_after_s() != 0) next.set_hold_after_s(u.hold_after_s());
      if (u.track_tolerance() != 0) next.set_track_tolerance(u.track_tolerance());
      if (u.filter_time_s() != 0) next.set_filter_time_s(u.filter_time_s());
      if (u.max_acceleration() != 0) next.set_max_acceleration(u.max_acceleration());
      if (u.max_turn_rate() != 0) next.set_max_turn_rate(u.max_turn_rate());
      for (int i = 0; i < u.agent_speeds_size(); ++i) {
        const v1::AgentSpeed& s = u.agent_speeds(i);
        auto* agents = next.mutable_agents();
        auto it = std::find_if(agents->begin(), agents->end(),
                               [&](const v1::AgentSpec& a) { return a.id() == s.agent_id(); });
        if (it == agents->end()) {
          return absl::NotFoundError(absl::StrCat("settings.agent_speeds[", i, "].agent_id: no agent \"", s.agent_id(),
                                                  "\" in session ", id_));
        }
        it->set_max_speed(s.max_speed());
        if (s.has_max_acceleration()) it->set_max_acceleration(s.max_acceleration());
        if (s.has_max_turn_rate()) it->set_max_turn_rate(s.max_turn_rate());
        // Named as sent (the rest of the agent's spec was valid before).
        if (absl::Status c = CheckAgentSpec(*it, absl::StrCat("settings.agent_speeds[", i, "]")); !c.ok()) return c;
      }
      if (u.has_parameters()) {
        v1::PlanParameters* p = next.mutable_parameters();
        const v1::PlanParameters& given = u.parameters();
        if (given.has_k_psi()) p->set_k_psi(given.k_psi());
        if (given.has_k_p()) p->set_k_p(given.k_p());
        if (given.has_dt()) p->set_dt(given.dt());
        if (given.has_barrier_rate()) p->set_barrier_rate(given.barrier_rate());
      }
      if (absl::Status s = ResolveSessionSpec(next); !s.ok()) {
        return absl::Status(s.code(), absl::StrCat("settings.", s.message()));
      }
      absl::StatusOr<LiveParams> params = LiveParamsOf(next);
      if (!params.ok())
        return absl::Status(params.status().code(), absl::StrCat("settings.parameters.", params.status().message()));
      // The rules on a copy first: a refused update leaves the dynamics as they were.
      SetpointTracker ruled = *plan_->setpoints;
      if (absl::Status s = ruled.SetRules(SetpointRulesOf(next)); !s.ok()) return s;
      if (u.has_parameters()) {
        if (absl::Status s = live.SetParams(*params); !s.ok()) {
          return absl::Status(s.code(), absl::StrCat("settings.parameters.", s.message()));
        }
      }
      plan_->setpoints = std::move(ruled);
      SetpointTracker& setpoints = *plan_->setpoints;
      spec_ = std::move(next);
      for (Agent& a : agents_) {
        if (setpoints.Has(a.view.id)) {
          setpoints.SetMaxSpeed(a.view.id, OwnSpeed(a.view.id)).IgnoreError();
          ApplyOwnKinematics(a.view.id);  // checked with the spec above
        }
        a.view.max_speed = setpoints.MaxSpeed(a.view.id);
      }
      once_stored.report_tolerance = spec_.report_tolerance();
      once_stored.lost_after_s = spec_.lost_after_s();
      period_s_ = 1.0 / spec_.rate_hz();
      break;
    }
    default:
      return Invalid("update", "missing (density, density_id, join, leave, gains, settings, pause or resume)");
  }
  return absl::OkStatus();
}

}  // namespace covplan
