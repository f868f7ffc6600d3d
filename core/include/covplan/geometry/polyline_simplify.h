// Douglas-Peucker simplification of a polyline: the fewest of its vertices that keep every dropped
// vertex within a tolerance of the simplified line. Live sessions send bar preimages this way
// (a bar crosses every mesh edge once, so its raw polyline has thousands of vertices).
//
//   Eigen::MatrixX2d sent = SimplifyPolyline(bar, 0.05);
#ifndef COVPLAN_GEOMETRY_POLYLINE_SIMPLIFY_H_
#define COVPLAN_GEOMETRY_POLYLINE_SIMPLIFY_H_

#include <Eigen/Core>

namespace covplan {

// line       #P x 2 vertex positions, metres (an open polyline)
// tolerance  metres; every dropped vertex is at most this far from the segment that replaces it
// Returns the kept vertices in order; the first and the last are always kept.
Eigen::MatrixX2d SimplifyPolyline(const Eigen::MatrixX2d& line, double tolerance);

}  // namespace covplan

#endif  // COVPLAN_GEOMETRY_POLYLINE_SIMPLIFY_H_
