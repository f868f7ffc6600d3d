// What one point sees inside a polygonal region: the visibility polygon, star-shaped about the
// point, stored as the nearest boundary edge in each angular interval between boundary vertices.
// Built once per source in O(E^2) (E boundary edges, tens to a few hundred for a site), it answers
// "does the segment from the source to q stay in the region?" for a point q of the region in
// O(log E), where testing the segment against every edge costs O(E).
//
//   VisibilityPolygon seen(edges, source, 1e-9);
//   bool direct = seen.Sees(q);
#ifndef COVPLAN_GEOMETRY_VISIBILITY_H_
#define COVPLAN_GEOMETRY_VISIBILITY_H_

#include <utility>
#include <vector>

#include <Eigen/Core>

namespace covplan {

class VisibilityPolygon {
 public:
  using Segment = std::pair<Eigen::Vector2d, Eigen::Vector2d>;

  VisibilityPolygon() = default;
  // edges   the region's boundary segments, metres
  // source  a point of the closed region (on the boundary too)
  // eps     distances below this count as touching, metres
  VisibilityPolygon(const std::vector<Segment>& edges, const Eigen::Vector2d& source, double eps);

  // Whether q, a point of the closed region, is seen from the source: the segment between them
  // stays in the region (it may touch the boundary).
  bool Sees(const Eigen::Vector2d& q) const;

 private:
  // How far the ray in direction `angle` goes before edge `e` (infinity: never).
  double Reach(int edge, const Eigen::Vector2d& direction) const;
  std::vector<Segment> edges_;
  Eigen::Vector2d source_ = Eigen::Vector2d::Zero();
  double eps_ = 0;
  std::vector<double> angles_;  // sorted critical angles in [-pi, pi]
  // Per interval (angles_[k], angles_[k + 1]): the nearest edge, -1 none, -2 blocked (a source on
  // the boundary looking out of the region).
  std::vector<int> nearest_;
};

}  // namespace covplan

#endif  // COVPLAN_GEOMETRY_VISIBILITY_H_
