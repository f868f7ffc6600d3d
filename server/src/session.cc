#include "covplan/server/session.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include <google/protobuf/util/json_util.h>

#include "absl/strings/str_cat.h"
#include "covplan/coverage/fleet_start.h"
#include "covplan/coverage/length_metric.h"
#include "covplan/coverage/live_coverage.h"
#include "covplan/server/convert.h"
#include "spdlog/spdlog.h"

namespace covplan {

struct Session::Plan {
  Backend::RegionMap map;
  std::shared_ptr<const CoverageModel> model;
  std::optional<LiveCoverage> live;
  double simplify_tolerance = 0;  // metres, for bar polylines
};

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kMaxAgents = 1024;

absl::Status Invalid(const std::string& field, const std::string& problem) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", problem));
}

absl::Status CheckAgentId(const std::string& id, const std::string& field) {
  if (id.empty()) return Invalid(field, "missing");
  if (id.size() > 64) return Invalid(field, "longer than 64 characters");
  return absl::OkStatus();
}

absl::Status CheckPoint(const v1::Point& p, const std::string& field) {
  if (!std::isfinite(p.x()) || !std::isfinite(p.y())) return Invalid(field, "has a NaN or infinite coordinate");
  return absl::OkStatus();
}

// The defaults of a session's timing fields, applied in place; InvalidArgument out of range.
absl::Status ResolveTiming(v1::CreateSessionRequest& spec) {
  if (spec.rate_hz() == 0) spec.set_rate_hz(10);
  if (spec.time_scale() == 0) spec.set_time_scale(1);
  if (spec.lost_after_s() == 0) spec.set_lost_after_s(2);
  if (spec.max_speed() == 0) spec.set_max_speed(2);
  if (!(spec.rate_hz() >= 0.5 && spec.rate_hz() <= 100)) {
    return Invalid("rate_hz", absl::StrCat("must be 0.5 to 100, got ", spec.rate_hz()));
  }
  if (!(spec.time_scale() > 0 && spec.time_scale() <= 1000)) {
    return Invalid("time_scale", absl::StrCat("must be above 0 and at most 1000, got ", spec.time_scale()));
  }
  if (!(spec.max_speed() > 0 && spec.max_speed() <= 100)) {
    return Invalid("max_speed", absl::StrCat("must be above 0 and at most 100 m/s, got ", spec.max_speed()));
  }
  if (!(spec.lost_after_s() >= 0.1 && spec.lost_after_s() <= 3600)) {
    return Invalid("lost_after_s", absl::StrCat("must be 0.1 to 3600, got ", spec.lost_after_s()));
  }
  return absl::OkStatus();
}

absl::StatusOr<LiveParams> LiveParamsOf(const v1::CreateSessionRequest& spec) {
  absl::StatusOr<PlanOptions> o = PlanOptionsFromProto(spec.strategy(), spec.parameters());
  if (!o.ok()) return o.status();
  if (o->strategy != Strategy::kSectorial && o->strategy != Strategy::kSectorialCbf) {
    return Invalid("strategy", absl::StrCat("live sessions run sectorial or sectorial-cbf, not ", spec.strategy()));
  }
  LiveParams p;
  p.sector.k_psi = o->k_psi;
  p.sector.k_p = o->k_p;
  p.sector.barrier_rate = o->barrier_rate;
  p.sector.metric = o->strategy == Strategy::kSectorialCbf ? SectorMetric::kEuclideanBarrier : SectorMetric::kLength;
  p.dt = o->dt;
  return p;
}

// Douglas-Peucker: the polyline's vertices that keep it within `tolerance` metres.
void Simplify(const Eigen::MatrixX2d& line, double tolerance, std::vector<v1::Point>& out) {
  const Eigen::Index n = line.rows();
  out.clear();
  if (n == 0) return;
  std::vector<bool> keep(n, false);
  keep[0] = keep[n - 1] = true;
  std::vector<std::pair<Eigen::Index, Eigen::Index>> stack = {{0, n - 1}};
  while (!stack.empty()) {
    auto [a, b] = stack.back();
    stack.pop_back();
    const Eigen::Vector2d pa = line.row(a), pb = line.row(b);
    const Eigen::Vector2d d = pb - pa;
    const double len = d.norm();
    double worst = -1;
    Eigen::Index at = -1;
    for (Eigen::Index i = a + 1; i < b; ++i) {
      const Eigen::Vector2d q = line.row(i).transpose() - pa;
      const double dist = len > 0 ? std::abs(Cross(d, q)) / len : q.norm();
      if (dist > worst) worst = dist, at = i;
    }
    if (at >= 0 && worst > tolerance) {
      keep[at] = true;
      stack.push_back({a, at});
      stack.push_back({at, b});
    }
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (keep[i]) out.push_back(ToPoint(line.row(i).transpose()));
  }
}

