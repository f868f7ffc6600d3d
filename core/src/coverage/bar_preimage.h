// Internal to covplan::coverage: world preimages of rays and segments of Xi. tau^-1 is affine on
// each triangle of the conformal chart, so the preimage of a ray (or a segment) is the polyline
// through its crossings with the chart's edges, exact for the piecewise-linear map; a ray is walked
// face to face from the inner circle, so it visits only the faces it crosses. A ray that meets a
// slit (a further obstacle) ends a piece there and goes on from the slit's other side, so a bar is
// one world polyline per piece between boundaries. A ray that meets a narrow part's mouth continues into the part along
// the level line of its sweep coordinate (NarrowPart), walked face to face.
//
//   BarPreimage preimage(map);
//   std::vector<Eigen::MatrixX2d> bar = preimage.Ray(angle);  // obstacle to fence, world metres
//   std::vector<BarPreimage::Crossing> via = preimage.Crossings(a, b);  // the segment's inner points
#ifndef COVPLAN_COVERAGE_BAR_PREIMAGE_H_
#define COVPLAN_COVERAGE_BAR_PREIMAGE_H_

#include <utility>
#include <vector>

#include <Eigen/Core>

#include "covplan/conformal/annulus_map.h"

namespace covplan {

class BarPreimage {
 public:
  explicit BarPreimage(const AnnulusMap& map);

  // World polylines of the ray at annulus angle `angle`, from the centre obstacle to the fence:
  // one piece, or one more per slit the ray meets (a piece ends on the obstacle's near side, the
  // next starts on its far side). Each piece has at least two points.
  std::vector<Eigen::MatrixX2d> Ray(double angle) const;
  // World points where the annulus segment from a to b (both in Xi, a short step) crosses the
  // chart's edges, in order from a to b; the preimages of a and b themselves are not included.
  // Where it crosses a slit it meets the slit's near side, then its far side: two points on the
  // obstacle's boundary, the second marked `around` (the site's path between them goes round the
  // obstacle, not through it).
  struct Crossing {
    Eigen::Vector2d world;
    bool around = false;
  };
  std::vector<Crossing> Crossings(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const;
  // World points of the chart's vertices on the inner circle at angles strictly between `from`
  // and `to` (unwrapped, either order), in order from `from`: the obstacle's boundary that an arc
  // of the inner circle runs along.
  std::vector<Eigen::Vector2d> InnerArc(double from, double to) const;

 private:
  struct Part {
    int ring = 2;
    double start = 0, span = 0;  // angle_start, angle_end - angle_start
    struct MouthEdge {
      int face, edge;  // the part's face on it and which of its edges it is
    };
    std::vector<MouthEdge> mouth;  // its edges shared with the chart
  };
  // The level line s = level of part k, from its mouth to its far boundary, world points.
  std::vector<Eigen::Vector2d> LevelLine(int k, double level) const;
  struct BoundaryEdge {
    int face, edge;  // the chart's face on it and which of its edges it is
    int side;        // on a slit: -1 the face is inside the slit's circle, +1 outside
  };
  int SlitSide(int face, int edge) const;

  Eigen::MatrixX2d world_;  // #V world positions
  Eigen::MatrixX2d image_;  // #V annulus images
  Eigen::MatrixX3i faces_;
  Eigen::MatrixX3i neighbours_;
  Eigen::VectorXd sweep_;
  std::vector<int> face_part_;
  int main_faces_ = 0;
  std::vector<int> labels_;                            // #V BoundaryLabel
  std::vector<std::pair<int, int>> edges_;             // the chart's unique edges
  std::vector<std::pair<int, int>> edge_slit_;         // per edge: (slit, side) on a slit, else (-1, 0)
  std::vector<BoundaryEdge> inner_edges_;              // where rays start
  std::vector<std::vector<BoundaryEdge>> slit_edges_;  // per slit, both sides
  std::vector<Part> parts_;
  std::vector<std::pair<double, int>> inner_;  // the inner circle's vertices by angle in [0, 2 pi)
  // The chart's edges on a uniform grid over [-1, 1]^2 in Xi (a cell per edge's bounding box
  // cell), for short segments: CSR by cell.
  double grid_cell_ = 1;
  int grid_n_ = 1;
  std::vector<int> grid_start_, grid_edges_;
};

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_BAR_PREIMAGE_H_
