#include "covplan/server/session.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <google/protobuf/util/json_util.h>

#include "absl/strings/str_cat.h"
#include "covplan/api/convert.h"
#include "covplan/api/input_coordinates.h"
#include "covplan/coverage/fleet_start.h"
#include "covplan/coverage/length_metric.h"
#include "covplan/server/session_spec.h"
#include "spdlog/spdlog.h"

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
  std::vector<std::string> joined, left;  // for the report inbox (and the trails of those who left)
  std::optional<double> report_tolerance;
};

namespace {

absl::Status Invalid(const std::string& field, const std::string& problem) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", problem));
}

void Now(google::protobuf::Timestamp* t) {
  const auto since = std::chrono::system_clock::now().time_since_epoch();
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(since).count();
  t->set_seconds(ns / 1000000000);
  t->set_nanos(static_cast<int32_t>(ns % 1000000000));
}

// The annulus position of a world start, or the field's error.
absl::StatusOr<Eigen::Vector2d> StartOf(const AnnulusMap& map, const v1::Point& p, const std::string& field) {
  Eigen::MatrixX2d q(1, 2);
  q << p.x(), p.y();
  absl::StatusOr<Eigen::MatrixX2d> w = map.ToAnnulus(q);
  if (!w.ok()) return Invalid(field, "is outside the region");
  return Eigen::Vector2d(w->row(0).transpose());
}

}  // namespace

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
  session->inbox_ = std::make_unique<ReportInbox>(map->region, map->map, spec.report_tolerance());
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
  resumed.agents_annulus.resize(static_cast<Eigen::Index>(resumed.ids.size()), 2);
  for (size_t i = 0; i < resumed.ids.size(); ++i) {
    auto it = saved.find(resumed.ids[i]);
    if (it == saved.end() || !Find(resumed.ids[i]) || it->second->mode() != v1::AGENT_ACTIVE) {
      return absl::InvalidArgumentError(
          absl::StrCat("state: bar ", i, "'s agent \"", resumed.ids[i], "\" is not active"));
    }
    absl::StatusOr<Eigen::Vector2d> p =
        StartOf(map, it->second->position(), absl::StrCat("state.agents.", resumed.ids[i]));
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
      const Eigen::Vector2d world(s.position().x(), s.position().y());
      absl::Status st = live_world ? setpoints.AddAt(a.view.id, p.transpose(), world, OwnSpeed(a.view.id))
                                   : setpoints.Add(a.view.id, p.transpose(), OwnSpeed(a.view.id));
      if (!st.ok()) return st;
      setpoints.SetHeading(a.view.id, s.heading());
      a.view.setpoint = setpoints.Current(a.view.id);
    }
    a.view.active = active;
    if (s.has_reported()) {
      a.view.has_report = true;
      a.view.reported = Eigen::Vector2d(s.reported().x(), s.reported().y());
      a.view.last_report = s.last_report();
      a.view.report_offset = s.report_offset();
    }
  }
  if (state.driven()) {
    // The fleet drove it before the restart: its agents hold until they report again, and are
    // lost lost_after_s from now if they do not.
    driven_since_ = Clock::now();
    setpoints.MarkDriven();
  }
  tick_ = state.tick();
  return absl::OkStatus();
}

void Session::SaveNow() {
  Record record;
  {
    MutexLock lock(&state_mu_);
    record = RecordLocked();
  }
  Save(record).IgnoreError();  // logged; a drain goes on
}

void Session::HandOver() {
  SaveNow();
  MutexLock lock(&save_mu_);
  handed_over_ = true;
}

void Session::Stop(const absl::Status& reason) {
  {
    MutexLock lock(&run_mu_);
    if (stopped_) return;
    stopped_ = stopping_ = true;  // wakes the loop's Await
  }
  if (loop_.joinable()) loop_.join();
  targets_.Stop();
  saves_.Close(absl::OkStatus());  // the record waiting, if any, is saved before the saver ends
  if (saver_.joinable()) saver_.join();
  {
    MutexLock lock(&save_mu_);
    save_closed_ = true;  // the manager may delete the record now: no save may bring it back
  }
  CloseSinks(reason);
}

