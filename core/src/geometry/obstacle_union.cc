#include "geometry/obstacle_union.h"

#include <cmath>
#include <iterator>
#include <list>
#include <vector>

#include <CGAL/Boolean_set_operations_2.h>
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Polygon_2.h>
#include <CGAL/Polygon_set_2.h>
#include <CGAL/Polygon_with_holes_2.h>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace covplan {
namespace {

// Exact constructions: the union's new vertices (where two edges cross) must be exact for the
// arrangement to stay consistent; they are rounded once, at the end.
using K = CGAL::Exact_predicates_exact_constructions_kernel;
using Polygon = CGAL::Polygon_2<K>;
using PolygonWithHoles = CGAL::Polygon_with_holes_2<K>;

Polygon CounterClockwise(const Ring& ring) {
  Polygon p;
  for (Eigen::Index i = 0; i < ring.rows(); ++i) p.push_back(K::Point_2(ring(i, 0), ring(i, 1)));
  if (p.is_clockwise_oriented()) p.reverse_orientation();
  return p;
}

Ring ToRing(const Polygon& p) {
  Ring ring(static_cast<Eigen::Index>(p.size()), 2);
  Eigen::Index i = 0;
  for (auto v = p.vertices_begin(); v != p.vertices_end(); ++v, ++i) {
    ring.row(i) << CGAL::to_double(v->x()), CGAL::to_double(v->y());
  }
  return ring;
}

std::string Near(const Polygon& p) {
  // The vertex average of the part's boundary: a point of the part for convex parts, near it for
  // others; the message names the part, it does not need to lie in it.
  double x = 0, y = 0;
  for (auto v = p.vertices_begin(); v != p.vertices_end(); ++v)
    x += CGAL::to_double(v->x()), y += CGAL::to_double(v->y());
  const double n = static_cast<double>(p.size());
  return absl::StrCat("(", x / n, ", ", y / n, ")");
}

}  // namespace

absl::StatusOr<std::vector<Ring>> SubtractObstacles(const std::vector<Ring>& rings,
                                                    const std::vector<std::string>& names) {
  const Polygon fence = CounterClockwise(rings[0]);
  std::vector<Polygon> polygons;
  for (size_t r = 1; r < rings.size(); ++r) {
    Polygon obstacle = CounterClockwise(rings[r]);
    if (!CGAL::do_intersect(fence, obstacle)) {
      return absl::InvalidArgumentError(absl::StrCat(names[r], " lies outside the ", names[0], " (near ",
                                                     rings[r](0, 0), ", ", rings[r](0, 1),
                                                     "): an obstacle or keep-out zone must overlap the site"));
    }
    polygons.push_back(std::move(obstacle));
  }
  // All at once (CGAL merges them divide and conquer), not one by one.
  CGAL::Polygon_set_2<K> obstacles;
  obstacles.join(polygons.begin(), polygons.end());
  CGAL::Polygon_set_2<K> site(fence);
  site.difference(obstacles);
  std::list<PolygonWithHoles> parts;
  site.polygons_with_holes(std::back_inserter(parts));
  if (parts.empty()) return absl::InvalidArgumentError("the obstacles cover the whole site: nothing is left to cover");
  if (parts.size() > 1) {
    std::string where;
    for (const PolygonWithHoles& part : parts) {
      absl::StrAppend(&where, where.empty() ? "" : ", ", "one near ", Near(part.outer_boundary()), " (",
                      std::abs(CGAL::to_double(part.outer_boundary().area())), " m2)");
    }
    return absl::InvalidArgumentError(absl::StrCat("the obstacles split the site into ", parts.size(),
                                                   " parts that no robot can pass between: ", where));
  }
  const PolygonWithHoles& part = parts.front();
  if (part.is_unbounded()) return absl::InternalError("the site minus its obstacles is unbounded");
  std::vector<Ring> out = {ToRing(part.outer_boundary())};
  for (auto h = part.holes_begin(); h != part.holes_end(); ++h) out.push_back(ToRing(*h));
  return out;
}

}  // namespace covplan
