#include "covplan/coverage/length_metric.h"

#include <algorithm>

namespace covplan {

PolarPoint MakePolarPoint(const Eigen::Vector2d& q, double r0) {
  PolarPoint out;
  out.radius = std::max(q.norm(), r0);
  out.angle = std::atan2(q.y(), q.x());
  if (out.angle < 0) out.angle += 2 * M_PI;
  out.tangent = std::sqrt(std::max(0.0, out.radius * out.radius - r0 * r0));
  out.hidden = std::acos(std::min(1.0, r0 / out.radius));
  return out;
}

Eigen::Vector2d ClampToAnnulus(const Eigen::Vector2d& p, double r0) {
  const double r = p.norm();
  if (r < r0) return r > 0 ? Eigen::Vector2d(p * (r0 / r)) : Eigen::Vector2d(r0, 0);
  if (r > 1) return p / r;
  return p;
}

Eigen::Vector2d TangentToAnnulus(const Eigen::Vector2d& p, const Eigen::Vector2d& u, double r0) {
  const double r = p.norm();
  if (!(r > 0)) return u;
  const Eigen::Vector2d radial = p / r;
  const double outward = u.dot(radial);
  const bool on_inner = r <= r0 * (1 + 1e-9), on_outer = r >= 1 - 1e-9;
  if ((on_inner && outward < 0) || (on_outer && outward > 0)) return u - outward * radial;
  return u;
}

AnnulusGeodesic Geodesic(const Eigen::Vector2d& p, const Eigen::Vector2d& q, double r0) {
  AnnulusGeodesic g;
  g.from = ClampToAnnulus(p, r0);
  g.to = ClampToAnnulus(q, r0);
  const double rp = g.from.norm(), rq = g.to.norm();
  const double hp = std::acos(std::min(1.0, r0 / rp)), hq = std::acos(std::min(1.0, r0 / rq));
  const double delta = AngleBetween(g.from, g.to);
  if (delta <= hp + hq) {
    g.first = (g.to - g.from).norm();
    return g;
  }
  // Round the disk on the side q lies to: counter-clockwise when q is counter-clockwise of p.
  const double side = Cross(g.from, g.to) >= 0 ? 1.0 : -1.0;
  const double ap = std::atan2(g.from.y(), g.from.x());
  g.around = true;
  g.arc_from = ap + side * hp;
  g.arc_to = ap + side * (delta - hq);
  g.enter = r0 * Eigen::Vector2d(std::cos(g.arc_from), std::sin(g.arc_from));
  g.leave = r0 * Eigen::Vector2d(std::cos(g.arc_to), std::sin(g.arc_to));
  g.first = std::sqrt(std::max(0.0, rp * rp - r0 * r0));
  g.arc = r0 * (delta - hp - hq);
  g.last = std::sqrt(std::max(0.0, rq * rq - r0 * r0));
  return g;
}

Eigen::Vector2d AnnulusGeodesic::At(double s) const {
  s = std::clamp(s, 0.0, length());
  if (!around) return first > 0 ? Eigen::Vector2d(from + (s / first) * (to - from)) : from;
  if (s <= first) return first > 0 ? Eigen::Vector2d(from + (s / first) * (enter - from)) : enter;
  s -= first;
  if (s <= arc) {
    const double r0 = enter.norm();
    const double angle = arc_from + (arc > 0 ? s / arc : 0.0) * (arc_to - arc_from);
    return r0 * Eigen::Vector2d(std::cos(angle), std::sin(angle));
  }
  s -= arc;
  return last > 0 ? Eigen::Vector2d(leave + (s / last) * (to - leave)) : to;
}

double AnnulusDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& q, double r0, Eigen::Vector2d* grad_p) {
  const double rp = std::max(p.norm(), r0), rq = std::max(q.norm(), r0);
  const double ap = std::acos(std::min(1.0, r0 / rp)), aq = std::acos(std::min(1.0, r0 / rq));
  const double delta = AngleBetween(p, q);
  if (delta <= ap + aq) {
    const Eigen::Vector2d pq = p - q;
    const double d = pq.norm();
    if (grad_p) *grad_p = d > 0 ? Eigen::Vector2d(pq / d) : Eigen::Vector2d::Zero();
    return d;
  }
  const double tp = std::sqrt(rp * rp - r0 * r0), tq = std::sqrt(rq * rq - r0 * r0);
  if (grad_p) {
    // Radially t_p / |p|; around the circle r0 / |p| away from q, so the gradient is the unit
    // vector from the tangent point to p.
    const Eigen::Vector2d radial = p / rp;
    const Eigen::Vector2d ccw(-radial.y(), radial.x());
    const double side = (p.x() * q.y() - p.y() * q.x()) >= 0 ? 1.0 : -1.0;
    *grad_p = (tp * radial - side * r0 * ccw) / rp;
  }
  return tp + tq + r0 * (delta - ap - aq);
}

}  // namespace covplan