void Now(google::protobuf::Timestamp* t) {
  const auto since = std::chrono::system_clock::now().time_since_epoch();
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(since).count();
  t->set_seconds(ns / 1000000000);
  t->set_nanos(static_cast<int32_t>(ns % 1000000000));
}

}  // namespace

Session::Session(const Deps& deps, std::string id, v1::CreateSessionRequest spec, int64_t created_unix_ms,
                 int64_t revision)
    : deps_(deps), id_(std::move(id)), created_unix_ms_(created_unix_ms), spec_(std::move(spec)), revision_(revision) {}

absl::StatusOr<std::shared_ptr<Session>> Session::Start(const Deps& deps, const RequestContext& ctx,
                                                        const std::string& id, const v1::CreateSessionRequest& request,
                                                        int64_t created_unix_ms, int64_t revision) {
  v1::CreateSessionRequest spec = request;
  if (absl::Status s = ResolveTiming(spec); !s.ok()) return s;
  if (spec.agents_size() == 0) return Invalid("agents", "at least one agent is needed");
  if (spec.agents_size() > kMaxAgents) return Invalid("agents", absl::StrCat("at most ", kMaxAgents, " agents"));
  std::set<std::string> ids;
  for (int i = 0; i < spec.agents_size(); ++i) {
    const v1::AgentSpec& a = spec.agents(i);
    const std::string at = absl::StrCat("agents[", i, "]");
    if (absl::Status s = CheckAgentId(a.id(), at + ".id"); !s.ok()) return s;
    if (!ids.insert(a.id()).second) return Invalid(at + ".id", absl::StrCat("\"", a.id(), "\" is repeated"));
    if (a.has_position()) {
      if (absl::Status s = CheckPoint(a.position(), at + ".position"); !s.ok()) return s;
    }
  }
  absl::StatusOr<LiveParams> params = LiveParamsOf(spec);
  if (!params.ok()) return params.status();
  absl::StatusOr<DensityModel> density = deps.backend->ResolveDensity(spec.density_id(), &spec.density());
  if (!density.ok()) return density.status();
  absl::StatusOr<Backend::RegionMap> map = deps.backend->LoadMap(ctx, spec.region_id(), spec.target_vertices());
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
    Eigen::MatrixX2d p(1, 2);
    p << a.position().x(), a.position().y();
    absl::StatusOr<Eigen::MatrixX2d> w = map->map->ToAnnulus(p);
    if (!w.ok()) return Invalid(absl::StrCat("agents[", i, "].position"), "is outside the region");
    start.row(i) = w->row(0);
  }
  absl::StatusOr<LiveCoverage> live = LiveCoverage::Create(*model, *params, order, start);
  if (!live.ok()) return live.status();

  std::shared_ptr<Session> session(new Session(deps, id, spec, created_unix_ms, revision));
  session->period_s_ = 1.0 / spec.rate_hz();
  session->time_scale_ = spec.time_scale();
  session->lost_after_s_ = spec.lost_after_s();
  auto plan = std::make_unique<Plan>();
  plan->map = std::move(*map);
  plan->model = std::move(*model);
  plan->live.emplace(std::move(*live));
  plan->simplify_tolerance = 1e-3 * BoundingDiagonal(plan->map.region.outer);
  session->plan_ = std::move(plan);
  for (const std::string& agent : order) {
    session->agents_.push_back(Agent{agent});
    session->known_ids_.insert(agent);
  }
  {
    std::lock_guard<std::mutex> lock(session->state_mu_);
    session->Persist();
    session->planned_ = session->PlanStep();
  }
  session->planner_ = std::thread([s = session.get()] { s->PlannerLoop(); });
  session->publisher_ = std::thread([s = session.get()] { s->PublisherLoop(); });
  spdlog::info("[{}] session {} started: region {}, {} agents, {} Hz", ctx.request_id, id, spec.region_id(), n,
               spec.rate_hz());
  return session;
}

