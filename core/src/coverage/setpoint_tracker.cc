#include "covplan/coverage/setpoint_tracker.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"

namespace covplan {
namespace {

absl::Status CheckPositive(double value, const char* field, bool zero_ok) {
  if (!std::isfinite(value) || value < 0 || (!zero_ok && value == 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": must be a ", zero_ok ? "non-negative" : "positive", " number, got ", value));
  }
  return absl::OkStatus();
}

// Setpoints are compared with the limit by a controller downstream; leave it a relative margin
// that no rounding of the published coordinates can eat.
constexpr double kReachMargin = 1 - 1e-9;

}  // namespace

absl::StatusOr<SetpointTracker> SetpointTracker::Create(std::shared_ptr<const AnnulusMap> map,
                                                        const SetpointRules& rules) {
  if (!map) return absl::InvalidArgumentError("map: missing");
  SetpointTracker tracker(std::move(map), SetpointRules{});
  if (absl::Status s = tracker.SetRules(rules); !s.ok()) return s;
  return tracker;
}

absl::Status SetpointTracker::SetRules(const SetpointRules& rules) {
  if (absl::Status s = CheckPositive(rules.period, "period", false); !s.ok()) return s;
  if (absl::Status s = CheckPositive(rules.max_speed, "max_speed", false); !s.ok()) return s;
  if (absl::Status s = CheckPositive(rules.filter_time, "filter_time", true); !s.ok()) return s;
  if (absl::Status s = CheckPositive(rules.track_tolerance, "track_tolerance", false); !s.ok()) return s;
  if (absl::Status s = CheckPositive(rules.hold_after, "hold_after", false); !s.ok()) return s;
  if (absl::Status s = CheckPositive(rules.max_acceleration, "max_acceleration", true); !s.ok()) return s;
  if (absl::Status s = CheckPositive(rules.max_turn_rate, "max_turn_rate", true); !s.ok()) return s;
  rules_ = rules;
  return absl::OkStatus();
}

absl::Status SetpointTracker::Add(const std::string& id, const Eigen::Vector2d& p, double max_speed) {
  if (absl::Status s = CheckPositive(max_speed, "max_speed", true); !s.ok()) return s;
  Eigen::MatrixX2d q(1, 2);
  q.row(0) = p.transpose();
  absl::StatusOr<Eigen::MatrixX2d> world = map_->ToWorld(q);
  if (!world.ok()) return world.status();
  Agent agent;
  agent.setpoint.annulus = p;
  agent.setpoint.world = world->row(0).transpose();
  agent.max_speed = max_speed;
  agents_[id] = agent;
  return absl::OkStatus();
}

absl::Status SetpointTracker::AddAt(const std::string& id, const Eigen::Vector2d& p, const Eigen::Vector2d& world,
                                    double max_speed) {
  if (!world.allFinite()) return absl::InvalidArgumentError("position: must be finite");
  if (absl::Status s = Add(id, p, max_speed); !s.ok()) return s;
  agents_[id].setpoint.world = world;
  return absl::OkStatus();
}

void SetpointTracker::Remove(const std::string& id) { agents_.erase(id); }

absl::Status SetpointTracker::SetMaxSpeed(const std::string& id, double max_speed) {
  if (absl::Status s = CheckPositive(max_speed, "max_speed", true); !s.ok()) return s;
  auto it = agents_.find(id);
  if (it == agents_.end()) return absl::NotFoundError(absl::StrCat("agent ", id, " has no setpoint"));
  it->second.max_speed = max_speed;
  return absl::OkStatus();
}

double SetpointTracker::MaxSpeed(const std::string& id) const {
  auto it = agents_.find(id);
  const double own = it == agents_.end() ? 0 : it->second.max_speed;
  return own > 0 ? own : rules_.max_speed;
}

absl::Status SetpointTracker::SetKinematics(const std::string& id, double max_acceleration, double max_turn_rate) {
  if (absl::Status s = CheckPositive(max_acceleration, "max_acceleration", true); !s.ok()) return s;
  if (absl::Status s = CheckPositive(max_turn_rate, "max_turn_rate", true); !s.ok()) return s;
  auto it = agents_.find(id);
  if (it == agents_.end()) return absl::NotFoundError(absl::StrCat("agent ", id, " has no setpoint"));
  it->second.max_acceleration = max_acceleration;
  it->second.max_turn_rate = max_turn_rate;
  return absl::OkStatus();
}