void Session::CloseSinks(const absl::Status& reason) {
  std::vector<std::shared_ptr<FrameSink>> sinks;
  std::shared_ptr<v1::Frame> last;
  absl::Status with;
  {
    MutexLock lock(&frame_mu_);
    sinks.swap(sinks_);
    // A failed session's streams were closed with its failure: later ones get it too.
    if (!sinks_closed_) closed_with_ = reason;
    sinks_closed_ = true;
    with = closed_with_;
    if (latest_) last = std::make_shared<v1::Frame>(*latest_);
  }
  for (const auto& sink : sinks) {
    if (with.ok() && last) {
      last->set_stopped(true);
      sink->Offer(last);
    }
    sink->Close(with);
  }
}

void Session::Fail(const absl::Status& why) {
  std::optional<Record> record;
  {
    MutexLock lock(&state_mu_);
    failure_ = why;
    failed_ = true;
    try {
      record = RecordLocked();  // the failure with the last good state
    } catch (const std::exception& e) {
      spdlog::error("session {}: its failure could not be recorded: {}", id_, e.what());
    }
  }
  if (record) saves_.Put(std::move(*record));  // the saver writes it before it ends
  CloseSinks(why);
}

absl::Status Session::failure() const {
  MutexLock lock(&state_mu_);
  return failure_;
}

absl::Status Session::RefuseIfFailed() const {
  if (failure_.ok()) return absl::OkStatus();
  return absl::FailedPreconditionError(
      absl::StrCat("session ", id_, " has failed (", failure_.message(), "); delete it and start another"));
}

void Session::Subscribe(std::shared_ptr<FrameSink> sink) {
  std::shared_ptr<const v1::Frame> first;
  absl::Status closed;
  {
    MutexLock lock(&frame_mu_);
    if (sinks_closed_) {
      closed = closed_with_.ok() ? absl::NotFoundError(absl::StrCat("session ", id_, " stopped")) : closed_with_;
    } else {
      sinks_.push_back(sink);
      first = latest_;
    }
  }
  if (!closed.ok()) return sink->Close(closed);  // stopped between the lookup and now
  if (first) sink->Offer(first);
}

void Session::Unsubscribe(const FrameSink* sink) {
  MutexLock lock(&frame_mu_);
  sinks_.erase(std::remove_if(sinks_.begin(), sinks_.end(), [&](const auto& s) { return s.get() == sink; }),
               sinks_.end());
}

void Session::TakeDriving(const std::shared_ptr<FrameSink>& sink) {
  std::shared_ptr<FrameSink> previous;
  {
    MutexLock lock(&frame_mu_);
    previous = driver_.lock();
    driver_ = sink;
  }
  if (previous && previous != sink) {
    spdlog::info("session {}: a newer Drive stream took over", id_);
    previous->Close(absl::AbortedError(
        absl::StrCat("drive: a newer Drive stream took session ", id_, " over (one drives a session at a time)")));
  }
}

bool Session::Drives(const FrameSink* sink) const {
  MutexLock lock(&frame_mu_);
  return driver_.lock().get() == sink;
}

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
    if (!agent->view.active) {
      if (absl::Status s = Rejoin(*agent, report.annulus, &report.world); !s.ok()) {
        spdlog::warn("session {}: agent {} could not rejoin: {}", id_, agent_id, std::string(s.message()));
        continue;
      }
      ++revision_;
      spdlog::info("session {}: agent {} rejoined (revision {})", id_, agent_id, revision_);
    }
    plan_->setpoints->Observe(agent_id, report.world, Seconds(report.at));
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

