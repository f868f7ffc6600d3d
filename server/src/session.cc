// A live session (session.h): its start and its resumption from a saved state. The rest of it
// is in session/: how it ends, its streams, its fleet's reports, its loop, its updates, its record.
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

using session_internal::StartOf;
using session_internal::UnixMillisNow;

Session::Session(const Deps& deps, std::string id, v1::CreateSessionRequest spec, int64_t created_unix_ms,
                 int64_t revision)
    : deps_(deps),
      id_(std::move(id)),
      created_unix_ms_(created_unix_ms),
      spec_(std::move(spec)),
      revision_(revision),
      targets_(id_) {}

absl::StatusOr<std::shared_ptr<Session>> Session::Start(const Deps& deps, const RequestContext& ctx,
                                                        const std::string& id, const v1::CreateSessionRequest& request,
                                                        int64_t created_unix_ms, int64_t revision,
                                                        const v1::SessionState* resume, bool stored) {
  v1::CreateSessionRequest spec = request;
  if (spec.input_coordinates()) {
    // Stored and run in local metres: converted once, here.
    absl::StatusOr<std::shared_ptr<const SiteFrame>> frame = deps.backend->RegionFrame(ctx, spec.region_id());
    if (!frame.ok()) return frame.status();
    if (absl::Status s = SessionSpecFromInput(**frame, &spec, deps.backend->config().max_raster_cells); !s.ok()) {
      return s;
    }
  }
  if (absl::Status s = ResolveSessionSpec(spec); !s.ok()) return s;
  absl::StatusOr<LiveParams> params = LiveParamsOf(spec);
  if (!params.ok()) return params.status();
  absl::StatusOr<DensityModel> density = deps.backend->ResolveDensity(ctx, spec.density_id(), &spec.density());
  if (!density.ok()) return density.status();
  absl::StatusOr<Backend::RegionMap> map =
      deps.backend->LoadMap(ctx, spec.region_id(), spec.target_vertices(), {}, FreeSpaceRadius(spec));
  if (!map.ok()) return map.status();
  absl::StatusOr<std::shared_ptr<const CoverageModel>> model = deps.backend->Model(*map, *density);
  if (!model.ok()) return model.status();

  const int n = spec.agents_size();
  const Eigen::MatrixX2d depot = DepotPositions(map->map->inner_radius(), n);
  Eigen::MatrixX2d start(n, 2);
  std::vector<std::string> order;
  for (int i = 0; i < n; ++i) {
    const v1::AgentSpec& a = spec.agents(i);
    order.push_back(a.id());
    if (!a.has_position()) {
      start.row(i) = depot.row(i);
      continue;
    }
    absl::StatusOr<Eigen::Vector2d> p = StartOf(*map->map, a.position(), absl::StrCat("agents[", i, "].position"));
    if (!p.ok()) return p.status();
    start.row(i) = p->transpose();
  }
  absl::StatusOr<LiveCoverage> live = LiveCoverage::Create(*model, *params, order, start);
  if (!live.ok()) return live.status();
  absl::StatusOr<SetpointTracker> setpoints = SetpointTracker::Create(map->map, SetpointRulesOf(spec));
  if (!setpoints.ok()) return setpoints.status();
  for (int i = 0; i < n; ++i) {
    const v1::AgentSpec& a = spec.agents(i);
    // A given position is kept in the world (a narrow part's point has its mouth's annulus image).
    absl::Status s = a.has_position() && live->world_placement()
                         ? setpoints->AddAt(order[i], start.row(i).transpose(),
                                            Eigen::Vector2d(a.position().x(), a.position().y()), a.max_speed())
                         : setpoints->Add(order[i], start.row(i).transpose(), a.max_speed());
    if (!s.ok()) return s;
    if (absl::Status k = setpoints->SetKinematics(order[i], a.max_acceleration(), a.max_turn_rate()); !k.ok()) return k;
  }

  absl::StatusOr<std::shared_ptr<const SiteFrame>> site_frame = MakeSiteFrame(map->frame);
  if (!site_frame.ok()) return site_frame.status();
  std::shared_ptr<Session> session(new Session(deps, id, spec, created_unix_ms, revision));
  // No other thread sees the session yet; the locks are taken for the checker's sake (and cost
  // nothing uncontended).
  MutexLock lock(&session->state_mu_);
  session->tenant_ = ctx.tenant;
  session->site_frame_ = std::move(*site_frame);
  session->period_s_ = 1.0 / spec.rate_hz();
  session->inbox_ = std::make_unique<ReportInbox>(map->region, map->map, spec.report_tolerance(), spec.lost_after_s());
  session->frames_ = std::make_unique<FrameAssembler>(1e-3 * BoundingDiagonal(map->region.outer));
  auto plan = std::make_unique<Plan>();
  plan->map = std::move(*map);
  plan->model = std::move(*model);
  plan->live.emplace(std::move(*live));
  plan->live->set_external_targets(true);  // searched by targets_ (see PlanStep)
  plan->setpoints.emplace(std::move(*setpoints));
  session->plan_ = std::move(plan);
  for (int i = 0; i < n; ++i) {
    Agent agent;
    agent.view.id = order[i];
    agent.view.setpoint = session->plan_->setpoints->Current(order[i]);
    agent.view.max_speed = session->plan_->setpoints->MaxSpeed(order[i]);
    agent.joined = Clock::now();
    session->agents_.push_back(agent);
    session->inbox_->AddAgent(order[i]);
  }
  {
    if (resume) {
      if (absl::Status s = session->ResumeFrom(*resume, *params); !s.ok()) {
        spdlog::warn("[{}] session {}: saved state not resumed ({}); starting afresh", ctx.request_id, id,
                     std::string(s.message()));
      } else {
        spdlog::info("[{}] session {} resumed at tick {}, time {:.3f}", ctx.request_id, id, resume->tick(),
                     resume->sim_time());
      }
    }
    if (!stored) {
      if (absl::Status s = session->Persist(); !s.ok()) {
        return absl::UnavailableError(
            absl::StrCat("session not created: its definition could not be stored: ", s.message()));
      }
    }
    // The first targets are searched here, on the caller's worker: the first frame has them.
    LiveCoverage& live = *session->plan_->live;
    if (live.world_placement()) live.AdoptTargets(ComputeLiveTargets(live.TargetRequest()));
    std::shared_ptr<v1::Frame> first = session->PlanStep();
    MutexLock frame_lock(&session->frame_mu_);
    session->planned_ = std::move(first);
  }
  session->saver_ = std::thread([s = session.get()] {
    for (LatestValueMailbox<Record>::Taken t = s->saves_.Wait(); t.value; t = s->saves_.Wait()) {
      s->Save(*t.value).IgnoreError();  // logged; the next record tries again
    }
  });
  session->loop_ = std::thread([s = session.get()] { s->Loop(); });
  spdlog::info("[{}] session {} started: region {}, {} agents, {} Hz", ctx.request_id, id, spec.region_id(), n,
               spec.rate_hz());
  return session;
}

