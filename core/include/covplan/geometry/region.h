// Planar regions with one obstacle: the doubly connected domain W = Omega \ O that covplan maps
// onto a round annulus. A Region is only ever built through MakeRegion, which normalises the rings
// (closing point, repeated points, orientation) and rejects every input it cannot map, with a
// message naming the ring and the problem.
//
//   absl::StatusOr<Region> region = MakeRegion({exterior_points, hole_points});
#ifndef COVPLAN_GEOMETRY_REGION_H_
#define COVPLAN_GEOMETRY_REGION_H_

#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"

namespace covplan {

// A closed polygonal ring without its closing point: #P x 2 vertex positions, metres.
using Ring = Eigen::Matrix<double, Eigen::Dynamic, 2>;

struct Region {
  Ring outer;  // exterior ring, counter-clockwise
  Ring hole;   // interior ring (the obstacle), clockwise, strictly inside `outer`
};

// Builds a validated Region from raw rings: rings[0] is the exterior, rings[1] the obstacle.
// Accepts either orientation, a repeated closing point and repeated consecutive points. Fails with
// InvalidArgument when a ring has non-finite coordinates, fewer than 3 distinct points, zero area,
// or intersects or touches itself; when the hole is missing, not strictly inside the exterior or
// touches it; or when more than one hole is given (not supported).
absl::StatusOr<Region> MakeRegion(const std::vector<std::vector<Eigen::Vector2d>>& rings);

// The z component of the cross product a x b: positive when b is counter-clockwise of a.
inline double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// Signed area of a ring (positive when counter-clockwise), square metres.
double SignedArea(const Ring& ring);

// Area of the region (exterior minus hole), square metres.
double RegionArea(const Region& region);

// Length of the diagonal of the exterior ring's bounding box, metres.
double BoundingDiagonal(const Ring& ring);

// Whether `p` lies strictly inside `ring` (crossing number; points on the boundary may go either
// way, callers that care test the distance to the boundary).
bool PointInRing(const Ring& ring, const Eigen::Vector2d& p);

// Euclidean distance from `p` to the closest point of the closed polyline `ring`, metres.
double DistanceToRing(const Ring& ring, const Eigen::Vector2d& p);

}  // namespace covplan

#endif  // COVPLAN_GEOMETRY_REGION_H_
