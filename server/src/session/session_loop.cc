// A session's loop: one planning step per period, its frame offered to every stream.
#include "covplan/server/session.h"

#include <algorithm>
#include <cmath>
#include <string_view>
#include <unordered_map>

#include "absl/strings/str_cat.h"
#include "covplan/api/convert.h"
#include "covplan/coverage/length_metric.h"
#include "covplan/server/session_spec.h"
#include "session/session_parts.h"
#include "spdlog/spdlog.h"

namespace covplan {

using session_internal::Now;

std::shared_ptr<v1::Frame> Session::PlanStep() {
  ApplyReports();
  CheckLost();
  LiveCoverage& live = *plan_->live;
  SetpointTracker& setpoints = *plan_->setpoints;
  const bool partition = dormant_.empty();
  // Each agent by id for this step (agents_ keeps its size through it): the step looks agents up
  // in O(1) each, not by N scans of the fleet (ApplyReports still scans per report).
  std::unordered_map<std::string_view, Agent*> by_id;
  by_id.reserve(agents_.size());
  for (Agent& a : agents_) by_id.emplace(a.view.id, &a);
  auto find = [&by_id](const std::string& id) -> Agent* {
    auto it = by_id.find(id);
    return it == by_id.end() ? nullptr : it->second;
  };
  if (partition) {
    // While every active agent is paused the dynamics stand still: a resume goes on from the bars
    // as they were. With some paused, the others go on round them (their dynamics' agents are
    // reported at their held setpoints below).
    const bool frozen = EveryActiveAgentPaused();
    if (!frozen) live.Advance(spec_.time_scale() * period_s_);
    if (!frozen && live.world_placement()) {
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
    const PolygonPaths& free = live.model().paths();
    // Each agent's control this step. A paused agent brakes to rest within its limits (at once
    // without any); a stopped one holds.
    std::vector<v1::ControlMode> control(wish.ids.size(), v1::CONTROL_RUNNING);
    for (size_t i = 0; i < wish.ids.size(); ++i) {
      if (const Agent* a = find(wish.ids[i])) control[i] = a->view.control;
    }
    auto pause = [&](size_t i) {
      if (control[i] == v1::CONTROL_STOPPED) return setpoints.Hold(wish.ids[i], previous[i]);
      setpoints.Brake(wish.ids[i], previous[i], &free);
    };
    bool limited = false;
    for (size_t i = 0; i < wish.ids.size(); ++i) {
      limited = limited || setpoints.LimitsOf(wish.ids[i]).limited();
      if (control[i] != v1::CONTROL_RUNNING) {
        pause(i);
        continue;
      }
      if (live.follows_in_world()) {
        // To the sector's minimiser in the site (or, on a site with several obstacles, to the
        // dynamics' agent's image), along the shortest path (into narrow parts too).
        const Eigen::Vector2d from = previous[i].world;
        absl::StatusOr<Eigen::Vector2d> to = live.WorldWish(wish.ids[i], from, spec_.time_scale() * period_s_);
        setpoints.NextInWorld(wish.ids[i], to.ok() ? *to : from, live.model().paths(), now_s);
      } else {
        setpoints.Next(wish.ids[i], wish.agents_annulus.row(i).transpose(), now_s, &free);
      }
    }
    // No two setpoints closer than the bodies and the separation: a step that would bring one
    // closer waits a period. With kinematic limits no one steps aside (a turn its limits forbid)
    // and one held brakes within its limits instead of stopping dead.
    const std::vector<std::string> held = KeepApart(setpoints, wish.ids, previous, SetpointSeparation(spec_),
                                                    live.follows_in_world() && !limited ? &free : nullptr);
    for (size_t i = 0; i < wish.ids.size(); ++i) {
      // KeepApart steps aside only agents it held, which a paused one may be: it pauses all the same.
      if (control[i] != v1::CONTROL_RUNNING) {
        pause(i);
      } else if (limited && std::find(held.begin(), held.end(), wish.ids[i]) != held.end()) {
        setpoints.Brake(wish.ids[i], previous[i], &free);
      }
    }
    for (const std::string& id : wish.ids) {
      const Setpoint& next = setpoints.Current(id);
      live.Report(id, next.annulus).IgnoreError();
      if (Agent* a = find(id)) a->view.setpoint = next;
    }
  }
  std::vector<AgentView> views;
  views.reserve(agents_.size());
  for (const Agent& a : agents_) views.push_back(a.view);
  std::shared_ptr<v1::Frame> frame =
      frames_->Assemble(id_, revision_, live.Snapshot(), views, *plan_->model, partition);
  frame->set_tick(++tick_);
  frame->set_resumed_from_tick(resumed_from_tick_);
  frame->set_resumed_at_tick(resumed_at_tick_);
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

}  // namespace covplan