Session::~Session() { Stop(absl::CancelledError("session destroyed")); }

void Session::Stop(const absl::Status& reason) {
  {
    std::lock_guard<std::mutex> lock(run_mu_);
    if (stopped_) return;
    stopped_ = stopping_ = true;
  }
  run_cv_.notify_all();
  if (planner_.joinable()) planner_.join();
  if (publisher_.joinable()) publisher_.join();
  std::vector<std::shared_ptr<FrameSink>> sinks;
  std::shared_ptr<v1::Frame> last;
  {
    std::lock_guard<std::mutex> lock(frame_mu_);
    sinks.swap(sinks_);
    sinks_closed_ = true;
    closed_with_ = reason;
    if (latest_) last = std::make_shared<v1::Frame>(*latest_);
  }
  for (const auto& sink : sinks) {
    if (reason.ok() && last) {
      last->set_stopped(true);
      sink->Offer(last);
    }
    sink->Close(reason);
  }
}

void Session::Subscribe(std::shared_ptr<FrameSink> sink) {
  std::shared_ptr<const v1::Frame> first;
  absl::Status closed;
  {
    std::lock_guard<std::mutex> lock(frame_mu_);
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
  std::lock_guard<std::mutex> lock(frame_mu_);
  sinks_.erase(std::remove_if(sinks_.begin(), sinks_.end(), [&](const auto& s) { return s.get() == sink; }),
               sinks_.end());
}

absl::Status Session::Report(const v1::DriveRequest& request) {
  const auto now = Clock::now();
  std::lock_guard<std::mutex> lock(reports_mu_);
  for (int i = 0; i < request.reports_size(); ++i) {
    const v1::AgentReport& r = request.reports(i);
    const std::string at = absl::StrCat("reports[", i, "]");
    if (!known_ids_.count(r.agent_id())) {
      return Invalid(at + ".agent_id", absl::StrCat("no agent \"", r.agent_id(), "\" in session ", id_));
    }
    if (!r.has_position()) return Invalid(at + ".position", "missing");
    if (absl::Status s = CheckPoint(r.position(), at + ".position"); !s.ok()) return s;
  }
  for (const v1::AgentReport& r : request.reports()) {
    pending_[r.agent_id()] = {Eigen::Vector2d(r.position().x(), r.position().y()), now};
  }
  return absl::OkStatus();
}

void Session::ApplyReports() {
  std::map<std::string, Pending> reports;
  {
    std::lock_guard<std::mutex> lock(reports_mu_);
    reports.swap(pending_);
  }
  LiveCoverage& live = *plan_->live;
  for (const auto& [agent_id, report] : reports) {
    auto agent = std::find_if(agents_.begin(), agents_.end(), [&](const Agent& a) { return a.id == agent_id; });
    if (agent == agents_.end()) continue;  // left since it reported
    Eigen::MatrixX2d p(1, 2);
    p.row(0) = report.world.transpose();
    absl::StatusOr<Eigen::MatrixX2d> w = plan_->map.map->ToAnnulus(p);
    if (!w.ok()) {
      spdlog::debug("session {}: agent {} reported ({}, {}) outside the region; ignored", id_, agent_id,
                    report.world.x(), report.world.y());
      continue;
    }
    agent->driven = true;
    agent->last_report = report.at;
    agent->reported = report.world;
    const Eigen::Vector2d annulus = w->row(0).transpose();
    if (agent->active) {
      live.Report(agent_id, annulus).IgnoreError();
    } else if (live.Join(agent_id, annulus).ok()) {
      agent->active = true;
      ++revision_;
      spdlog::info("session {}: agent {} rejoined (revision {})", id_, agent_id, revision_);
    }
  }
}

void Session::CheckLost() {
  const auto now = Clock::now();
  for (Agent& a : agents_) {
    if (!a.active || !a.driven) continue;
    if (std::chrono::duration<double>(now - a.last_report).count() <= lost_after_s_) continue;
    if (!plan_->live->Remove(a.id).ok()) continue;  // the last active agent stays
    a.active = false;
    ++revision_;
    spdlog::info("session {}: agent {} lost after {:.1f} s silent (revision {})", id_, a.id, lost_after_s_, revision_);
  }
}

std::shared_ptr<v1::Frame> Session::PlanStep() {
  ApplyReports();
  CheckLost();
  LiveCoverage& live = *plan_->live;
  const LiveSnapshot start = live.Snapshot(false);
  live.Advance(time_scale_ * period_s_);
  LimitSpeed(start);
  const LiveSnapshot snap = live.Snapshot();

  auto frame = std::make_shared<v1::Frame>();
  frame->set_session_id(id_);
  frame->set_revision(revision_);
  frame->set_full_state(true);
  frame->set_sim_time(snap.time);
  frame->set_imbalance(snap.imbalance);
  frame->set_cost(snap.cost);
  frame->set_total_mass(snap.total_mass);
  const int n = static_cast<int>(snap.ids.size());
  for (int i = 0; i < n; ++i) {
    BarCache& cache = bar_cache_[snap.ids[i]];
    // A bar's preimage crosses every mesh edge once: recompute only bars that moved.
    if (cache.polyline.empty() || std::abs(cache.angle - snap.bars[i]) > 1e-6) {
      cache.angle = snap.bars[i];
      Simplify(plan_->model->BarPolyline(snap.bars[i]), plan_->simplify_tolerance, cache.polyline);
    }
    v1::BarState* bar = frame->add_bars();
    bar->set_angle(WrapAngle(snap.bars[i]));
    bar->set_agent_id(snap.ids[i]);
    bar->mutable_polyline()->Add(cache.polyline.begin(), cache.polyline.end());
  }
  for (int i = 0; i < n; ++i) {
    auto agent = std::find_if(agents_.begin(), agents_.end(), [&](const Agent& a) { return a.id == snap.ids[i]; });
    const Eigen::Vector2d world = snap.agents_world.row(i).transpose();
    v1::AgentState* out = frame->add_agents();
    out->set_id(snap.ids[i]);
    out->set_mode(v1::AGENT_ACTIVE);
    *out->mutable_position() = ToPoint(world);
    // The step this period took, from where the agent was (or was reported) to its setpoint.
    auto from = std::find(start.ids.begin(), start.ids.end(), snap.ids[i]);
    const Eigen::Vector2d velocity =
        from == start.ids.end()
            ? Eigen::Vector2d::Zero()
            : Eigen::Vector2d((world - start.agents_world.row(from - start.ids.begin()).transpose()) / period_s_);
    *out->mutable_velocity() = ToPoint(velocity);
    *out->mutable_target() = ToPoint(snap.centroids_world.row(i).transpose());
    out->set_workload(snap.workloads[i]);
    if (agent->driven) *out->mutable_reported() = ToPoint(agent->reported);
  }
  for (Agent& a : agents_) {
    if (a.active) continue;
    v1::AgentState* out = frame->add_agents();
    out->set_id(a.id);
    out->set_mode(v1::AGENT_LOST);
    *out->mutable_reported() = ToPoint(a.reported);
  }
  return frame;
}

// The dynamics move agents as fast as their gain says; a robot cannot. An agent whose step is
// longer than max_speed x period goes that far along the step instead (interpolated in polar
// annulus coordinates, so the point stays in the region), and the dynamics continue from there.
void Session::LimitSpeed(const LiveSnapshot& start) {
  LiveCoverage& live = *plan_->live;
  const LiveSnapshot now = live.Snapshot(false);
  const double reach = spec_.max_speed() * period_s_;
  for (size_t i = 0; i < now.ids.size(); ++i) {
    auto j = std::find(start.ids.begin(), start.ids.end(), now.ids[i]);
    if (j == start.ids.end()) continue;
    const Eigen::Index k = j - start.ids.begin();
    const double step = (now.agents_world.row(i) - start.agents_world.row(k)).norm();
    if (step <= reach) continue;
    const Eigen::Vector2d a = start.agents_annulus.row(k), b = now.agents_annulus.row(i);
    const double ra = a.norm(), rb = b.norm();
    const double ta = std::atan2(a.y(), a.x());
    const double turn = std::remainder(std::atan2(b.y(), b.x()) - ta, 2 * M_PI);
    auto along = [&](double t) {
      const double r = ra + t * (rb - ra), angle = ta + t * turn;
      return Eigen::Vector2d(r * std::cos(angle), r * std::sin(angle));
    };
    // The map stretches the path unevenly: a few secant steps put the world step at the reach.
    double t = reach / step;
    for (int iteration = 0; iteration < 4; ++iteration) {
      Eigen::MatrixX2d q(1, 2);
      q.row(0) = along(t).transpose();
      absl::StatusOr<Eigen::MatrixX2d> w = plan_->map.map->ToWorld(q);
      if (!w.ok()) break;
      const double d = (w->row(0) - start.agents_world.row(k)).norm();
      if (d <= 0 || std::abs(d - reach) < 0.02 * reach) break;
      t = std::min(1.0, t * reach / d);
    }
    live.Report(now.ids[i], along(t)).IgnoreError();
  }
}

void Session::PlannerLoop() {
  auto next = Clock::now();
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period_s_));
  for (;;) {
    next += period;
    {
      std::unique_lock<std::mutex> lock(run_mu_);
      if (run_cv_.wait_until(lock, next, [this] { return stopping_; })) return;
    }
    std::shared_ptr<v1::Frame> frame;
    {
      std::lock_guard<std::mutex> lock(state_mu_);
      frame = PlanStep();
    }
    {
      std::lock_guard<std::mutex> lock(frame_mu_);
      planned_ = std::move(frame);
    }
    if (Clock::now() > next + period) next = Clock::now();  // late: plan again now, do not burst
  }
}