std::shared_ptr<v1::Frame> Session::PlanStep() {
  ApplyReports();
  CheckLost();
  LiveCoverage& live = *plan_->live;
  SetpointTracker& setpoints = *plan_->setpoints;
  const bool partition = dormant_.empty();
  if (partition) {
    live.Advance(spec_.time_scale() * period_s_);
    if (live.world_placement()) {
      // The targets are searched on the session's worker: the newest finished ones are taken and
      // the new bars offered, so no frame waits for a search (the targets lag a few frames).
      if (std::optional<LiveTargets> found = targets_.Take()) live.AdoptTargets(*found);
      if (live.TargetsBehind()) targets_.Offer(live.TargetRequest());  // a settled session searches no more
    }
    // The dynamics say where each agent should go; the tracker says how far it may go there.
    const LiveSnapshot wish = live.Snapshot(false);
    const double now_s = Seconds(Clock::now());
    std::vector<Setpoint> previous;
    previous.reserve(wish.ids.size());
    for (const std::string& id : wish.ids) previous.push_back(setpoints.Current(id));
    for (size_t i = 0; i < wish.ids.size(); ++i) {
      if (live.world_placement()) {
        // To the sector's minimiser in the site, along the shortest path (into narrow parts too).
        const Eigen::Vector2d from = previous[i].world;
        absl::StatusOr<Eigen::Vector2d> to = live.WorldWish(wish.ids[i], from, spec_.time_scale() * period_s_);
        setpoints.NextInWorld(wish.ids[i], to.ok() ? *to : from, live.model().paths(), now_s);
      } else {
        setpoints.Next(wish.ids[i], wish.agents_annulus.row(i).transpose(), now_s);
      }
    }
    // No two setpoints closer than the bodies and the separation: a step that would bring one
    // closer waits a period.
    KeepApart(setpoints, wish.ids, previous, SetpointSeparation(spec_));
    for (const std::string& id : wish.ids) {
      const Setpoint& next = setpoints.Current(id);
      live.Report(id, next.annulus).IgnoreError();
      if (Agent* a = Find(id)) a->view.setpoint = next;
    }
  }
  std::vector<AgentView> views;
  views.reserve(agents_.size());
  for (const Agent& a : agents_) views.push_back(a.view);
  std::shared_ptr<v1::Frame> frame =
      frames_->Assemble(id_, revision_, live.Snapshot(), views, *plan_->model, partition);
  frame->set_tick(++tick_);
  return frame;
}

void Session::Loop() {
  auto to_duration = [](double s) {
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
  };
  Clock::duration period;
  {
    MutexLock lock(&state_mu_);
    period = to_duration(period_s_);
  }
  auto next = Clock::now() + period;
  const auto save_every = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(deps_.backend->config().session_save_seconds));
  auto next_save = Clock::now() + save_every;
  for (;;) {
    {
      MutexLock lock(&run_mu_);
      if (run_mu_.AwaitFor([this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(run_mu_) { return stopping_; },
                           next - Clock::now())) {
        return;
      }
    }
    std::vector<std::shared_ptr<FrameSink>> sinks;
    std::shared_ptr<const v1::Frame> frame;
    {
      MutexLock lock(&frame_mu_);
      if (planned_) {
        Now(planned_->mutable_time());
        latest_ = frame = std::move(planned_);
        sinks = sinks_;
      }
    }
    for (const auto& sink : sinks) sink->Offer(frame);
    std::shared_ptr<v1::Frame> planned;
    std::optional<Record> record;
    try {
      MutexLock lock(&state_mu_);
      if (deps_.backend->config().step_fault) deps_.backend->config().step_fault(id_, tick_ + 1);
      planned = PlanStep();
      period = to_duration(period_s_);  // an update may have changed the rate
      if (Clock::now() >= next_save) {
        record = RecordLocked();
        next_save = Clock::now() + save_every;
      }
    } catch (const std::exception& e) {
      // A programmer's error in a step must not take the server down: the session stops, and says
      // why to its streams, its record and every later request.
      spdlog::error("session {}: planning step failed: {}; the session stops", id_, e.what());
      {
        MutexLock lock(&run_mu_);
        stopping_ = true;
      }
      Fail(absl::InternalError(absl::StrCat("session ", id_, " stopped: its planning step failed: ", e.what())));
      return;
    }
    {
      MutexLock lock(&frame_mu_);
      planned_ = std::move(planned);
    }
    if (record) saves_.Put(std::move(*record));  // the saver thread writes it: a slow store delays no frame
    next += period;
    if (Clock::now() > next) next = Clock::now();  // late: the next frame as soon as it is planned
  }
}

