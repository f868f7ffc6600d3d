// Setpoints a robot's controller can follow, made from where the live dynamics want each agent
// and where the robot really is. The dynamics (LiveCoverage) move agents as fast as their gains
// say and reports carry GNSS/odometry noise; a robot needs a reference that moves at most at its
// speed limit, does not twitch with every report, and waits for it when it stops.
//
// Each period an agent's setpoint moves from where it was towards a goal, at most
// max_speed x period in the world (exactly, measured as the chord between consecutive setpoints),
// along the polar interpolation in the annulus (so it stays in the region). The goal is:
//   - the dynamics' new position, while the robot tracks its setpoint (kFollowing), or for an
//     agent of a session that nobody drives (kSimulated);
//   - the robot's filtered position, once it strays more than track_tolerance from the setpoint
//     (kReturning): the setpoint comes back to the robot instead of running away from it;
//   - the setpoint itself, in a driven session, for an agent silent longer than hold_after
//     (kHolding), or that has never reported.
// Reports are smoothed by an exponential filter of time constant filter_time (the estimate moves
// by 1 - exp(-dt / filter_time) of the way to each report, dt the time since the previous one);
// the first report of an agent is taken as it is. Headings are the direction of the last step
// (radians, counter-clockwise from +x); an agent that has not moved yet faces its first goal.
//
//   SetpointTracker tracker(map, rules);
//   tracker.Add("a", start_annulus, 0);
//   tracker.Observe("a", reported_world, now_s);
//   Setpoint s = tracker.Next("a", dynamics_annulus, now_s);
#ifndef COVPLAN_COVERAGE_SETPOINT_TRACKER_H_
#define COVPLAN_COVERAGE_SETPOINT_TRACKER_H_

#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "covplan/conformal/annulus_map.h"
#include "covplan/coverage/kinematic_limits.h"
#include "covplan/geometry/polygon_paths.h"

namespace covplan {

struct SetpointRules {
  double period = 0.1;           // seconds between setpoints
  double max_speed = 2;          // m/s, for agents without their own limit
  double filter_time = 0.25;     // seconds, the reports' filter time constant (0: no smoothing)
  double track_tolerance = 1.5;  // metres between the filtered position and the setpoint
  double hold_after = 0.5;       // seconds without a report before a driven agent's setpoint holds
  // For agents without their own (0: none): the setpoint's acceleration (m/s^2, of its velocity
  // vector) and turn rate (rad/s, of its heading), kept by LimitStep (kinematic_limits.h).
  double max_acceleration = 0;
  double max_turn_rate = 0;
};

enum class TrackMode { kSimulated, kFollowing, kReturning, kHolding };

struct Setpoint {
  Eigen::Vector2d world = Eigen::Vector2d::Zero();     // metres
  Eigen::Vector2d annulus = Eigen::Vector2d::Zero();   // annulus position of `world`
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();  // m/s: the last step / period
  double heading = 0;                                  // radians
  TrackMode mode = TrackMode::kSimulated;
};

class SetpointTracker {
 public:
  // map    the session's map (shared with its coverage model)
  // rules  InvalidArgument naming the field when one is not a positive finite number
  //        (filter_time may be 0)
  static absl::StatusOr<SetpointTracker> Create(std::shared_ptr<const AnnulusMap> map, const SetpointRules& rules);

  absl::Status SetRules(const SetpointRules& rules);
  const SetpointRules& rules() const { return rules_; }

  // Starts agent `id`'s setpoint at annulus position `p`, at rest; max_speed 0 takes the rules'.
  // InvalidArgument when p is outside the annulus or max_speed is negative or not finite.
  absl::Status Add(const std::string& id, const Eigen::Vector2d& p, double max_speed);
  // The same at world point `world` (metres, its annulus image `p`): a resumed agent stays where it
  // was, a narrow part's point included (the annulus has it on the part's mouth).
  absl::Status AddAt(const std::string& id, const Eigen::Vector2d& p, const Eigen::Vector2d& world, double max_speed);
  void Remove(const std::string& id);
  bool Has(const std::string& id) const { return agents_.count(id) > 0; }
  // InvalidArgument for a negative or non-finite limit; 0 takes the rules' again.
  absl::Status SetMaxSpeed(const std::string& id, double max_speed);
  double MaxSpeed(const std::string& id) const;
  // Agent `id`'s own acceleration and turn-rate limits (0: the rules'); InvalidArgument for a
  // negative or non-finite one, NotFound for an unknown id.
  absl::Status SetKinematics(const std::string& id, double max_acceleration, double max_turn_rate);
  // The limits agent `id`'s setpoints keep: its own, else the rules'.
  KinematicLimits LimitsOf(const std::string& id) const;

  // A measured position of agent `id` (world metres, inside the region) at `time_s` (seconds on a
  // monotonic clock, when it was measured). `weight` in (0, 1] scales its share of the filter's
  // step (a less certain report moves the estimate less); an agent's first report is taken as it
  // is. The first report anywhere makes the session driven.
  void Observe(const std::string& id, const Eigen::Vector2d& world, double time_s, double weight = 1);
  bool driven() const { return driven_; }
  // A resumed session that was driven: its agents hold until they report again.
  void MarkDriven() { driven_ = true; }
  // A resumed agent faces where it faced (radians).
  void SetHeading(const std::string& id, double heading);
  // The filtered position, once the agent has reported.
  bool Estimate(const std::string& id, Eigen::Vector2d* world) const;