KinematicLimits SetpointTracker::LimitsOf(const std::string& id) const {
  KinematicLimits out;
  out.max_speed = MaxSpeed(id);
  out.max_acceleration = rules_.max_acceleration;
  out.max_turn_rate = rules_.max_turn_rate;
  auto it = agents_.find(id);
  if (it != agents_.end()) {
    if (it->second.max_acceleration > 0) out.max_acceleration = it->second.max_acceleration;
    if (it->second.max_turn_rate > 0) out.max_turn_rate = it->second.max_turn_rate;
  }
  return out;
}

Setpoint SetpointTracker::FinishLimited(Agent& a, const KinematicLimits& limits, const Setpoint& previous,
                                        const Eigen::Vector2d& wanted, const Eigen::Vector2d& goal, TrackMode mode,
                                        const PolygonPaths* free) {
  KinematicState from;
  from.position = previous.world;
  from.velocity = previous.velocity;
  from.heading = previous.heading;
  const KinematicState to = LimitStep(from, wanted, goal, limits, rules_.period, free);
  Setpoint next = previous;
  next.mode = mode;
  absl::StatusOr<Eigen::MatrixX2d> image = map_->ToAnnulus(to.position.transpose());
  if (image.ok()) {
    next.world = to.position;
    next.annulus = image->row(0).transpose();
    next.velocity = to.velocity;
    next.heading = to.heading;
  } else {
    next.velocity = Eigen::Vector2d::Zero();  // the map cannot place it: stay
  }
  a.moved = true;  // the heading is the limiter's from now on
  a.setpoint = next;
  return next;
}

void SetpointTracker::Observe(const std::string& id, const Eigen::Vector2d& world, double time_s, double weight) {
  auto it = agents_.find(id);
  if (it == agents_.end()) return;
  Agent& a = it->second;
  if (!a.reported || rules_.filter_time == 0) {
    a.estimate = world;
  } else {
    const double dt = std::max(0.0, time_s - a.last_report_s);
    const double alpha = std::clamp(weight, 0.0, 1.0) * (1 - std::exp(-dt / rules_.filter_time));
    a.estimate += alpha * (world - a.estimate);
  }
  a.reported = true;
  a.last_report_s = std::max(a.last_report_s, time_s);
  driven_ = true;
}

void SetpointTracker::SetHeading(const std::string& id, double heading) {
  auto it = agents_.find(id);
  if (it == agents_.end() || !std::isfinite(heading)) return;
  it->second.setpoint.heading = heading;
  it->second.moved = true;
}

bool SetpointTracker::Estimate(const std::string& id, Eigen::Vector2d* world) const {
  auto it = agents_.find(id);
  if (it == agents_.end() || !it->second.reported) return false;
  *world = it->second.estimate;
  return true;
}

const Setpoint& SetpointTracker::Current(const std::string& id) const { return agents_.at(id).setpoint; }

Setpoint SetpointTracker::Towards(const Setpoint& from, const Eigen::Vector2d& goal, double reach) const {
  const Eigen::Vector2d a = from.annulus;
  const double ra = a.norm(), rb = goal.norm();
  const double ta = std::atan2(a.y(), a.x());
  const double turn = std::remainder(std::atan2(goal.y(), goal.x()) - ta, 2 * M_PI);
  auto along = [&](double t) {
    const double r = ra + t * (rb - ra), angle = ta + t * turn;
    return Eigen::Vector2d(r * std::cos(angle), r * std::sin(angle));
  };
  // World position of along(t), or nothing when the map cannot place it.
  auto world_at = [&](double t, Eigen::Vector2d* w) {
    Eigen::MatrixX2d q(1, 2);
    q.row(0) = along(t).transpose();
    absl::StatusOr<Eigen::MatrixX2d> out = map_->ToWorld(q);
    if (!out.ok()) return false;
    *w = out->row(0).transpose();
    return true;
  };
  Setpoint out = from;
  Eigen::Vector2d w;
  if (world_at(1, &w) && (w - from.world).norm() <= reach) {
    out.annulus = goal;
    out.world = w;
    return out;
  }
  // Bisection keeps `lo` within reach (t = 0 is the setpoint itself), so the step never exceeds
  // it however the map stretches the path; 40 halvings leave less than 1e-12 of the path.
  double lo = 0, hi = 1;
  Eigen::Vector2d best = from.world;
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (world_at(mid, &w) && (w - from.world).norm() <= reach) {
      lo = mid;
      best = w;
    } else {
      hi = mid;
    }
  }
  if (lo > 0) {
    out.annulus = along(lo);
    out.world = best;
  }
  return out;
}

