#include "covplan/coverage/sector_cost.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Dense>

#include "covplan/coverage/length_metric.h"

namespace covplan {
namespace {

constexpr double kTwoPi = 2 * M_PI;
constexpr double kWideSector = 0.75 * M_PI;

// Projected Newton from `start` on F over the closed annulus: a step by the positive part of the
// Hessian, its outward part dropped on a boundary circle, halved until F decreases enough.
Eigen::Vector2d Descend(const SectorQuadrature& q, int i, Eigen::Vector2d p, double* value) {
  const double r0 = q.mass().inner_radius();
  p = ClampToAnnulus(p, r0);
  SectorCost c = EvaluateSectorCost(q, i, p, SectorMetric::kLength);
  for (int it = 0; it < 60; ++it) {
    const Eigen::Matrix2d h = PositivePart(c.hessian, 1e-9 * std::max(c.mass, 1e-300));
    const Eigen::Vector2d step = TangentToAnnulus(p, -h.ldlt().solve(c.gradient), r0);
    const double slope = c.gradient.dot(step);
    // Newton's decrement: what the step would still gain, against the cost itself.
    if (!(slope < 0) || step.norm() < 1e-14 || -0.5 * slope <= 1e-14 * c.value) break;
    // The full step first, evaluated with its derivatives (kept when accepted); halved while F
    // does not decrease enough.
    double alpha = 1;
    bool improved = false;
    Eigen::Vector2d next = p;
    SectorCost at;
    for (int k = 0; k < 40; ++k, alpha *= 0.5) {
      next = ClampToAnnulus(p + alpha * step, r0);
      at = EvaluateSectorCost(q, i, next, SectorMetric::kLength, k == 0);
      if (at.value <= c.value + 1e-4 * alpha * slope) {
        improved = true;
        break;
      }
    }
    if (!improved) break;
    const double moved = (next - p).norm();
    p = next;
    c = alpha == 1 ? at : EvaluateSectorCost(q, i, p, SectorMetric::kLength);
    if (moved < 1e-10) break;  // of the annulus' radius: far below what J' can tell apart
  }
  *value = c.value;
  return p;
}

}  // namespace

Eigen::Matrix2d PositivePart(const Eigen::Matrix2d& h, double floor) {
  const double a = h(0, 0), b = 0.5 * (h(0, 1) + h(1, 0)), d = h(1, 1);
  const double mean = 0.5 * (a + d), radius = std::hypot(0.5 * (a - d), b);
  const double l1 = mean + radius, l2 = mean - radius;
  if (l2 >= floor) return (Eigen::Matrix2d() << a, b, b, d).finished();
  // Eigenvector of l1: (b, l1 - a) or (l1 - d, b), whichever is better conditioned.
  Eigen::Vector2d v = std::abs(l1 - a) > std::abs(l1 - d) ? Eigen::Vector2d(b, l1 - a) : Eigen::Vector2d(l1 - d, b);
  if (!(v.norm() > 0)) v = Eigen::Vector2d(1, 0);
  v.normalize();
  const Eigen::Vector2d w(-v.y(), v.x());
  return std::max(l1, floor) * v * v.transpose() + std::max(l2, floor) * w * w.transpose();
}

namespace {

template <class ForEach>
SectorCost Evaluate(ForEach&& for_each, double r0, const Eigen::Vector2d& p, SectorMetric metric,
                    bool with_derivatives) {
  const PolarPoint pp = MakePolarPoint(p, r0);
  const double r = pp.radius;
  const Eigen::Vector2d radial = r > 0 ? Eigen::Vector2d(p / r) : Eigen::Vector2d(1, 0);
  const Eigen::Vector2d ccw(-radial.y(), radial.x());
  // Behind the disk d = t(r) + r0 |phi - phi_q| + const: d_r = t / r, d_rr = r0^2 / (r^2 t), and
  // the angular part bends with the polar frame. t is floored on the circle, where it is stiff.
  const double t = std::max(pp.tangent, 1e-9);
  const Eigen::Matrix2d rr = radial * radial.transpose(), cc = ccw * ccw.transpose();
  const Eigen::Matrix2d rc = radial * ccw.transpose() + ccw * radial.transpose();
  const bool euclidean = metric == SectorMetric::kEuclideanBarrier;
  SectorCost out;
  // The Hessian in pieces: sum 2 w grad d grad d^T (2 w I for nodes in sight), and the sums that
  // multiply the polar frame's terms.
  Eigen::Matrix2d outer = Eigen::Matrix2d::Zero();
  double radial_curvature = 0, sided = 0;
  for_each([&](const MassNode& n, int) {
    const double w = n.mass;
    out.mass += w;
    double delta = std::abs(pp.angle - n.polar.angle);
    if (delta > M_PI) delta = kTwoPi - delta;
    if (euclidean || delta <= pp.hidden + n.polar.hidden) {
      const Eigen::Vector2d diff = p - n.annulus;
      out.value += w * (diff.squaredNorm() + n.annulus_spread);
      if (with_derivatives) {
        out.gradient += 2 * w * diff;
        outer(0, 0) += 2 * w;
        outer(1, 1) += 2 * w;
      }
      return;
    }
    const double d = pp.tangent + n.polar.tangent + r0 * (delta - pp.hidden - n.polar.hidden);
    out.value += w * (d * d + n.annulus_spread);
    if (!with_derivatives) return;
    const double side = Cross(p, n.annulus) >= 0 ? 1.0 : -1.0;  // q counter-clockwise of p
    const Eigen::Vector2d grad_d = (t * radial - side * r0 * ccw) / r;
    out.gradient += 2 * w * d * grad_d;
    outer += 2 * w * grad_d * grad_d.transpose();
    radial_curvature += 2 * w * d;
    sided += 2 * w * d * side;
  });
  if (with_derivatives) {
    // sum 2 w d H_d with H_d = r0^2/(r^2 t) rr + t/r^2 cc + side r0/r^2 (rc).
    out.hessian =
        outer + radial_curvature * (r0 * r0 / (r * r * t) * rr + t / (r * r) * cc) + sided * (r0 / (r * r)) * rc;
  }
  return out;
}

}  // namespace

SectorCost EvaluateSectorCost(const SectorQuadrature& q, int i, const Eigen::Vector2d& p, SectorMetric metric,
                              bool with_derivatives) {
  return Evaluate([&](auto&& visit) { q.ForEach(i, visit); }, q.mass().inner_radius(), p, metric, with_derivatives);
}

Eigen::Vector2d SectorCentroid(const SectorQuadrature& q, int i, SectorMetric metric, const Eigen::Vector2d* hint) {
  const double r0 = q.mass().inner_radius();
  double mass = 0;
  Eigen::Vector2d first = Eigen::Vector2d::Zero();
  q.ForEach(i, [&](const MassNode& n, int) {
    mass += n.mass;
    first += n.mass * n.annulus;
  });
  const double a = q.bars()[i], b = q.SectorEnd(i);
  if (!(mass > 0)) {
    const double mid = 0.5 * (a + b), radius = 0.5 * (1 + r0);
    return {radius * std::cos(mid), radius * std::sin(mid)};
  }
  const Eigen::Vector2d mean = first / mass;
  if (metric == SectorMetric::kEuclideanBarrier) return mean;
  std::vector<Eigen::Vector2d> starts = {ClampToAnnulus(mean, r0)};
  // A hint counts only if it lies over the sector (or a sector's width beside it): one from
  // another sector would start the descent in someone else's basin.
  if (hint) {
    const double angle = a + WrapAngle(std::atan2(hint->y(), hint->x()) - a);
    const double over = std::min(angle - b, a + 2 * M_PI - angle);
    if (angle <= b || over <= b - a) starts.insert(starts.begin(), ClampToAnnulus(*hint, r0));
  }
  // A sector wider than about pi can have a minimum on each side of the disk (seen on random
  // mixtures from 3.4 rad on, never below); from 3 pi / 4 on, the best point of a polar grid over
  // the sector is a second start.
  const bool wide = b - a > kWideSector;
  if (wide) {
    // The grid is judged on the coarse quadrature (one node per bin): it only picks a start.
    double best_grid = std::numeric_limits<double>::infinity();
    Eigen::Vector2d grid_start = starts.front();
    for (int j = 0; j < 12; ++j) {
      const double angle = a + (b - a) * (j + 0.5) / 12;
      for (double radius : {r0 + 0.15 * (1 - r0), std::sqrt(r0), 1 - 0.15 * (1 - r0)}) {
        const Eigen::Vector2d p(radius * std::cos(angle), radius * std::sin(angle));
        const double value = Evaluate([&](auto&& visit) { q.ForEachCoarse(i, visit); }, r0, p, metric, false).value;
        if (value < best_grid) best_grid = value, grid_start = p;
      }
    }
    starts.resize(1);  // the hint, or else the centre of mass
    starts.push_back(grid_start);
  }
  Eigen::Vector2d best = starts.front();
  double best_value = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& s : starts) {
    double value = 0;
    const Eigen::Vector2d p = Descend(q, i, s, &value);
    if (value < best_value) best_value = value, best = p;
    // A narrower sector's cost has one basin: once the first start converged, the rest agree.
    if (!wide) break;
  }
  return best;
}

}  // namespace covplan
