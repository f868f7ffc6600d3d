// Internal to MakeRegion: the site minus its obstacles by exact Boolean operations (CGAL), for
// rings that overlap, touch or contain each other or cross the fence.
//
//   absl::StatusOr<std::vector<Ring>> clean = SubtractObstacles(rings, names);
#ifndef COVPLAN_GEOMETRY_OBSTACLE_UNION_H_
#define COVPLAN_GEOMETRY_OBSTACLE_UNION_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "covplan/geometry/region.h"

namespace covplan {

// rings  simple rings, either orientation: rings[0] the fence, the others obstacles; names[r]
//        names ring r in errors.
// Returns the fence minus the union of the obstacles as rings (the exterior first, then one ring
// per merged obstacle inside it), rounded to doubles. InvalidArgument when an obstacle does not
// overlap the fence at all, when the obstacles cover the site, or when they split it into parts
// (naming a point of each part).
absl::StatusOr<std::vector<Ring>> SubtractObstacles(const std::vector<Ring>& rings,
                                                    const std::vector<std::string>& names);

}  // namespace covplan

#endif  // COVPLAN_GEOMETRY_OBSTACLE_UNION_H_