  // The next setpoint of agent `id`, given the dynamics' new annulus position for it. With
  // acceleration or turn-rate limits the step is LimitStep's, in `free` (the site's free space;
  // null: the step is not capped by it).
  Setpoint Next(const std::string& id, const Eigen::Vector2d& dynamics_annulus, double now_s,
                const PolygonPaths* free = nullptr);
  // The same, in the world (LiveCoverage's world placement): `wish` (metres) is in sight of the
  // setpoint in the site (LiveCoverage::WorldWish), so the step is the straight chord towards it,
  // at most max_speed x period; a returning setpoint goes along its shortest path in `paths` (the
  // site's) to the robot. The annulus position follows the world one (a narrow part's point lies on
  // its mouth's arc there).
  Setpoint NextInWorld(const std::string& id, const Eigen::Vector2d& wish, const PolygonPaths& paths, double now_s);
  // The current setpoint (the last Next, or the start).
  const Setpoint& Current(const std::string& id) const;
  // Puts agent `id`'s setpoint back to `at` (a previous one), at rest: velocity zero, the heading
  // kept. Nothing for an unknown id.
  void Hold(const std::string& id, const Setpoint& at);
  // Puts agent `id`'s setpoint at world point `world` (metres; `p` its annulus image), at rest,
  // facing `heading` (radians; NaN keeps the heading): a resumed agent's setpoint taken to where its
  // robot reports it is. Nothing for an unknown id or a point that is not finite.
  void Place(const std::string& id, const Eigen::Vector2d& p, const Eigen::Vector2d& world, double heading);
  // Agent `id`'s setpoint from `from` (a previous one) braking to rest within its limits: Hold
  // where it has no acceleration or turn-rate limit. Nothing for an unknown id.
  void Brake(const std::string& id, const Setpoint& from, const PolygonPaths* free);
  // Puts agent `id`'s setpoint at world point `to` (metres, in sight of `from` in the site), a
  // step from `from` (a previous setpoint): a step aside round another robot. Nothing for an
  // unknown id or a point outside the map.
  void StepAside(const std::string& id, const Setpoint& from, const Eigen::Vector2d& to);
  // Periods in a row agent `id` was held or stepped aside by KeepApart, and the side (+1 left,
  // -1 right of its way) of its last step aside; KeepApart keeps them.
  int held_periods(const std::string& id) const;
  int aside_side(const std::string& id) const;
  void SetKept(const std::string& id, int held_periods, int aside_side);

 private:
  struct Agent {
    Setpoint setpoint;
    double max_speed = 0;                            // 0: the rules'
    double max_acceleration = 0, max_turn_rate = 0;  // 0: the rules'
    bool moved = false;                              // heading set by a step
    bool reported = false;
    double last_report_s = 0;
    Eigen::Vector2d estimate = Eigen::Vector2d::Zero();
    int held_periods = 0;  // KeepApart's
    int aside_side = 0;
  };
  SetpointTracker(std::shared_ptr<const AnnulusMap> map, const SetpointRules& rules)
      : map_(std::move(map)), rules_(rules) {}
  // The farthest point towards `goal` (annulus) whose world chord from `from` is within `reach`.
  Setpoint Towards(const Setpoint& from, const Eigen::Vector2d& goal, double reach) const;
  // The mode of agent `a` now: simulated, holding, returning to its robot or following.
  TrackMode ModeOf(const Agent& a, double now_s) const;
  // Stores `next` as a's setpoint with its mode, velocity and heading (facing `facing`, world
  // metres, while it has not moved yet).
  Setpoint Finish(Agent& a, Setpoint next, TrackMode mode, const Eigen::Vector2d* facing);
  // Stores LimitStep's step from `previous` towards `wanted` (world), going to `goal`, as a's
  // setpoint with its mode; one the map cannot place holds.
  Setpoint FinishLimited(Agent& a, const KinematicLimits& limits, const Setpoint& previous,
                         const Eigen::Vector2d& wanted, const Eigen::Vector2d& goal, TrackMode mode,
                         const PolygonPaths* free);

  std::shared_ptr<const AnnulusMap> map_;
  SetpointRules rules_;
  std::map<std::string, Agent> agents_;
  bool driven_ = false;
};

// Keeps the setpoints of different agents at least `min_distance` metres apart (2 x robot radius +
// separation): where two of this period's setpoints are closer than that and closer than their
// previous ones were, one of them is held at its previous setpoint (SetpointTracker::Hold): the
// one whose own step closed the gap more (the later in `ids`' order on a tie), or the other when
// that one is held already, until no pair is; so a queue moves from its head. So setpoints never approach each
// other below the distance, and agents that start too close (a rejoin beside another robot) may
// only move apart. With `paths` (the site's), one held kAsideAfter periods in a row (a robot
// parked on its target, on its way) steps aside instead where it can: its step turned by 30 to 150
// degrees (the least that works), to the side it went last first, in sight inside the free space
// and clear of the others by the same rule, so that it goes round the parked robot along its
// circle of min_distance (backwards at first where a wall leaves no room on the near side).
// previous  each id's setpoint before this period's Next, in `ids`' order.
// Returns the ids held (not those stepped aside).
inline constexpr int kAsideAfter = 10;
std::vector<std::string> KeepApart(SetpointTracker& tracker, const std::vector<std::string>& ids,
                                   const std::vector<Setpoint>& previous, double min_distance,
                                   const PolygonPaths* paths = nullptr);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_SETPOINT_TRACKER_H_