void Session::PublisherLoop() {
  auto next = Clock::now();
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period_s_));
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(run_mu_);
      if (run_cv_.wait_until(lock, next, [this] { return stopping_; })) return;
    }
    std::shared_ptr<v1::Frame> frame;
    std::vector<std::shared_ptr<FrameSink>> sinks;
    {
      std::lock_guard<std::mutex> lock(frame_mu_);
      if (planned_) frame = std::make_shared<v1::Frame>(*planned_);  // the newest plan, or the last one held
      if (frame) {
        frame->set_tick(++tick_);
        Now(frame->mutable_time());
        latest_ = frame;
        sinks = sinks_;
      }
    }
    for (const auto& sink : sinks) sink->Offer(frame);
    next += period;
    if (Clock::now() > next + period) next = Clock::now();
  }
}

absl::StatusOr<v1::Session> Session::Update(const v1::UpdateSessionRequest& request) {
  using U = v1::UpdateSessionRequest;
  std::lock_guard<std::mutex> lock(state_mu_);
  LiveCoverage& live = *plan_->live;
  switch (request.update_case()) {
    case U::kDensity:
    case U::kDensityId: {
      absl::StatusOr<DensityModel> density = request.update_case() == U::kDensity
                                                 ? DensityFromProto(request.density())
                                                 : deps_.backend->ResolveDensity(request.density_id(), nullptr);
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
      if (absl::Status s = CheckAgentId(a.id(), "join.id"); !s.ok()) return s;
      if (std::any_of(agents_.begin(), agents_.end(), [&](const Agent& x) { return x.id == a.id(); })) {
        return absl::AlreadyExistsError(absl::StrCat("join.id: agent \"", a.id(), "\" is already in the session"));
      }
      if (static_cast<int>(agents_.size()) >= kMaxAgents) return Invalid("join", "the session has 1024 agents");
      Eigen::Vector2d p = DepotPositions(plan_->map.map->inner_radius(), 1).row(0).transpose();
      if (a.has_position()) {
        if (absl::Status s = CheckPoint(a.position(), "join.position"); !s.ok()) return s;
        Eigen::MatrixX2d q(1, 2);
        q << a.position().x(), a.position().y();
        absl::StatusOr<Eigen::MatrixX2d> w = plan_->map.map->ToAnnulus(q);
        if (!w.ok()) return Invalid("join.position", "is outside the region");
        p = w->row(0).transpose();
      }
      if (absl::Status s = live.Join(a.id(), p); !s.ok()) return s;
      agents_.push_back(Agent{a.id()});
      *spec_.add_agents() = a;
      std::lock_guard<std::mutex> reports(reports_mu_);
      known_ids_.insert(a.id());
      break;
    }
    case U::kLeave: {
      auto agent = std::find_if(agents_.begin(), agents_.end(), [&](const Agent& x) { return x.id == request.leave(); });
      if (agent == agents_.end()) {
        return absl::NotFoundError(absl::StrCat("leave: no agent \"", request.leave(), "\" in session ", id_));
      }
      if (agent->active) {
        if (absl::Status s = live.Remove(agent->id); !s.ok()) return s;
      }
      agents_.erase(agent);
      auto* specs = spec_.mutable_agents();
      specs->erase(std::remove_if(specs->begin(), specs->end(),
                                  [&](const v1::AgentSpec& x) { return x.id() == request.leave(); }),
                   specs->end());
      std::lock_guard<std::mutex> reports(reports_mu_);
      known_ids_.erase(request.leave());
      pending_.erase(request.leave());
      break;
    }
    case U::kGains: {
      v1::PlanParameters* p = spec_.mutable_parameters();
      absl::StatusOr<PlanOptions> current = PlanOptionsFromProto("", *p);
      if (!current.ok()) return current.status();
      const double k_psi = request.gains().has_k_psi() ? request.gains().k_psi() : current->k_psi;
      const double k_p = request.gains().has_k_p() ? request.gains().k_p() : current->k_p;
      if (absl::Status s = live.SetGains(k_psi, k_p); !s.ok()) return s;
      p->set_k_psi(k_psi);
      p->set_k_p(k_p);
      break;
    }
    default:
      return Invalid("update", "missing (density, density_id, join, leave or gains)");
  }
  ++revision_;
  Persist();
  return DescribeLocked();
}

