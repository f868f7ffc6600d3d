#include "covplan/geometry/similarity.h"

#include <cmath>

namespace covplan {
namespace {

// Snapping grid of the canonical frame (the farthest vertex is at distance 1): 2^-30, about 1e-9
// of the region's size. Coarse enough that rounding noise of a rotated or scaled copy (1e-16)
// almost never crosses a grid line; fine enough to be nanometres on a 10 m region.
constexpr double kSnap = 1.0 / 1073741824.0;

Eigen::Vector2d AreaCentroid(const Ring& ring, const Eigen::Vector2d& origin) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  double twice_area = 0.0;
  const int n = static_cast<int>(ring.rows());
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d a = ring.row(i).transpose() - origin;
    const Eigen::Vector2d b = ring.row((i + 1) % n).transpose() - origin;
    const double cross = a.x() * b.y() - a.y() * b.x();
    twice_area += cross;
    sum += cross * (a + b);
  }
  return sum / (3.0 * twice_area);
}

Ring Snap(const Ring& ring) {
  return ring.unaryExpr([](double v) { return std::round(v / kSnap) * kSnap; });
}

}  // namespace

Eigen::Vector2d Similarity::Apply(const Eigen::Vector2d& world) const {
  const Eigen::Vector2d d = world - origin;
  return scale * Eigen::Vector2d(cos_angle * d.x() - sin_angle * d.y(), sin_angle * d.x() + cos_angle * d.y());
}

Eigen::Vector2d Similarity::ApplyInverse(const Eigen::Vector2d& canonical) const {
  const Eigen::Vector2d d = canonical / scale;
  return origin + Eigen::Vector2d(cos_angle * d.x() + sin_angle * d.y(), -sin_angle * d.x() + cos_angle * d.y());
}

Eigen::MatrixX2d Similarity::ApplyRows(const Eigen::MatrixX2d& world) const {
  Eigen::MatrixX2d out(world.rows(), 2);
  for (Eigen::Index i = 0; i < world.rows(); ++i) out.row(i) = Apply(world.row(i).transpose());
  return out;
}

Eigen::MatrixX2d Similarity::ApplyInverseRows(const Eigen::MatrixX2d& canonical) const {
  Eigen::MatrixX2d out(canonical.rows(), 2);
  for (Eigen::Index i = 0; i < canonical.rows(); ++i) {
    out.row(i) = ApplyInverse(canonical.row(i).transpose());
  }
  return out;
}

Similarity NormalizingFrame(const Eigen::MatrixX2d& points) {
  Similarity frame;
  const Eigen::RowVector2d lo = points.colwise().minCoeff(), hi = points.colwise().maxCoeff();
  frame.origin = (0.5 * (lo + hi)).transpose();
  frame.scale = 1.0 / std::max((hi - lo).norm(), 1e-300);
  return frame;
}

Similarity CanonicalFrame(const Region& region) {
  const Ring& outer = region.outer;
  const Eigen::Vector2d anchor = outer.row(0).transpose();
  // Centroid of the exterior polygon (computed about a vertex, accurate far from the origin).
  const Eigen::Vector2d centroid = anchor + AreaCentroid(outer, anchor);
  // The farthest exterior vertex fixes the rotation; near-ties go to the first in ring order,
  // which a rotated or scaled copy of the ring keeps.
  double far = 0.0;
  for (Eigen::Index i = 0; i < outer.rows(); ++i) {
    far = std::max(far, (outer.row(i).transpose() - centroid).norm());
  }
  Eigen::Index pick = 0;
  for (Eigen::Index i = 0; i < outer.rows(); ++i) {
    if ((outer.row(i).transpose() - centroid).norm() >= far * (1.0 - 1e-9)) {
      pick = i;
      break;
    }
  }
  const Eigen::Vector2d dir = (outer.row(pick).transpose() - centroid).normalized();
  Similarity frame;
  // The origin is an input vertex, not the computed centroid: differences to it are exact for
  // translated copies (even at UTM-sized offsets), so translation invariance is bit-exact.
  frame.origin = anchor;
  frame.cos_angle = dir.x();
  frame.sin_angle = -dir.y();
  // Unit distance to the farthest vertex: rotation invariant, unlike the bounding box.
  frame.scale = 1.0 / far;
  return frame;
}

namespace {

// The ring started at its lowest (then leftmost) vertex in the canonical frame, so that the vertex
// a user began an obstacle with changes neither its mesh nor its map (the fence keeps its start:
// the frame is anchored there).
Ring StartAtLowest(const Ring& ring) {
  Eigen::Index best = 0;
  for (Eigen::Index i = 1; i < ring.rows(); ++i) {
    if (ring(i, 1) < ring(best, 1) || (ring(i, 1) == ring(best, 1) && ring(i, 0) < ring(best, 0))) best = i;
  }
  Ring out(ring.rows(), 2);
  for (Eigen::Index i = 0; i < ring.rows(); ++i) out.row(i) = ring.row((best + i) % ring.rows());
  return out;
}

}  // namespace

Region ToCanonical(const Region& region, const Similarity& frame) {
  Region out;
  out.outer = Snap(frame.ApplyRows(Eigen::MatrixX2d(region.outer)));
  out.hole = StartAtLowest(Snap(frame.ApplyRows(Eigen::MatrixX2d(region.hole))));
  for (const Ring& r : region.other_holes)
    out.other_holes.push_back(StartAtLowest(Snap(frame.ApplyRows(Eigen::MatrixX2d(r)))));
  out.virtual_hole = region.virtual_hole;
  if (region.centre) out.centre = frame.Apply(*region.centre);
  return out;
}

}  // namespace covplan
