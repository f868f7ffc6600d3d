// The free space of a round robot of radius r in a region: where its centre may go without its
// body touching the fence or the obstacle. Computed as the region's straight-skeleton offset
// (CGAL): the fence moved r inwards and the obstacle r outwards, with mitred corners, so every
// point of it is at least r from every boundary edge (at the region's reflex corners the mitre
// keeps a little more distance than r, never less), plus 1e-8 of the region's size so that the
// map's snapping of its canonical frame (2^-30 of the size) cannot bring a mesh vertex closer.
// Planning in it, a robot's setpoints, paths and bars' ends keep their clearance by construction.
//
//   absl::StatusOr<Region> free = FreeSpace(region, 0.35);
#ifndef COVPLAN_GEOMETRY_FREE_SPACE_H_
#define COVPLAN_GEOMETRY_FREE_SPACE_H_

#include "absl/status/statusor.h"
#include "covplan/geometry/region.h"

namespace covplan {

// radius  metres, >= 0; 0 returns the region itself.
// InvalidArgument naming `field` when the radius is negative or not finite, or when the free
// space is not one region around the obstacle (a passage narrower than 2 r closes, or the
// obstacle grown by r reaches the fence).
absl::StatusOr<Region> FreeSpace(const Region& region, double radius, const char* field = "robot_radius");

}  // namespace covplan

#endif  // COVPLAN_GEOMETRY_FREE_SPACE_H_