v1::Session Session::DescribeLocked() const {
  v1::Session out;
  out.set_id(id_);
  *out.mutable_spec() = spec_;
  out.set_revision(revision_);
  SetTimestamp(created_unix_ms_, out.mutable_create_time());
  out.set_running(true);
  return out;
}

v1::Session Session::Describe() const {
  std::lock_guard<std::mutex> lock(state_mu_);
  return DescribeLocked();
}

void Session::Persist() {
  std::string json;
  (void)google::protobuf::util::MessageToJsonString(DescribeLocked(), &json);
  if (absl::Status s = deps_.store->Put(RecordKind::kSession, id_, json); !s.ok()) {
    spdlog::error("session {}: definition not stored: {}", id_, std::string(s.message()));
  }
}

// ---------------------------------------------------------------------------------------------

SessionManager::SessionManager(Backend& backend, Store& store, Metrics& metrics, const ServerConfig& config)
    : backend_(backend), store_(store), metrics_(metrics), config_(config), ids_(std::random_device{}()) {}

SessionManager::~SessionManager() { Shutdown(absl::UnavailableError("server is shutting down")); }

std::string SessionManager::NewId() {
  char id[32];
  std::snprintf(id, sizeof id, "ses_%016llx", static_cast<unsigned long long>(ids_()));
  return id;
}