Session::~Session() { Stop(absl::CancelledError("session destroyed")); }

absl::Status Session::ResumeFrom(const v1::SessionState& state, const LiveParams& params) {
  const AnnulusMap& map = *plan_->map.map;
  LiveSnapshot resumed;
  resumed.time = state.sim_time();
  // Bars are saved wrapped to [0, 2 pi); the dynamics want them increasing from the first.
  for (const v1::BarState& bar : state.bars()) {
    const double angle =
        resumed.bars.empty() ? bar.angle() : resumed.bars.back() + WrapAngle(bar.angle() - resumed.bars.back());
    resumed.bars.push_back(angle);
    resumed.ids.push_back(bar.agent_id());
  }
  std::map<std::string, const v1::AgentState*> saved;
  for (const v1::AgentState& a : state.agents()) saved[a.id()] = &a;
  // A driven session's robots went on after the save: each setpoint starts where its robot last
  // reported (and moves once it reports again), not where the setpoint stood at the save.
  auto start_of = [&](const v1::AgentState& s) -> const v1::Point& {
    return state.driven() && s.has_reported() ? s.reported() : s.position();
  };
  resumed.agents_annulus.resize(static_cast<Eigen::Index>(resumed.ids.size()), 2);
  for (size_t i = 0; i < resumed.ids.size(); ++i) {
    auto it = saved.find(resumed.ids[i]);
    if (it == saved.end() || !Find(resumed.ids[i]) || it->second->mode() != v1::AGENT_ACTIVE) {
      return absl::InvalidArgumentError(
          absl::StrCat("state: bar ", i, "'s agent \"", resumed.ids[i], "\" is not active"));
    }
    absl::StatusOr<Eigen::Vector2d> p =
        StartOf(map, start_of(*it->second), absl::StrCat("state.agents.", resumed.ids[i]));
    if (!p.ok()) return p.status();
    resumed.agents_annulus.row(static_cast<Eigen::Index>(i)) = p->transpose();
  }
  for (const Agent& a : agents_) {
    auto it = saved.find(a.view.id);
    if (it == saved.end()) return absl::InvalidArgumentError(absl::StrCat("state: no agent \"", a.view.id, "\""));
  }
  SetpointTracker& setpoints = *plan_->setpoints;
  if (resumed.ids.empty()) {
    // Every agent was lost: the first one holds the partition, dormant, where the dynamics put it.
    dormant_ = agents_.front().view.id;
  } else {
    absl::StatusOr<LiveCoverage> live = LiveCoverage::Resume(plan_->model, params, resumed);
    if (!live.ok()) return live.status();
    plan_->live.emplace(std::move(*live));
    plan_->live->set_external_targets(true);
  }
  const bool live_world = plan_->live && plan_->live->world_placement();
  for (Agent& a : agents_) {
    const v1::AgentState& s = *saved[a.view.id];
    const bool active = std::find(resumed.ids.begin(), resumed.ids.end(), a.view.id) != resumed.ids.end();
    if (!active) {
      setpoints.Remove(a.view.id);
      if (dormant_.empty() || dormant_ != a.view.id) {
        if (plan_->live->Has(a.view.id)) plan_->live->Remove(a.view.id).IgnoreError();
      }
    } else {
      const Eigen::RowVector2d p = resumed.agents_annulus.row(
          std::find(resumed.ids.begin(), resumed.ids.end(), a.view.id) - resumed.ids.begin());
      // Where it was in the world (a narrow part's point has its mouth's annulus image).
      const Eigen::Vector2d world(start_of(s).x(), start_of(s).y());
      absl::Status st = live_world ? setpoints.AddAt(a.view.id, p.transpose(), world, OwnSpeed(a.view.id))
                                   : setpoints.Add(a.view.id, p.transpose(), OwnSpeed(a.view.id));
      if (!st.ok()) return st;
      ApplyOwnKinematics(a.view.id);
      setpoints.SetHeading(a.view.id, state.driven() && s.has_reported_heading() ? s.reported_heading() : s.heading());
      a.view.setpoint = setpoints.Current(a.view.id);
      a.reanchor = state.driven();
    }
    a.view.active = active;
    if (!active && s.has_position()) a.view.setpoint.world = Eigen::Vector2d(s.position().x(), s.position().y());
    a.view.control = s.control() == v1::CONTROL_MODE_UNSPECIFIED ? v1::CONTROL_RUNNING : s.control();
    if (s.has_last_report_time()) {
      a.view.last_report_unix_ms = s.last_report_time().seconds() * 1000 + s.last_report_time().nanos() / 1000000;
    }
    if (s.has_reported()) {
      a.view.has_report = true;
      a.view.reported = Eigen::Vector2d(s.reported().x(), s.reported().y());
      a.view.last_report = s.last_report();
      a.view.report_offset = s.report_offset();
      SelfReportFrom(s, &a.view.self);
    }
  }
  if (state.driven()) {
    // The fleet drove it before the restart: its agents hold until they report again, and are
    // lost lost_after_s from now if they do not.
    driven_since_ = Clock::now();
    setpoints.MarkDriven();
  }
  // No tick number for two states: past the stored tick, past every tick the run before could
  // have published since its save unless the save was its last (SessionState.final).
  int64_t skipped = 0;
  if (!state.final()) {
    const int64_t saved_ms = state.save_time().seconds() * 1000 + int64_t{state.save_time().nanos() / 1000000};
    const double since_s = std::max(0.0, 1e-3 * static_cast<double>(UnixMillisNow() - saved_ms));
    skipped = static_cast<int64_t>(std::ceil((std::min(since_s, 1e6) + 1.0) * spec_.rate_hz()));
  }
  resumed_from_tick_ = state.tick();
  tick_ = state.tick() + skipped;
  resumed_at_tick_ = tick_ + 1;
  return absl::OkStatus();
}

}  // namespace covplan