absl::StatusOr<v1::Session> Session::Update(const v1::UpdateSessionRequest& request) {
  MutexLock lock(&state_mu_);
  if (absl::Status s = RefuseIfFailed(); !s.ok()) return s;
  // Acknowledged means stored, and an update that is not stored changes nothing: what it changes
  // is kept here and put back if the store refuses the record. The report inbox and the trails,
  // which the Drive threads and the frames see at once, change only once the record is stored.
  Undo undo{spec_,     agents_,   plan_->model, *plan_->setpoints, plan_->live->Snapshot(false),
            period_s_, revision_, dormant_,     driven_since_};
  Pending once_stored;
  if (absl::Status s = ApplyLocked(request, once_stored); !s.ok()) return s;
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
  if (once_stored.report_tolerance) inbox_->SetTolerance(*once_stored.report_tolerance);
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

absl::Status Session::ApplyLocked(const v1::UpdateSessionRequest& request, Pending& once_stored) {
  using U = v1::UpdateSessionRequest;
  LiveCoverage& live = *plan_->live;
  switch (request.update_case()) {
    case U::kDensity:
    case U::kDensityId: {
      absl::StatusOr<DensityModel> density =
          request.update_case() == U::kDensity
              ? DensityFromProto(request.density())
              : deps_.backend->ResolveDensity(TenantContext(), request.density_id(), nullptr);
      if (!density.ok()) return density.status();
      absl::StatusOr<std::shared_ptr<const CoverageModel>> model = deps_.backend->Model(plan_->map, *density);
      if (!model.ok()) return model.status();
      if (absl::Status s = live.SetModel(*model); !s.ok()) return s;
      plan_->model = *model;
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
        if (setpoints.Has(a.view.id)) setpoints.SetMaxSpeed(a.view.id, OwnSpeed(a.view.id)).IgnoreError();
        a.view.max_speed = setpoints.MaxSpeed(a.view.id);
      }
      once_stored.report_tolerance = spec_.report_tolerance();
      period_s_ = 1.0 / spec_.rate_hz();
      break;
    }
    default:
      return Invalid("update", "missing (density, density_id, join, leave, gains or settings)");
  }
  return absl::OkStatus();
}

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
  return out;
}

v1::SessionState Session::StateLocked() const {
  v1::SessionState out;
  out.set_tick(tick_);  // the step the dynamics stand at: a resumed session's next frame is tick_ + 1
  Now(out.mutable_save_time());
  out.set_driven(driven_since_.has_value());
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
    if (a.view.active) {
      *s->mutable_position() = ToPoint(a.view.setpoint.world);
      s->set_heading(a.view.setpoint.heading);
    }
    s->set_max_speed(a.view.max_speed);
    if (a.view.has_report) {
      *s->mutable_reported() = ToPoint(a.view.reported);
      s->set_last_report(a.view.last_report);
      s->set_report_offset(a.view.report_offset);
    }
  }
  return out;
}

Session::Record Session::RecordLocked() {
  v1::Session session = DescribeLocked();
  Record out;
  out.seq = ++records_built_;
  (void)google::protobuf::util::MessageToJsonString(session, &out.json);
  return out;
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
  return absl::OkStatus();
}

}  // namespace covplan
