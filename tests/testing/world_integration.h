// Independent checks of the engine's workloads, written without any of it: the world polygon of
// a sector between two reported bar polylines (closed along the fence and the obstacle), and the
// integral of a density over a polygon on a fine grid (each grid cell clipped exactly, the 7-point
// rule on the pieces).
//
//   std::vector<Eigen::Vector2d> piece = SectorPolygon(region, bars[i], bars[i + 1]);
//   double workload = IntegrateOverPolygon(density, piece, 0.25);
#ifndef COVPLAN_TESTS_TESTING_WORLD_INTEGRATION_H_
#define COVPLAN_TESTS_TESTING_WORLD_INTEGRATION_H_

#include <vector>

#include <Eigen/Core>

#include "covplan/density/density.h"
#include "covplan/geometry/region.h"

namespace covplan::testing {

// bar_a, bar_b  world polylines from the obstacle to the fence, bar_b counter-clockwise of bar_a
// in the annulus. The piece between them: along bar_a, the fence forwards, bar_b backwards, the
// obstacle's ring forwards (its stored, clockwise, order).
std::vector<Eigen::Vector2d> SectorPolygon(const Region& region, const Eigen::MatrixX2d& bar_a,
                                           const Eigen::MatrixX2d& bar_b);

// Integral of the density over the polygon (any simple polygon, counter-clockwise), on grid cells
// of side `cell` metres.
double IntegrateOverPolygon(const Density& density, const std::vector<Eigen::Vector2d>& polygon, double cell);

}  // namespace covplan::testing

#endif  // COVPLAN_TESTS_TESTING_WORLD_INTEGRATION_H_
