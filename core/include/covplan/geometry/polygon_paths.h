// Exact shortest paths inside a polygonal region with its obstacles: the real geodesic distance a
// robot travels, around every obstacle and around re-entrant corners of the outer boundary. Shortest paths
// bend only at reflex corners of the domain, and only round them, so the distance is a search of
// the reduced visibility graph over those corners (the lines tangent at both ends; all pairs
// precomputed once, a Dijkstra from each corner), and a distance field from one source is a table over
// the corners with the source's visibility polygon. Each corner's visibility polygon is kept too,
// so a point's visible corners cost O(corners log edges).
//
//   PolygonPaths paths(region);
//   PolygonPaths::Field field = paths.FieldFrom(robot);
//   double metres = field.To(target);
#ifndef COVPLAN_GEOMETRY_POLYGON_PATHS_H_
#define COVPLAN_GEOMETRY_POLYGON_PATHS_H_

#include <utility>
#include <vector>

#include <Eigen/Core>

#include "covplan/geometry/region.h"
#include "covplan/geometry/visibility.h"

namespace covplan {

class PolygonPaths {
 public:
  // The closed domain outer minus every open obstacle (HoleRings: the virtual one too, which the
  // map's mesh leaves out). Tolerance for "on the boundary": 1e-9 of the
  // bounding diagonal.
  explicit PolygonPaths(const Region& region);

  // Whether p lies in the closed domain.
  bool Contains(const Eigen::Vector2d& p) const;
  // The nearest point of the closed domain (p itself when inside).
  Eigen::Vector2d Project(const Eigen::Vector2d& p) const;
  // Whether the segment ab lies in the closed domain (it may run along the boundary and through
  // corners). a and b must be in the domain.
  bool Visible(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const;
  // How far one may go from p (in the domain) along the unit vector `direction` and stay in the
  // domain, metres, at most `limit`: up to the first boundary the ray meets (conservative where it
  // only grazes a corner), 0 when it leaves at once (p on the boundary, facing out).
  double FreeDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& direction, double limit) const;

  // Corners (reflex vertices of the domain) visible from q with their distances: a query point's
  // share of the work, which callers may cache when q is reused with many sources.
  struct Sight {
    int corner;
    double distance;
  };
  std::vector<Sight> VisibleCorners(const Eigen::Vector2d& q) const;

  // A target's share of the work, computed once and reusable with every source: its projection
  // onto the domain, the projection distance, and the corners it sees.
  struct Query {
    Eigen::Vector2d point = Eigen::Vector2d::Zero();
    double offset = 0;
    std::vector<Sight> sights;
  };
  Query MakeQuery(const Eigen::Vector2d& q) const;

  // Shortest-path distances from one source. A point outside the domain is first projected onto
  // it and the projection distance added (a robot must come back in first).
  class Field {
   public:
    double To(const Eigen::Vector2d& q) const;
    double To(const Query& q) const;
    // The shortest route to q as its last straight leg: distance = offset + before + |q - from|,
    // `from` the source (before 0) when q is in sight, else the last corner passed.
    struct Route {
      double offset = 0;  // projection distances of source and target
      double before = 0;  // length of the route up to `from`
      Eigen::Vector2d from = Eigen::Vector2d::Zero();
      int corner = -1;  // index in corners() of `from`, -1 when it is the source
      // The first point after the source: q when in sight, else the first corner passed. The
      // distance's gradient with respect to the source is the unit vector from it to the source.
      Eigen::Vector2d first = Eigen::Vector2d::Zero();
    };
    Route RouteTo(const Query& q) const;
    // The same for the point `point` with the corners `sights` sees (another point's, nearby;
    // `own` when they are point's own, whose distances the sights hold).
    Route RouteTo(const Eigen::Vector2d& point, double offset, const std::vector<Sight>& sights, bool own) const;
    // The shortest path to q (projected onto the domain) after the source: the corners it bends
    // at, then q. Empty when q cannot be reached.
    std::vector<Eigen::Vector2d> PathTo(const Eigen::Vector2d& q) const;
    const Eigen::Vector2d& source() const { return source_; }

   private:
    friend class PolygonPaths;
    const PolygonPaths* paths_ = nullptr;
    Eigen::Vector2d source_ = Eigen::Vector2d::Zero();
    VisibilityPolygon seen_;
    double offset_ = 0;               // projection distance of an outside source
    std::vector<double> via_corner_;  // shortest source -> corner c
    std::vector<int> first_;          // the corner the source sees that starts that route
  };
  Field FieldFrom(const Eigen::Vector2d& source) const;

  double Distance(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const;

  const std::vector<Eigen::Vector2d>& corners() const { return corners_; }

 private:
  struct Edge {
    Eigen::Vector2d a, b;
  };
  std::vector<Edge> edges_;
  Ring outer_;
  std::vector<Ring> holes_;                // HoleRings: the centre obstacle, then the others
  std::vector<Eigen::Vector2d> vertices_;  // all ring vertices
  std::vector<Eigen::Vector2d> corners_;
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> corner_sides_;  // each corner's ring neighbours
  std::vector<VisibilityPolygon> corner_seen_;
  std::vector<VisibilityPolygon::Segment> segments_;
  Eigen::MatrixXd corner_distance_;  // all pairs, through the reduced visibility graph
  Eigen::MatrixXi corner_next_;      // (i, j): the corner after i on the shortest path to j
  double eps_ = 0;
};

}  // namespace covplan

#endif  // COVPLAN_GEOMETRY_POLYGON_PATHS_H_