absl::StatusOr<v1::Session> SessionManager::Create(const RequestContext& ctx, const v1::CreateSessionRequest& request) {
  std::string id;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (shut_down_) return absl::UnavailableError("server is shutting down");
    // Sessions being started count too, so concurrent creations cannot pass the cap.
    if (static_cast<int>(sessions_.size()) + starting_ >= config_.max_sessions) {
      ++metrics_.rejected;
      return absl::ResourceExhaustedError(
          absl::StrCat("sessions: the server runs its limit of ", config_.max_sessions, " sessions"));
    }
    id = NewId();
    ++starting_;
  }
  const auto now = std::chrono::system_clock::now().time_since_epoch();
  const int64_t created = std::chrono::duration_cast<std::chrono::milliseconds>(now).count();
  absl::StatusOr<std::shared_ptr<Session>> session =
      Session::Start({&backend_, &store_, &metrics_}, ctx, id, request, created, 1);
  std::lock_guard<std::mutex> lock(mu_);
  --starting_;
  if (!session.ok()) return session.status();
  if (shut_down_) {
    (*session)->Stop(absl::UnavailableError("server is shutting down"));
    return absl::UnavailableError("server is shutting down");
  }
  sessions_[id] = *session;
  return (*session)->Describe();
}

absl::StatusOr<std::shared_ptr<Session>> SessionManager::Find(const std::string& id) const {
  if (id.empty()) return absl::InvalidArgumentError("id: missing");
  std::lock_guard<std::mutex> lock(mu_);
  auto it = sessions_.find(id);
  if (it == sessions_.end()) return absl::NotFoundError(absl::StrCat("session ", id, " not found"));
  return it->second;
}

