#include "covplan/geometry/free_space.h"

#include <cmath>
#include <vector>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_2.h>
#include <CGAL/Polygon_with_holes_2.h>
#include <CGAL/create_offset_polygons_from_polygon_with_holes_2.h>

#include "absl/strings/str_cat.h"

namespace covplan {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Polygon = CGAL::Polygon_2<K>;
using PolygonWithHoles = CGAL::Polygon_with_holes_2<K>;

Polygon ToPolygon(const Ring& ring) {
  Polygon p;
  for (Eigen::Index i = 0; i < ring.rows(); ++i) p.push_back(K::Point_2(ring(i, 0), ring(i, 1)));
  return p;
}

std::vector<Eigen::Vector2d> ToPoints(const Polygon& p) {
  std::vector<Eigen::Vector2d> out;
  for (auto v = p.vertices_begin(); v != p.vertices_end(); ++v) out.emplace_back(v->x(), v->y());
  return out;
}

}  // namespace

absl::StatusOr<Region> FreeSpace(const Region& region, double radius, const char* field) {
  if (!std::isfinite(radius) || radius < 0) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": must be a non-negative number of metres, got ", radius));
  }
  if (radius == 0) return region;
  PolygonWithHoles domain(ToPolygon(region.outer));  // counter-clockwise, as MakeRegion orients it
  domain.add_hole(ToPolygon(region.hole));           // clockwise
  // The map snaps its canonical frame to 2^-30 of the region's size (under 1e-9 of its diagonal
  // in the world); the extra 1e-8 of the diagonal keeps a mesh on this free space r clear.
  const double offset = radius + 1e-8 * BoundingDiagonal(region.outer);
  const std::vector<boost::shared_ptr<PolygonWithHoles>> pieces =
      CGAL::create_interior_skeleton_and_offset_polygons_with_holes_2(offset, domain);
  const std::string what = absl::StrCat(field, ": a robot of radius ", radius, " m ");
  if (pieces.empty()) return absl::InvalidArgumentError(what + "does not fit anywhere in the region");
  if (pieces.size() > 1) {
    return absl::InvalidArgumentError(absl::StrCat(what, "splits the region into ", pieces.size(),
                                                   " parts: a passage is narrower than ", 2 * radius, " m"));
  }
  const PolygonWithHoles& free = *pieces.front();
  if (free.number_of_holes() != 1) {
    return absl::InvalidArgumentError(what + "cannot pass between the obstacle and the fence somewhere: " +
                                      "the free space no longer goes around the obstacle");
  }
  absl::StatusOr<Region> out = MakeRegion({ToPoints(free.outer_boundary()), ToPoints(*free.holes_begin())});
  if (!out.ok()) return absl::InvalidArgumentError(what + "leaves no valid free space: " + std::string(out.status().message()));
  return out;
}

}  // namespace covplan