TrackMode SetpointTracker::ModeOf(const Agent& a, double now_s) const {
  if (!driven_) return TrackMode::kSimulated;
  if (!a.reported || now_s - a.last_report_s > rules_.hold_after) return TrackMode::kHolding;
  const double off = (a.estimate - a.setpoint.world).norm();
  // Hysteresis: a setpoint that came back follows again once the robot is within half the
  // tolerance, so it does not flip between the two at the threshold.
  const bool returning =
      off > rules_.track_tolerance || (a.setpoint.mode == TrackMode::kReturning && off > 0.5 * rules_.track_tolerance);
  return returning ? TrackMode::kReturning : TrackMode::kFollowing;
}

Setpoint SetpointTracker::Finish(Agent& a, Setpoint next, TrackMode mode, const Eigen::Vector2d* facing) {
  const Setpoint& previous = a.setpoint;
  next.mode = mode;
  const Eigen::Vector2d step = next.world - previous.world;
  next.velocity = step / rules_.period;
  if (step.norm() > 1e-9) {
    next.heading = std::atan2(step.y(), step.x());
    a.moved = true;
  } else if (!a.moved && facing) {
    const Eigen::Vector2d to = *facing - previous.world;
    if (to.norm() > 1e-9) next.heading = std::atan2(to.y(), to.x());
  }
  a.setpoint = next;
  return next;
}

Setpoint SetpointTracker::Next(const std::string& id, const Eigen::Vector2d& dynamics_annulus, double now_s,
                               const PolygonPaths* free) {
  Agent& a = agents_.at(id);
  const Setpoint previous = a.setpoint;
  const TrackMode mode = ModeOf(a, now_s);
  Eigen::Vector2d goal = dynamics_annulus;
  if (mode == TrackMode::kReturning) {
    Eigen::MatrixX2d q(1, 2);
    q.row(0) = a.estimate.transpose();
    absl::StatusOr<Eigen::MatrixX2d> w = map_->ToAnnulus(q);
    goal = w.ok() ? Eigen::Vector2d(w->row(0).transpose()) : previous.annulus;
  }
  const double reach = MaxSpeed(id) * rules_.period * kReachMargin;
  const Setpoint next = mode == TrackMode::kHolding ? previous : Towards(previous, goal, reach);
  if (const KinematicLimits limits = LimitsOf(id); limits.limited()) {
    absl::StatusOr<Eigen::MatrixX2d> goal_world = map_->ToWorld(goal.transpose());
    const Eigen::Vector2d to =
        mode == TrackMode::kHolding || !goal_world.ok() ? next.world : Eigen::Vector2d(goal_world->row(0).transpose());
    return FinishLimited(a, limits, previous, next.world, to, mode, free);
  }
  Eigen::Vector2d facing;
  const Eigen::Vector2d* face = nullptr;
  if (!a.moved) {
    Eigen::MatrixX2d q(1, 2);
    q.row(0) = dynamics_annulus.transpose();
    absl::StatusOr<Eigen::MatrixX2d> w = map_->ToWorld(q);
    if (w.ok()) {
      facing = w->row(0).transpose();
      face = &facing;
    }
  }
  return Finish(a, next, mode, face);
}

