#include "covplan/coverage/kinematic_limits.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace covplan {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// As SetpointTracker's reach: a controller comparing with the limits finds them kept after the
// published coordinates' rounding.
constexpr double kMargin = 1 - 1e-9;

// The largest speed s from which braking at `a` (m/s^2) in steps of `dt` stops within `d` metres,
// the step taken at s included: s^2 / (2a) + 2 s dt <= d. Braking straight on from there keeps it
// (each braking step leaves the rest of the distance enough for the slower speed).
double StopWithin(double d, double a, double dt) {
  if (!(d > 0)) return 0;
  return a * (-2 * dt + std::sqrt(4 * dt * dt + 2 * d / a));
}

}  // namespace

KinematicState LimitStep(const KinematicState& from, const Eigen::Vector2d& wanted, const Eigen::Vector2d& goal,
                         const KinematicLimits& limits, double dt, const PolygonPaths* free) {
  const double a = limits.max_acceleration > 0 ? limits.max_acceleration : kInf;
  const double w = limits.max_turn_rate > 0 ? limits.max_turn_rate : kInf;
  const double dv = a * dt;  // the most the velocity vector may change in a period
  const Eigen::Vector2d p = from.position, v = from.velocity;
  const double speed = v.norm();
  const Eigen::Vector2d want = wanted - p;
  const double want_len = want.norm();
  const double theta = from.heading;
  const double theta_want = want_len > 1e-12 ? std::atan2(want.y(), want.x()) : theta;
  // A turn at speed changes the velocity too: at most asin(dv / speed) keeps some speed reachable.
  double turn_cap = w * dt;
  if (std::isfinite(dv) && speed > dv) turn_cap = std::min(turn_cap, std::asin(dv / speed));
  const double turn = std::clamp(std::remainder(theta_want - theta, 2 * M_PI), -turn_cap, turn_cap);
  const double to_goal = (goal - p).norm();
  const double max_speed = limits.max_speed * kMargin;
  // The farthest a free-space ray needs looking: what stopping from full speed takes.
  const double look = std::isfinite(a) ? max_speed * max_speed / (2 * a) + 2 * max_speed * dt + 1 : max_speed * dt + 1;

  // The turn wanted, half of it, none: straight on always has a speed that keeps the limits.
  for (const double share : {1.0, 0.5, 0.0}) {
    const double heading = theta + share * turn;
    const Eigen::Vector2d u(std::cos(heading), std::sin(heading));
    double cap = max_speed;
    if (std::isfinite(a)) cap = std::min(cap, StopWithin(to_goal, a, dt));
    double room = kInf;
    if (free) {
      room = free->FreeDistance(p, u, look);
      cap = std::min(cap, std::isfinite(a) ? StopWithin(room, a, dt) : room / dt);
    }
    // The speeds along u the acceleration allows: |s u - v| <= dv.
    double lo = 0, hi = kInf;
    if (std::isfinite(dv)) {
      const double c = u.dot(v);
      const double lateral2 = std::max(0.0, speed * speed - c * c);
      // Out of reach only in rounding at the turn cap, or straight on from a velocity off the
      // heading (a state the limits did not make): then the nearest speed.
      if (lateral2 > dv * dv && share > 0) continue;
      const double h = std::sqrt(std::max(0.0, dv * dv - lateral2));
      lo = std::max(0.0, c - h);
      hi = c + h;
    }
    if (lo > cap && share > 0) continue;
    const double s_want = std::max(0.0, want.dot(u)) / dt;  // the wanted step's share along u
    double s = std::clamp(s_want, lo, std::max(lo, std::min(hi, cap)));
    // Straight on and still too fast (a state the limits did not make: a start at speed, a lowered
    // limit, a wall met by a turn it could not finish): the free space and the speed limit win over
    // the acceleration (a lowered speed limit is a zone's or a safety rule's, and holds at once).
    if (s * dt > room) s = room / dt;
    s = std::min(s, max_speed);
    KinematicState out;
    out.position = p + s * dt * u;
    out.velocity = s * u;
    out.heading = std::remainder(heading, 2 * M_PI);
    return out;
  }
  return from;  // not reached: the straight-on share returns
}

}  // namespace covplan
