// Independent checks of the engine's workloads, written without any of it: the world polygon of
// a sector between two reported bar polylines (closed along the fence and the obstacle), and the
// integral of a density over a polygon on a fine grid (each grid cell clipped exactly, the 7-point
// rule on the pieces); for sites with several obstacles, every face the bars' pieces cut.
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

// A face of the site cut by every reported bar piece: its outline (counter-clockwise: along bar
// pieces and forwards along the rings between their ends) and the obstacles wholly inside it, with
// the sector it lies in (k: between bar k and bar k + 1), read off the bar pieces that bound it.
struct SectorFace {
  int sector = 0;
  std::vector<Eigen::Vector2d> outline;
  std::vector<std::vector<Eigen::Vector2d>> holes;  // counter-clockwise
};

// bars  per bar in sector order, its pieces (each from a ring to a ring; the first from the centre
// obstacle, the last to the fence). Traces every face of the site the pieces cut: a piece's left
// is sector k going out, sector k - 1 coming in; a face is closed by going forwards along the ring
// a piece ends on to the next piece end there. Throws std::runtime_error when a piece's end is
// more than `tolerance` metres from every ring, or when a face is bounded by bars of two sectors.
std::vector<SectorFace> SectorFaces(const Region& region, const std::vector<std::vector<Eigen::MatrixX2d>>& bars,
                                    double tolerance);

// Integral of the density over the polygon (any simple polygon, counter-clockwise), on grid cells
// of side `cell` metres.
double IntegrateOverPolygon(const Density& density, const std::vector<Eigen::Vector2d>& polygon, double cell);

}  // namespace covplan::testing

#endif  // COVPLAN_TESTS_TESTING_WORLD_INTEGRATION_H_