absl::StatusOr<v1::ListSessionsResponse> SessionManager::List(const v1::ListRequest& request) const {
  const int size = request.page_size() == 0 ? 100 : request.page_size();
  if (size < 1 || size > 1000) {
    return absl::InvalidArgumentError(absl::StrCat("page_size: must be 1 to 1000, got ", request.page_size()));
  }
  v1::ListSessionsResponse out;
  std::lock_guard<std::mutex> lock(mu_);
  for (auto it = sessions_.upper_bound(request.page_token()); it != sessions_.end(); ++it) {
    if (out.sessions_size() == size) {
      out.set_next_page_token(out.sessions(size - 1).id());
      break;
    }
    *out.add_sessions() = it->second->Describe();
  }
  return out;
}

absl::StatusOr<v1::Session> SessionManager::Update(const RequestContext& ctx, const v1::UpdateSessionRequest& request) {
  absl::StatusOr<std::shared_ptr<Session>> session = Find(request.id());
  if (!session.ok()) return session.status();
  return (*session)->Update(request);
}

absl::Status SessionManager::Delete(const std::string& id) {
  std::shared_ptr<Session> session;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = sessions_.find(id);
    if (it == sessions_.end()) return absl::NotFoundError(absl::StrCat("session ", id, " not found"));
    session = std::move(it->second);
    sessions_.erase(it);
  }
  session->Stop(absl::OkStatus());
  absl::Status s = store_.Delete(RecordKind::kSession, id);
  return absl::IsNotFound(s) ? absl::OkStatus() : s;
}

int SessionManager::RestoreAll() {
  int started = 0;
  std::string after;
  for (;;) {
    absl::StatusOr<StoredPage> page = store_.List(RecordKind::kSession, after, 1000);
    if (!page.ok()) {
      spdlog::error("sessions not restored: {}", std::string(page.status().message()));
      return started;
    }
    for (const StoredRecord& r : page->records) {
      v1::Session stored;
      if (!google::protobuf::util::JsonStringToMessage(r.body, &stored).ok()) {
        spdlog::warn("session {}: stored definition unreadable; skipped", r.id);
        continue;
      }
      RequestContext ctx{"restore-" + r.id};
      const int64_t created = stored.create_time().seconds() * 1000 + stored.create_time().nanos() / 1000000;
      absl::StatusOr<std::shared_ptr<Session>> session = Session::Start(
          {&backend_, &store_, &metrics_}, ctx, r.id, stored.spec(), created, stored.revision());
      if (!session.ok()) {
        spdlog::warn("session {} not restored: {}", r.id, std::string(session.status().message()));
        continue;
      }
      std::lock_guard<std::mutex> lock(mu_);
      sessions_[r.id] = *session;
      ++started;
    }
    if (page->next_after.empty()) return started;
    after = page->next_after;
  }
}

void SessionManager::Shutdown(const absl::Status& reason) {
  std::map<std::string, std::shared_ptr<Session>> sessions;
  {
    std::lock_guard<std::mutex> lock(mu_);
    shut_down_ = true;
    sessions.swap(sessions_);
  }
  for (auto& [id, session] : sessions) session->Stop(reason);
}

bool SessionManager::TryOpenStream() {
  if (streams_.fetch_add(1) + 1 > config_.max_streams) {
    streams_.fetch_sub(1);
    ++metrics_.rejected;
    return false;
  }
  ++metrics_.streams_open;
  return true;
}

void SessionManager::CloseStream() {
  streams_.fetch_sub(1);
  --metrics_.streams_open;
}

int SessionManager::active() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int>(sessions_.size());
}

}  // namespace covplan