Setpoint SetpointTracker::NextInWorld(const std::string& id, const Eigen::Vector2d& wish, const PolygonPaths& paths,
                                      double now_s) {
  Agent& a = agents_.at(id);
  const Setpoint previous = a.setpoint;
  const TrackMode mode = ModeOf(a, now_s);
  Eigen::Vector2d goal = wish;
  if (mode == TrackMode::kHolding) goal = previous.world;
  if (mode == TrackMode::kReturning) {
    // Back to the robot along its shortest path in the site: up to the path's next corner.
    const Eigen::Vector2d robot = paths.Contains(a.estimate) ? a.estimate : paths.Project(a.estimate);
    const std::vector<Eigen::Vector2d> path = paths.FieldFrom(previous.world).PathTo(robot);
    goal = path.empty() ? previous.world : path.front();
  }
  if (const KinematicLimits limits = LimitsOf(id); limits.limited()) {
    return FinishLimited(a, limits, previous, goal, goal, mode, &paths);
  }
  const double reach = MaxSpeed(id) * rules_.period * kReachMargin;
  Setpoint next = previous;
  const Eigen::Vector2d step = goal - previous.world;
  if (step.norm() > 0) {
    next.world = step.norm() <= reach ? goal : Eigen::Vector2d(previous.world + reach / step.norm() * step);
    Eigen::MatrixX2d q(1, 2);
    q.row(0) = next.world.transpose();
    absl::StatusOr<Eigen::MatrixX2d> image = map_->ToAnnulus(q);
    if (image.ok()) {
      next.annulus = image->row(0).transpose();
    } else {
      next = previous;  // the map cannot place it: stay
    }
  }
  return Finish(a, next, mode, &wish);
}

void SetpointTracker::Hold(const std::string& id, const Setpoint& at) {
  auto it = agents_.find(id);
  if (it == agents_.end()) return;
  Setpoint& s = it->second.setpoint;
  const double heading = s.heading;
  const TrackMode mode = s.mode;
  s = at;
  s.velocity = Eigen::Vector2d::Zero();
  s.heading = heading;
  s.mode = mode;
}

void SetpointTracker::Place(const std::string& id, const Eigen::Vector2d& p, const Eigen::Vector2d& world,
                            double heading) {
  auto it = agents_.find(id);
  if (it == agents_.end() || !p.allFinite() || !world.allFinite()) return;
  Setpoint& s = it->second.setpoint;
  s.annulus = p;
  s.world = world;
  s.velocity = Eigen::Vector2d::Zero();
  if (std::isfinite(heading)) {
    s.heading = heading;
    it->second.moved = true;
  }
}

void SetpointTracker::Brake(const std::string& id, const Setpoint& from, const PolygonPaths* free) {
  auto it = agents_.find(id);
  if (it == agents_.end()) return;
  const KinematicLimits limits = LimitsOf(id);
  if (!limits.limited()) return Hold(id, from);
  FinishLimited(it->second, limits, from, from.world, from.world, it->second.setpoint.mode, free);
}

void SetpointTracker::StepAside(const std::string& id, const Setpoint& from, const Eigen::Vector2d& to) {
  auto it = agents_.find(id);
  if (it == agents_.end()) return;
  absl::StatusOr<Eigen::MatrixX2d> w = map_->ToAnnulus(to.transpose());
  if (!w.ok()) return;
  Agent& a = it->second;
  a.setpoint = from;
  Setpoint next = from;
  next.world = to;
  next.annulus = w->row(0).transpose();
  Finish(a, next, from.mode, nullptr);
}

int SetpointTracker::held_periods(const std::string& id) const {
  auto it = agents_.find(id);
  return it == agents_.end() ? 0 : it->second.held_periods;
}

int SetpointTracker::aside_side(const std::string& id) const {
  auto it = agents_.find(id);
  return it == agents_.end() ? 0 : it->second.aside_side;
}

void SetpointTracker::SetKept(const std::string& id, int held_periods, int aside_side) {
  auto it = agents_.find(id);
  if (it == agents_.end()) return;
  it->second.held_periods = held_periods;
  it->second.aside_side = aside_side;
}

