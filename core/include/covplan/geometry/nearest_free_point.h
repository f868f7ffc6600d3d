// The point of a region nearest to a given point, for positions measured a little outside it:
// a robot's GNSS or odometry report 5 cm beyond the fence or inside the building's wall is
// ordinary noise, and the fleet still needs its setpoints. Points inside are returned unchanged;
// others go to the nearest boundary point, then `inset` metres inward, so that a map's point
// location (which may treat the boundary either way) finds them.
//
//   FreePoint q = NearestFreePoint(region, report, 1e-6);
//   if (q.distance <= tolerance) use(q.point);
#ifndef COVPLAN_GEOMETRY_NEAREST_FREE_POINT_H_
#define COVPLAN_GEOMETRY_NEAREST_FREE_POINT_H_

#include <Eigen/Core>

#include "covplan/geometry/region.h"

namespace covplan {

struct FreePoint {
  Eigen::Vector2d point = Eigen::Vector2d::Zero();  // inside the region, metres
  double distance = 0;  // metres from the input to the region's closure; 0 when it was inside
  bool moved = false;   // the input was outside (beyond the fence or inside the obstacle)
};

// p      metres
// inset  metres inward from the boundary for points that were outside (>= 0, below the
//        region's narrowest width)
FreePoint NearestFreePoint(const Region& region, const Eigen::Vector2d& p, double inset);

}  // namespace covplan

#endif  // COVPLAN_GEOMETRY_NEAREST_FREE_POINT_H_
