#include "covplan/geometry/nearest_free_point.h"

#include <algorithm>
#include <limits>

namespace covplan {
namespace {

struct Closest {
  Eigen::Vector2d point;
  Eigen::Vector2d inward;  // unit; the region lies to the left of both rings as MakeRegion orients them
  double distance = std::numeric_limits<double>::infinity();
};

Closest ClosestOnRing(const Ring& ring, const Eigen::Vector2d& p) {
  Closest best;
  const int n = static_cast<int>(ring.rows());
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d a = ring.row(i), b = ring.row((i + 1) % n);
    const Eigen::Vector2d ab = b - a;
    const double len2 = ab.squaredNorm();
    if (len2 <= 0) continue;
    const double t = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
    const Eigen::Vector2d q = a + t * ab;
    const double d = (q - p).norm();
    if (d < best.distance) {
      best.distance = d;
      best.point = q;
      best.inward = Eigen::Vector2d(-ab.y(), ab.x()).normalized();
      if (t == 0.0 || t == 1.0) {
        // At a vertex: step along the bisector of its two edges' normals, so a reflex corner
        // does not send the point out through the neighbouring edge.
        const int v = t == 0.0 ? i : (i + 1) % n;
        const Eigen::Vector2d prev = ring.row(v).transpose() - ring.row((v + n - 1) % n).transpose();
        const Eigen::Vector2d next = ring.row((v + 1) % n).transpose() - ring.row(v).transpose();
        const Eigen::Vector2d bisector =
            Eigen::Vector2d(-prev.y(), prev.x()).normalized() + Eigen::Vector2d(-next.y(), next.x()).normalized();
        if (bisector.norm() > 1e-12) best.inward = bisector.normalized();
      }
    }
  }
  return best;
}

bool Inside(const Region& region, const Eigen::Vector2d& p) {
  return PointInRing(region.outer, p) && !PointInRing(region.hole, p);
}

}  // namespace

FreePoint NearestFreePoint(const Region& region, const Eigen::Vector2d& p, double inset) {
  FreePoint out;
  out.point = p;
  if (Inside(region, p)) return out;
  const Closest outer = ClosestOnRing(region.outer, p);
  const Closest hole = ClosestOnRing(region.hole, p);
  // Outside the fence the fence is nearest, inside the obstacle its wall; the other ring can be
  // nearer only for a point between them, which was inside.
  const Closest& c = PointInRing(region.outer, p) ? hole : outer;
  out.moved = true;
  out.distance = c.distance;
  out.point = c.point;
  for (double step = inset; step > 0; step *= 0.5) {
    const Eigen::Vector2d q = c.point + step * c.inward;
    if (Inside(region, q)) {
      out.point = q;
      break;
    }
  }
  return out;
}

}  // namespace covplan