namespace {

// Whether agent k at `p` keeps the rule against every other agent, where it is now and where it
// was: at least `min_distance` from it, or no closer than from k's previous setpoint.
bool ClearOfOthers(const SetpointTracker& tracker, const std::vector<std::string>& ids,
                   const std::vector<Setpoint>& previous, size_t k, const Eigen::Vector2d& p, double min_distance) {
  const Eigen::Vector2d from = previous[k].world;
  for (size_t j = 0; j < ids.size(); ++j) {
    if (j == k) continue;
    for (const Eigen::Vector2d& q : {tracker.Current(ids[j]).world, previous[j].world}) {
      const double after = (p - q).norm();
      if (after < min_distance && after < (from - q).norm()) return false;
    }
  }
  return true;
}

}  // namespace

std::vector<std::string> KeepApart(SetpointTracker& tracker, const std::vector<std::string>& ids,
                                   const std::vector<Setpoint>& previous, double min_distance,
                                   const PolygonPaths* paths) {
  const size_t n = ids.size();
  if (!(min_distance > 0)) {
    for (const std::string& id : ids) tracker.SetKept(id, 0, 0);
    return {};
  }
  std::vector<char> is_held(n, 0);
  std::vector<Eigen::Vector2d> intended(n);
  for (size_t i = 0; i < n; ++i) intended[i] = tracker.Current(ids[i]).world;
  // A pair breaks the rule when it ends closer than the distance and closer than it was. Holding
  // one of its agents puts it back where it was; a pair both held is as it was. The one held is
  // the one whose own step closed the gap more (the follower in a queue, so the one ahead goes
  // on and the queue moves: holding the one ahead would hold both for ever), the later in order
  // on a tie. Each pass holds one more agent, so at most n passes.
  for (size_t pass = 0; pass < n; ++pass) {
    bool changed = false;
    for (size_t i = 0; i < n && !changed; ++i) {
      const Eigen::Vector2d pi = tracker.Current(ids[i]).world;
      for (size_t j = i + 1; j < n; ++j) {
        const Eigen::Vector2d pj = tracker.Current(ids[j]).world;
        const double d = (pi - pj).norm();
        const double before = (previous[i].world - previous[j].world).norm();
        if (d >= min_distance || d >= before) continue;
        // How much each step alone closed the gap.
        const double closed_i = before - (pi - previous[j].world).norm();
        const double closed_j = before - (previous[i].world - pj).norm();
        size_t k = closed_i > closed_j ? i : j;
        if (is_held[k]) k = k == i ? j : i;
        if (is_held[k]) continue;  // both held: as they were
        tracker.Hold(ids[k], previous[k]);
        is_held[k] = 1;
        changed = true;
        break;
      }
    }
    if (!changed) break;
  }
  // Held a while: aside, round the other, by the least turn of its step that is clear.
  std::vector<std::string> kept;
  for (size_t k = 0; k < n; ++k) {
    const int periods = tracker.held_periods(ids[k]);
    int side = tracker.aside_side(ids[k]);
    if (!is_held[k]) {
      tracker.SetKept(ids[k], 0, side);
      continue;
    }
    const Eigen::Vector2d from = previous[k].world, step = intended[k] - from;
    bool aside = false;
    if (paths && periods + 1 >= kAsideAfter && step.norm() > 0) {
      const int first = side != 0 ? side : 1;
      for (double degrees : {30.0, 60.0, 90.0, 120.0, 150.0}) {
        for (int sign : {first, -first}) {
          const double a = sign * degrees * M_PI / 180;
          const Eigen::Vector2d p = from + Eigen::Vector2d(std::cos(a) * step.x() - std::sin(a) * step.y(),
                                                           std::sin(a) * step.x() + std::cos(a) * step.y());
          if (!paths->Contains(p) || !paths->Visible(from, p)) continue;
          if (!ClearOfOthers(tracker, ids, previous, k, p, min_distance)) continue;
          tracker.StepAside(ids[k], previous[k], p);
          side = sign;
          aside = true;
          break;
        }
        if (aside) break;
      }
    }
    tracker.SetKept(ids[k], periods + 1, side);
    if (!aside) kept.push_back(ids[k]);
  }
  return kept;
}

}  // namespace covplan
