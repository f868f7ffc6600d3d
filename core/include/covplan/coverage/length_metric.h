// The length metric of the annulus Xi = { r0 <= |w| <= 1 }: the length of the shortest path
// between two points that stays out of the inner disk (the obstacle's image). The outer circle
// never blocks a geodesic, so the path is the segment when it clears the disk and otherwise
// tangent + arc + tangent. Closed form, with its gradient in the first point.
//
//   Eigen::Vector2d grad;
//   double d = AnnulusDistance(p, q, r0, &grad);   // grad = d/dp d(p, q), a unit vector
#ifndef COVPLAN_COVERAGE_LENGTH_METRIC_H_
#define COVPLAN_COVERAGE_LENGTH_METRIC_H_

#include <cmath>

#include <Eigen/Core>

#include "covplan/geometry/region.h"

namespace covplan {

// a reduced to [0, 2 pi).
inline double WrapAngle(double a) {
  a = std::fmod(a, 2 * M_PI);
  return a < 0 ? a + 2 * M_PI : a;
}

// The smallest angle between the directions of p and q, in [0, pi].
inline double AngleBetween(const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
  return std::atan2(std::abs(Cross(p, q)), p.dot(q));
}

// p, q  annulus points, |p|, |q| >= r0 > 0. Returns d(p, q); with `grad_p`, also the gradient of d
// with respect to p (zero when p == q). The segment pq misses the open disk exactly when
// angle(p, q) <= acos(r0/|p|) + acos(r0/|q|).
double AnnulusDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& q, double r0,
                       Eigen::Vector2d* grad_p = nullptr);

// The shortest path from p to q in Xi: the segment when it clears the inner disk, else the
// tangent from p to the circle, an arc of it, and the tangent to q.
struct AnnulusGeodesic {
  Eigen::Vector2d from = Eigen::Vector2d::Zero(), to = Eigen::Vector2d::Zero();
  bool around = false;                                                               // tangent + arc + tangent
  Eigen::Vector2d enter = Eigen::Vector2d::Zero(), leave = Eigen::Vector2d::Zero();  // tangent points
  double arc_from = 0, arc_to = 0;      // the arc's angles (unwrapped, in the direction of travel)
  double first = 0, arc = 0, last = 0;  // lengths of its three pieces (first = all when straight)
  double length() const { return first + arc + last; }
  // The point at distance s along it, s clamped into [0, length()].
  Eigen::Vector2d At(double s) const;
};
AnnulusGeodesic Geodesic(const Eigen::Vector2d& p, const Eigen::Vector2d& q, double r0);

// A point's share of the metric, precomputed once where the point is used with many partners.
struct PolarPoint {
  double radius = 1;   // |q|
  double angle = 0;    // arg q in [0, 2 pi)
  double tangent = 0;  // sqrt(|q|^2 - r0^2), the tangent length to the inner circle
  double hidden = 0;   // acos(r0 / |q|), the half-angle q sees past the disk
};
PolarPoint MakePolarPoint(const Eigen::Vector2d& q, double r0);

// The nearest point of Xi to p (radially onto the inner or outer circle).
Eigen::Vector2d ClampToAnnulus(const Eigen::Vector2d& p, double r0);
// A velocity u at p restricted to the directions that keep p in Xi: on the inner circle (within
// 1e-9 relative) its inward radial part is dropped, on the outer circle its outward part. A
// gradient flow with this projection comes to rest at a boundary minimiser instead of pressing
// against the boundary forever.
Eigen::Vector2d TangentToAnnulus(const Eigen::Vector2d& p, const Eigen::Vector2d& u, double r0);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_LENGTH_METRIC_H_
