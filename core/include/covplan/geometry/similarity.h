// Similarity transforms of the plane (rotation, uniform scale, translation) and the canonical
// frame of a region. covplan meshes and solves every region in its canonical frame: the first
// exterior vertex at the origin, scaled and rotated so that the exterior vertex farthest from the
// exterior's area centroid lies at unit distance from it along +x, with coordinates snapped to a
// 2^-30 grid (about 1e-9 of the region's size). Translated, rotated and scaled copies of a region therefore produce
// bit-identical meshes, so the modulus is exactly invariant and other results are invariant up to the transform.
//
//   Similarity frame = CanonicalFrame(region);   // world -> canonical
//   Eigen::Vector2d c = frame.Apply(world_point);
#ifndef COVPLAN_GEOMETRY_SIMILARITY_H_
#define COVPLAN_GEOMETRY_SIMILARITY_H_

#include <Eigen/Core>

#include "covplan/geometry/region.h"

namespace covplan {

// x -> scale * R(angle) * (x - origin)
struct Similarity {
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();  // metres
  double cos_angle = 1.0;
  double sin_angle = 0.0;
  double scale = 1.0;  // canonical units per metre

  Eigen::Vector2d Apply(const Eigen::Vector2d& world) const;
  Eigen::Vector2d ApplyInverse(const Eigen::Vector2d& canonical) const;
  // Applies to every row of a #P x 2 matrix.
  Eigen::MatrixX2d ApplyRows(const Eigen::MatrixX2d& world) const;
  Eigen::MatrixX2d ApplyInverseRows(const Eigen::MatrixX2d& canonical) const;
};

// A frame that only translates and scales (no rotation, no snapping): for meshes given as they are.
Similarity NormalizingFrame(const Eigen::MatrixX2d& points);

// The canonical frame of `region` (see the header comment).
Similarity CanonicalFrame(const Region& region);

// `region` expressed in `frame`, with coordinates snapped to the 2^-30 grid, every obstacle ring
// started at its lowest (then leftmost) vertex there.
Region ToCanonical(const Region& region, const Similarity& frame);

}  // namespace covplan

#endif  // COVPLAN_GEOMETRY_SIMILARITY_H_
