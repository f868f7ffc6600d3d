#include "covplan/geometry/visibility.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "covplan/geometry/region.h"

namespace covplan {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kBlocked = -2;
constexpr double kAngleTolerance = 1e-12;  // an interval of directions that leave the region at once

// A pseudo-angle: strictly increasing with the angle of d over (-pi, pi], without atan2 (the
// diamond angle, in (-2, 2]). Intervals between vertices and lookups only need the order.
double AngleOf(const Eigen::Vector2d& d) {
  const double s = std::abs(d.x()) + std::abs(d.y());
  const double t = d.y() / s;  // in [-1, 1]
  return d.x() >= 0 ? t : (d.y() >= 0 ? 2 - t : -2 - t);
}

// The direction whose pseudo-angle is p (any vector along it).
Eigen::Vector2d Direction(double p) {
  if (p >= 0 && p <= 1) return {1 - p, p};
  if (p > 1) return {1 - p, 2 - p};
  if (p >= -1) return {1 + p, p};
  return {1 + p, -2 - p};
}

}  // namespace

double VisibilityPolygon::Reach(int e, const Eigen::Vector2d& d) const {
  if (e == kBlocked) return 0;
  if (e < 0) return kInf;
  const Eigen::Vector2d a = edges_[e].first - source_, ab = edges_[e].second - edges_[e].first;
  const double denom = Cross(d, ab);
  if (denom == 0) return kInf;
  const double t = Cross(a, ab) / denom, s = Cross(a, d) / denom;
  if (s < -1e-12 || s > 1 + 1e-12 || !(t > eps_)) return kInf;
  return t;
}

VisibilityPolygon::VisibilityPolygon(const std::vector<Segment>& edges, const Eigen::Vector2d& source, double eps)
    : edges_(edges), source_(source), eps_(eps) {
  // Each edge's angular extent as the source sees it, split where it passes the angle +-pi.
  struct Extent {
    double lo, hi;
    int edge;
  };
  std::vector<Extent> extents;
  for (size_t e = 0; e < edges_.size(); ++e) {
    const Eigen::Vector2d a = edges_[e].first - source_, b = edges_[e].second - source_;
    if (a.norm() <= eps_ && b.norm() <= eps_) continue;
    // An edge on a line through the source blocks no ray but its own direction.
    if (std::abs(Cross(a, b)) <= eps_ * (b - a).norm()) {
      if (a.norm() > eps_) angles_.push_back(AngleOf(a));
      if (b.norm() > eps_) angles_.push_back(AngleOf(b));
      continue;
    }
    const double alpha = AngleOf(a), beta = AngleOf(b);
    angles_.push_back(alpha);
    angles_.push_back(beta);
    const double lo = std::min(alpha, beta), hi = std::max(alpha, beta);
    // The short way round (an edge not through the source subtends less than pi) passes the
    // direction (-1, 0) exactly when the pseudo-angles' gap exceeds half the turn.
    if (Cross(a, b) * (alpha < beta ? 1 : -1) > 0) {
      extents.push_back({lo, hi, static_cast<int>(e)});
    } else {
      extents.push_back({-2.0, lo, static_cast<int>(e)});
      extents.push_back({hi, 2.0, static_cast<int>(e)});
    }
  }
  angles_.push_back(-2.0);
  angles_.push_back(2.0);
  // Vertices in one direction (collinear corners) make one critical angle, not slivers between
  // rounded copies of it.
  std::sort(angles_.begin(), angles_.end());
  angles_.erase(
      std::unique(angles_.begin(), angles_.end(), [](double a, double b) { return b - a <= kAngleTolerance; }),
      angles_.end());
  angles_.back() = 2.0;
  // A source on the boundary: the directions that leave the region right there see nothing. The
  // region lies left of every edge (outer ring counter-clockwise, hole clockwise).
  int incoming = -1, outgoing = -1, through = -1;
  for (size_t e = 0; e < edges_.size(); ++e) {
    const Eigen::Vector2d a = edges_[e].first, b = edges_[e].second;
    const Eigen::Vector2d ab = b - a;
    const double t = std::clamp((source_ - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    if ((a + t * ab - source_).norm() > eps_) continue;
    if ((a - source_).norm() <= eps_) {
      outgoing = static_cast<int>(e);
    } else if ((b - source_).norm() <= eps_) {
      incoming = static_cast<int>(e);
    } else {
      through = static_cast<int>(e);
    }
  }
  auto inside = [&](const Eigen::Vector2d& d) {
    if (through >= 0) return Cross(edges_[through].second - edges_[through].first, d) > 0;
    if (incoming < 0 || outgoing < 0) return true;
    const Eigen::Vector2d in = edges_[incoming].second - edges_[incoming].first;
    const Eigen::Vector2d out = edges_[outgoing].second - edges_[outgoing].first;
    const bool left_in = Cross(in, d) > 0, left_out = Cross(out, d) > 0;
    return Cross(in, out) > 0 ? left_in && left_out : left_in || left_out;
  };
  // Sweep the intervals in order, keeping the edges whose extent covers the current one.
  std::sort(extents.begin(), extents.end(), [](const Extent& x, const Extent& y) { return x.lo < y.lo; });
  std::vector<Extent> active;
  size_t next = 0;
  nearest_.assign(angles_.size() - 1, -1);
  for (size_t k = 0; k + 1 < angles_.size(); ++k) {
    const double mid = 0.5 * (angles_[k] + angles_[k + 1]);
    while (next < extents.size() && extents[next].lo <= mid) active.push_back(extents[next++]);
    active.erase(std::remove_if(active.begin(), active.end(), [&](const Extent& x) { return x.hi < mid; }),
                 active.end());
    const Eigen::Vector2d d = Direction(mid);
    if (!inside(d)) {
      nearest_[k] = kBlocked;
      continue;
    }
    double best = kInf;
    for (const Extent& x : active) {
      const double t = Reach(x.edge, d);
      if (t < best) best = t, nearest_[k] = x.edge;
    }
  }
}

bool VisibilityPolygon::Sees(const Eigen::Vector2d& q) const {
  const Eigen::Vector2d d = q - source_;
  const double r = d.norm();
  if (r <= eps_) return true;
  if (nearest_.empty()) return true;
  const Eigen::Vector2d u = d / r;
  const double angle = AngleOf(d);
  const int intervals = static_cast<int>(nearest_.size());
  const int k =
      std::clamp(static_cast<int>(std::upper_bound(angles_.begin(), angles_.end(), angle) - angles_.begin()) - 1, 0,
                 intervals - 1);
  if (r <= Reach(nearest_[k], u) + eps_) return true;
  // On a ray through a vertex: the neighbouring interval may see past it (a grazed corner). The
  // pseudo-angle moves at most as fast as the angle.
  const double tolerance = kAngleTolerance + eps_ / r;
  if (angle - angles_[k] <= tolerance) {
    const int j = k > 0 ? k - 1 : intervals - 1;
    if (r <= Reach(nearest_[j], u) + eps_) return true;
  }
  if (angles_[k + 1] - angle <= tolerance) {
    const int j = k + 1 < intervals ? k + 1 : 0;
    if (r <= Reach(nearest_[j], u) + eps_) return true;
  }
  return false;
}

}  // namespace covplan
