#include "covplan/geometry/free_space.h"

#include <algorithm>
#include <cmath>
#include <limits>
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

Eigen::Vector2d ClosestOnSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return a + t * ab;
}

// Where the obstacle comes closest to the fence: the two nearest points, one on each ring (the
// nearest pair of two segments has a vertex of one of them in it).
struct Approach {
  double distance = std::numeric_limits<double>::infinity();
  Eigen::Vector2d on_hole = Eigen::Vector2d::Zero(), on_outer = Eigen::Vector2d::Zero();
};
Approach ClosestApproach(const Ring& hole, const Ring& outer) {
  Approach best;
  auto consider = [&](const Eigen::Vector2d& h, const Eigen::Vector2d& o) {
    const double d = (h - o).norm();
    if (d < best.distance) best = {d, h, o};
  };
  const Eigen::Index nh = hole.rows(), no = outer.rows();
  for (Eigen::Index i = 0; i < nh; ++i) {
    const Eigen::Vector2d h = hole.row(i).transpose();
    for (Eigen::Index j = 0; j < no; ++j) {
      const Eigen::Vector2d a = outer.row(j).transpose(), b = outer.row((j + 1) % no).transpose();
      consider(h, ClosestOnSegment(h, a, b));
    }
  }
  for (Eigen::Index j = 0; j < no; ++j) {
    const Eigen::Vector2d o = outer.row(j).transpose();
    for (Eigen::Index i = 0; i < nh; ++i) {
      const Eigen::Vector2d a = hole.row(i).transpose(), b = hole.row((i + 1) % nh).transpose();
      consider(ClosestOnSegment(o, a, b), o);
    }
  }
  return best;
}

}  // namespace

absl::StatusOr<Region> FreeSpace(const Region& region, double radius, const char* field) {
  if (!std::isfinite(radius) || radius < 0) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": must be a non-negative number of metres, got ", radius));
  }
  if (radius == 0) return region;
  PolygonWithHoles domain(ToPolygon(region.outer));  // counter-clockwise, as MakeRegion orients it
  // A virtual obstacle is nothing a robot can touch: the free space gets its own.
  if (!region.virtual_hole) domain.add_hole(ToPolygon(region.hole));  // clockwise
  for (const Ring& hole : region.other_holes) domain.add_hole(ToPolygon(hole));
  // The map snaps its canonical frame to 2^-30 of the region's size (under 1e-9 of its diagonal
  // in the world); the extra 1e-8 of the diagonal keeps a mesh on this free space r clear.
  const double offset = radius + 1e-8 * BoundingDiagonal(region.outer);
  const std::vector<boost::shared_ptr<PolygonWithHoles>> pieces =
      CGAL::create_interior_skeleton_and_offset_polygons_with_holes_2(offset, domain);
  const std::string what = absl::StrCat(field, ": a robot of radius ", radius, " m ");
  if (pieces.empty()) return absl::InvalidArgumentError(what + "does not fit anywhere in the region");
  if (pieces.size() > 1) {
    // Name the passage that closes: for one obstacle, where it comes closest to the fence.
    std::string where;
    if (region.other_holes.empty() && !region.virtual_hole) {
      const Approach a = ClosestApproach(region.hole, region.outer);
      const Eigen::Vector2d at = 0.5 * (a.on_hole + a.on_outer);
      where =
          absl::StrCat(" (the obstacle and the fence come ", a.distance, " m close near (", at.x(), ", ", at.y(), "))");
    }
    std::string parts;
    for (const auto& piece : pieces) {
      const std::vector<Eigen::Vector2d> p = ToPoints(piece->outer_boundary());
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (const Eigen::Vector2d& q : p) mean += q / static_cast<double>(p.size());
      absl::StrAppend(&parts, parts.empty() ? "" : ", ", "(", mean.x(), ", ", mean.y(), ")");
    }
    return absl::InvalidArgumentError(absl::StrCat(what, "splits the region into ", pieces.size(),
                                                   " parts: a passage is narrower than ", 2 * radius, " m", where,
                                                   "; the parts lie near ", parts));
  }
  // Obstacles whose grown copies meet are one obstacle of the free space; one that reaches the
  // fence becomes part of it (the fence goes round it).
  const PolygonWithHoles& free = *pieces.front();
  std::vector<std::vector<Eigen::Vector2d>> rings = {ToPoints(free.outer_boundary())};
  for (auto h = free.holes_begin(); h != free.holes_end(); ++h) rings.push_back(ToPoints(*h));
  absl::StatusOr<Region> out = MakeRegion(rings);
  if (!out.ok())
    return absl::InvalidArgumentError(what + "leaves no valid free space: " + std::string(out.status().message()));
  // The centre the request named, found again among the grown obstacles (the one grown from it
  // holds the point), or the pivot kept.
  if (region.centre) {
    if (absl::Status s = ChooseCentre(*out, *region.centre); !s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat(
          what,
          "leaves the named centre no place in its free space (the obstacles grown by the radius): ", s.message()));
    }
  }
  return out;
}

}  // namespace covplan
