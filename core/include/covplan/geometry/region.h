// Planar sites with obstacles: the domain W = Omega \ (O_0 u ... u O_m) that covplan maps onto a
// round annulus (O_0, the centre obstacle, to its inner circle; every further obstacle to a
// circular slit). A Region is only ever built through MakeRegion, which normalises the rings
// (closing point, repeated points, orientation), merges obstacles that overlap each other, makes
// the fence go round an obstacle that crosses it, gives a site without an obstacle a virtual one,
// and rejects every input it cannot map with a message naming the ring (or the place) and the
// problem.
//
//   absl::StatusOr<Region> region = MakeRegion({exterior_points, hole_points, keep_out_points});
#ifndef COVPLAN_GEOMETRY_REGION_H_
#define COVPLAN_GEOMETRY_REGION_H_

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace covplan {

// A closed polygonal ring without its closing point: #P x 2 vertex positions, metres.
using Ring = Eigen::Matrix<double, Eigen::Dynamic, 2>;

struct Region {
  Ring outer;  // exterior ring (the fence), counter-clockwise
  // The centre obstacle, clockwise, strictly inside `outer`: the one holding `centre` when that
  // is given (ChooseCentre), else the largest by area; for a site without an obstacle the virtual
  // one (virtual_hole).
  Ring hole;
  // The further obstacles, clockwise, strictly inside `outer` and apart from each other and from
  // `hole`, in a canonical order (by their lowest vertex), so that the order they were given in
  // does not matter.
  std::vector<Ring> other_holes;
  // `hole` is not in the site: it is a small regular polygon (VirtualObstacle) about `centre`, or
  // by default about the point of the site farthest from its fence, there because the map needs a
  // centre.
  bool virtual_hole = false;
  // The point a request named (metres, the rings' frame): the centre obstacle holds it, or for a
  // site without an obstacle the virtual one is put about it. Kept so that what is derived from
  // the region (its free space for a robot radius, its stored form) keeps the same centre.
  std::optional<Eigen::Vector2d> centre;
};

// At most this many obstacles after merging (the centre one included), and this many rings given.
inline constexpr int kMaxObstacles = 64;
inline constexpr int kMaxObstacleRings = 1024;

// Builds a validated Region from raw rings: rings[0] is the exterior (the fence), every other
// ring an obstacle (an interior ring or a keep-out zone). Accepts either orientation, a repeated
// closing point and repeated consecutive points. Obstacles that overlap, touch or contain each
// other are merged; the part of an obstacle outside the fence is dropped and the fence goes round
// the rest. `names`, when given, names each ring in errors (e.g. "keep-out zone features[2]");
// by default "exterior ring", "interior ring" (one) or "interior ring k". Fails with
// InvalidArgument when a ring has non-finite coordinates, fewer than 3 distinct points, zero area,
// or intersects or touches itself; when an obstacle lies wholly outside the fence; when the
// obstacles cover the site, split it into parts or pinch it to a point (naming where); or when
// more than kMaxObstacles obstacles remain.
absl::StatusOr<Region> MakeRegion(const std::vector<std::vector<Eigen::Vector2d>>& rings,
                                  const std::vector<std::string>& names = {});

// Makes the obstacle that holds `point` (inside it or on its boundary) the centre one, the one the
// map sends to the inner circle, the others staying in canonical order; on a site without an
// obstacle, puts the virtual one about `point` instead. Sets region.centre. InvalidArgument
// (without a field name: the caller prefixes its own) when the point is not finite, lies outside
// the fence, lies in no obstacle of a site that has some (naming the nearest), or, as a pivot, lies
// closer to the fence than kMinPivotClearance of the site's bounding diagonal.
inline constexpr double kMinPivotClearance = 1e-3;
absl::Status ChooseCentre(Region& region, const Eigen::Vector2d& point);

// Number of real obstacles (the virtual one is not).
int ObstacleCount(const Region& region);

// Every obstacle ring: `hole` first, then `other_holes` (the virtual one included).
std::vector<const Ring*> HoleRings(const Region& region);

// The z component of the cross product a x b: positive when b is counter-clockwise of a.
inline double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// Signed area of a ring (positive when counter-clockwise), square metres.
double SignedArea(const Ring& ring);

// Area of the region (exterior minus every obstacle), square metres.
double RegionArea(const Region& region);

// Length of the diagonal of the exterior ring's bounding box, metres.
double BoundingDiagonal(const Ring& ring);

// Whether `p` lies strictly inside `ring` (crossing number; points on the boundary may go either
// way, callers that care test the distance to the boundary).
bool PointInRing(const Ring& ring, const Eigen::Vector2d& p);

// Euclidean distance from `p` to the closest point of the closed polyline `ring`, metres.
double DistanceToRing(const Ring& ring, const Eigen::Vector2d& p);

// Whether `p` lies inside the region: inside `outer` and outside every obstacle (PointInRing).
bool PointInRegion(const Region& region, const Eigen::Vector2d& p);

// The point of `ring`'s interior farthest from it (the pole of inaccessibility), to `precision`
// metres (a quadtree search of at most 20,000 cells and 2e7 edge visits, so a long ring stops
// sooner with a coarser point), and its distance from the ring in *distance.
Eigen::Vector2d FarthestInsidePoint(const Ring& ring, double precision, double* distance = nullptr);

// The virtual obstacle of a site without one: a regular 16-gon, clockwise, of circumradius
// kVirtualObstacleFraction of the fence's bounding diagonal (at most a quarter of the pivot's
// distance from the fence) about `pivot`.
inline constexpr double kVirtualObstacleFraction = 2e-3;
Ring VirtualObstacle(const Ring& outer, const Eigen::Vector2d& pivot);

}  // namespace covplan

#endif  // COVPLAN_GEOMETRY_REGION_H_
