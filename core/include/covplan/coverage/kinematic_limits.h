// A setpoint's step cut to what a robot can follow: its speed, acceleration and turn-rate limits.
// The setpoint logic (SetpointTracker) says where a setpoint should go next; a differential drive
// or a velocity smoother cannot follow a setpoint that goes from rest to full speed in one period
// or reverses in one. LimitStep moves the setpoint as a unicycle instead: its heading turns at
// most max_turn_rate x period towards the wanted direction, its velocity (along the heading)
// changes by at most max_acceleration x period as a vector, and its speed never exceeds
// max_speed nor what lets it stop, braking at max_acceleration along its heading, before the
// goal and inside the free space. That last cap keeps a setpoint that cannot turn in time from
// leaving the free space: braking straight on is always possible and stays inside.
//
//   KinematicState next = LimitStep(previous, wanted_point, goal, limits, period, &free_space);
#ifndef COVPLAN_COVERAGE_KINEMATIC_LIMITS_H_
#define COVPLAN_COVERAGE_KINEMATIC_LIMITS_H_

#include <Eigen/Core>

#include "covplan/geometry/polygon_paths.h"

namespace covplan {

struct KinematicLimits {
  double max_speed = 2;         // m/s, > 0
  double max_acceleration = 0;  // m/s^2, of the velocity vector; 0: none
  double max_turn_rate = 0;     // rad/s, of the heading; 0: none
  bool limited() const { return max_acceleration > 0 || max_turn_rate > 0; }
};

struct KinematicState {
  Eigen::Vector2d position = Eigen::Vector2d::Zero();  // world metres
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();  // m/s, along the heading (or zero)
  double heading = 0;                                  // radians, counter-clockwise from +x
};

// The next state from `from` (the previous setpoint) a period `dt` (seconds, > 0) later.
// wanted  the point the setpoint logic would step to (in sight of from.position)
// goal    where the setpoint is going (metres): its speed lets it stop there
// free    the free space (SetpointTracker's paths); null: no free-space cap
// Within `limits` on every call. Where `from` already breaks them, max_speed and the free space
// hold at once, past max_acceleration if they must: a lowered speed limit (a zone's, a safety
// rule's) is a cap, not a wish.
KinematicState LimitStep(const KinematicState& from, const Eigen::Vector2d& wanted, const Eigen::Vector2d& goal,
                         const KinematicLimits& limits, double dt, const PolygonPaths* free);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_KINEMATIC_LIMITS_H_
