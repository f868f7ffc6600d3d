#include "covplan/geometry/region.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <queue>
#include <string>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/box_intersection_d.h>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "geometry/obstacle_union.h"

namespace covplan {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_2;

// Exact sign of the orientation of (a, b, c): +1 left turn, -1 right turn, 0 collinear.
int Orientation(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return static_cast<int>(CGAL::orientation(Point(a.x(), a.y()), Point(b.x(), b.y()), Point(c.x(), c.y())));
}

// Whether collinear point c lies on the closed segment ab.
bool OnSegment(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return std::min(a.x(), b.x()) <= c.x() && c.x() <= std::max(a.x(), b.x()) && std::min(a.y(), b.y()) <= c.y() &&
         c.y() <= std::max(a.y(), b.y());
}

enum class Contact { kNone, kTouch, kCross };

// Where the closed segments pq and rs meet, given that they do.
Eigen::Vector2d ContactPoint(const Eigen::Vector2d& p, const Eigen::Vector2d& q, const Eigen::Vector2d& r,
                             const Eigen::Vector2d& s) {
  if (Orientation(p, q, r) == 0 && OnSegment(p, q, r)) return r;
  if (Orientation(p, q, s) == 0 && OnSegment(p, q, s)) return s;
  if (Orientation(r, s, p) == 0 && OnSegment(r, s, p)) return p;
  if (Orientation(r, s, q) == 0 && OnSegment(r, s, q)) return q;
  const Eigen::Vector2d d1 = q - p, d2 = s - r;
  const double t = Cross(r - p, d2) / Cross(d1, d2);
  return p + t * d1;
}

// How the closed segments pq and rs meet: not at all, touching (an endpoint on the other segment
// or a collinear overlap), or properly crossing.
Contact SegmentContact(const Eigen::Vector2d& p, const Eigen::Vector2d& q, const Eigen::Vector2d& r,
                       const Eigen::Vector2d& s) {
  const int o1 = Orientation(p, q, r), o2 = Orientation(p, q, s);
  const int o3 = Orientation(r, s, p), o4 = Orientation(r, s, q);
  if (o1 * o2 < 0 && o3 * o4 < 0) return Contact::kCross;
  if ((o1 == 0 && OnSegment(p, q, r)) || (o2 == 0 && OnSegment(p, q, s)) || (o3 == 0 && OnSegment(r, s, p)) ||
      (o4 == 0 && OnSegment(r, s, q))) {
    return Contact::kTouch;
  }
  return Contact::kNone;
}

struct Segment {
  Eigen::Vector2d a, b;
  int ring;   // index into the rings: 0 the exterior, then the obstacles
  int index;  // edge index within its ring
  double xmin() const { return std::min(a.x(), b.x()); }
  double xmax() const { return std::max(a.x(), b.x()); }
};

std::vector<Segment> RingSegments(const Ring& ring, int ring_id) {
  std::vector<Segment> segments;
  const int n = static_cast<int>(ring.rows());
  segments.reserve(n);
  for (int i = 0; i < n; ++i) {
    segments.push_back({ring.row(i).transpose(), ring.row((i + 1) % n).transpose(), ring_id, i});
  }
  return segments;
}

std::string At(const Eigen::Vector2d& p) { return absl::StrCat("(", p.x(), ", ", p.y(), ")"); }

// Edges i and i+1 of a ring share a vertex; they only conflict when they fold back on each other.
bool Adjacent(const Segment& s, const Segment& t, int n) {
  if (s.ring != t.ring) return false;
  const int d = std::abs(s.index - t.index);
  return d == 1 || d == n - 1;
}

// Where two different rings first meet (in the x-ordered scan), if they do.
struct RingContact {
  int a = -1, b = -1;  // ring indices, a < b
  Eigen::Vector2d where = Eigen::Vector2d::Zero();
};

// Checks every pair of edges whose bounding boxes meet (CGAL's box intersection, O(n log^2 n +
// k) for k such pairs, so a long zigzag costs about as much as a square): every ring must be
// simple. Of several faults the one the x-ordered scan meets first is reported, so the message
// does not depend on the box algorithm's order. Rings that meet each other are not a fault here:
// `contact` gets the first such meeting (MakeRegion merges them).
absl::Status CheckIntersections(const std::vector<Ring>& rings, const std::vector<std::string>& names,
                                std::optional<RingContact>* contact) {
  std::vector<Segment> segments;
  for (size_t r = 0; r < rings.size(); ++r) {
    const std::vector<Segment> ring = RingSegments(rings[r], static_cast<int>(r));
    segments.insert(segments.end(), ring.begin(), ring.end());
  }
  std::stable_sort(segments.begin(), segments.end(),
                   [](const Segment& s, const Segment& t) { return s.xmin() < t.xmin(); });
  // The fault of the pair (s, t), s before t in x order; OK when they may meet as they do.
  auto check = [&](const Segment& s, const Segment& t, std::optional<RingContact>* met) -> absl::Status {
    const int n = static_cast<int>(rings[s.ring].rows());
    if (Adjacent(s, t, n)) {
      // Sharing one vertex is expected; a fold back (spike) is a self-touch.
      const Eigen::Vector2d& shared = (s.b == t.a) ? s.b : s.a;
      const Eigen::Vector2d& s_other = (shared == s.a) ? s.b : s.a;
      const Eigen::Vector2d& t_other = (shared == t.a) ? t.b : t.a;
      if (Orientation(s_other, shared, t_other) == 0 && (s_other - shared).dot(t_other - shared) > 0) {
        return absl::InvalidArgumentError(absl::StrCat(names[s.ring], " touches itself: edges ",
                                                       std::min(s.index, t.index), " and ", std::max(s.index, t.index),
                                                       " fold back onto each other at ", At(shared)));
      }
      return absl::OkStatus();
    }
    const Contact c = SegmentContact(s.a, s.b, t.a, t.b);
    if (c == Contact::kNone) return absl::OkStatus();
    if (s.ring == t.ring) {
      return absl::InvalidArgumentError(absl::StrCat(
          names[s.ring], (c == Contact::kCross ? " intersects itself" : " touches itself"), ": edges ",
          std::min(s.index, t.index), " and ", std::max(s.index, t.index), " near ", At(0.5 * (s.a + s.b))));
    }
    RingContact rc;
    rc.a = std::min(s.ring, t.ring);
    rc.b = std::max(s.ring, t.ring);
    rc.where = ContactPoint(s.a, s.b, t.a, t.b);
    *met = rc;
    return absl::OkStatus();
  };
  using Box = CGAL::Box_intersection_d::Box_with_info_d<double, 2, size_t>;
  std::vector<Box> boxes;
  boxes.reserve(segments.size());
  for (size_t i = 0; i < segments.size(); ++i) {
    const Segment& s = segments[i];
    boxes.emplace_back(CGAL::Bbox_2(std::min(s.a.x(), s.b.x()), std::min(s.a.y(), s.b.y()), std::max(s.a.x(), s.b.x()),
                                    std::max(s.a.y(), s.b.y())),
                       i);
  }
  std::pair<size_t, size_t> first(segments.size(), segments.size()), first_contact = first;
  absl::Status fault;
  CGAL::box_self_intersection_d(boxes.begin(), boxes.end(), [&](const Box& a, const Box& b) {
    const size_t i = std::min(a.info(), b.info()), j = std::max(a.info(), b.info());
    if (std::make_pair(i, j) >= first) return;
    std::optional<RingContact> met;
    absl::Status s = check(segments[i], segments[j], &met);
    if (!s.ok()) {
      first = {i, j};
      fault = std::move(s);
    } else if (met && std::make_pair(i, j) < first_contact) {
      first_contact = {i, j};
      *contact = met;
    }
  });
  return fault;
}

// Drops the closing point and repeated consecutive points, checks finiteness and size.
absl::StatusOr<Ring> NormalizeRing(const std::vector<Eigen::Vector2d>& points, const std::string& name) {
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      return absl::InvalidArgumentError(absl::StrCat(name, " point ", i, " has a non-finite coordinate"));
    }
  }
  std::vector<Eigen::Vector2d> kept;
  kept.reserve(points.size());
  for (const Eigen::Vector2d& p : points) {
    if (kept.empty() || kept.back() != p) kept.push_back(p);
  }
  while (kept.size() > 1 && kept.front() == kept.back()) kept.pop_back();
  if (kept.size() < 3) {
    return absl::InvalidArgumentError(absl::StrCat(name, " has fewer than 3 distinct points (", kept.size(), ")"));
  }
  Ring ring(kept.size(), 2);
  for (size_t i = 0; i < kept.size(); ++i) ring.row(i) = kept[i].transpose();
  return ring;
}

Ring Reversed(const Ring& ring) { return ring.colwise().reverse(); }

}  // namespace

double SignedArea(const Ring& ring) {
  const int n = static_cast<int>(ring.rows());
  if (n < 3) return 0.0;
  // Shoelace about the first vertex, which keeps the sum accurate far from the origin.
  const Eigen::RowVector2d o = ring.row(0);
  double twice = 0.0;
  for (int i = 1; i + 1 < n; ++i) {
    const Eigen::RowVector2d a = ring.row(i) - o, b = ring.row(i + 1) - o;
    twice += a.x() * b.y() - a.y() * b.x();
  }
  return 0.5 * twice;
}

double RegionArea(const Region& region) {
  double area = std::abs(SignedArea(region.outer)) - std::abs(SignedArea(region.hole));
  for (const Ring& r : region.other_holes) area -= std::abs(SignedArea(r));
  return area;
}

double BoundingDiagonal(const Ring& ring) { return (ring.colwise().maxCoeff() - ring.colwise().minCoeff()).norm(); }

bool PointInRing(const Ring& ring, const Eigen::Vector2d& p) {
  bool inside = false;
  const int n = static_cast<int>(ring.rows());
  for (int i = 0, j = n - 1; i < n; j = i++) {
    const double yi = ring(i, 1), yj = ring(j, 1);
    if ((yi > p.y()) != (yj > p.y())) {
      const double x = ring(j, 0) + (p.y() - yj) * (ring(i, 0) - ring(j, 0)) / (yi - yj);
      if (p.x() < x) inside = !inside;
    }
  }
  return inside;
}

double DistanceToRing(const Ring& ring, const Eigen::Vector2d& p) {
  double best = std::numeric_limits<double>::infinity();
  const int n = static_cast<int>(ring.rows());
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d a = ring.row(i), b = ring.row((i + 1) % n);
    const Eigen::Vector2d ab = b - a;
    const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0);
    best = std::min(best, (a + t * ab - p).norm());
  }
  return best;
}

namespace {

std::vector<std::string> RingNames(size_t n, const std::vector<std::string>& given) {
  std::vector<std::string> names(n);
  for (size_t r = 0; r < n; ++r) {
    if (r < given.size() && !given[r].empty()) {
      names[r] = given[r];
    } else {
      names[r] = r == 0 ? "exterior ring" : n == 2 ? "interior ring" : absl::StrCat("interior ring ", r);
    }
  }
  return names;
}

// The lowest vertex (by y, then x): where a ring is put in the canonical order.
Eigen::Vector2d LowestVertex(const Ring& ring) {
  Eigen::Index best = 0;
  for (Eigen::Index i = 1; i < ring.rows(); ++i) {
    if (ring(i, 1) < ring(best, 1) || (ring(i, 1) == ring(best, 1) && ring(i, 0) < ring(best, 0))) best = i;
  }
  return ring.row(best).transpose();
}

// The further obstacles in canonical order: by their lowest vertex.
void SortObstacles(std::vector<Ring>& holes) {
  std::stable_sort(holes.begin(), holes.end(), [](const Ring& a, const Ring& b) {
    const Eigen::Vector2d la = LowestVertex(a), lb = LowestVertex(b);
    return la.y() != lb.y() ? la.y() < lb.y() : la.x() < lb.x();
  });
}

// Clean rings (simple, apart, every obstacle inside the fence) into a Region: oriented, the
// largest obstacle the centre one, the others in canonical order, a virtual one when none.
absl::StatusOr<Region> Assemble(const std::vector<Ring>& rings) {
  Region region;
  region.outer = SignedArea(rings[0]) > 0 ? rings[0] : Reversed(rings[0]);
  std::vector<Ring> holes;
  for (size_t r = 1; r < rings.size(); ++r) holes.push_back(SignedArea(rings[r]) < 0 ? rings[r] : Reversed(rings[r]));
  if (static_cast<int>(holes.size()) > kMaxObstacles) {
    return absl::InvalidArgumentError(absl::StrCat("the site has ", holes.size(), " obstacles after merging; at most ",
                                                   kMaxObstacles, " are supported"));
  }
  if (holes.empty()) {
    // The pivot needs no more than this (each cell costs a pass over the fence's edges).
    const double precision = 1e-5 * BoundingDiagonal(region.outer);
    region.hole = VirtualObstacle(region.outer, FarthestInsidePoint(region.outer, precision));
    region.virtual_hole = true;
    return region;
  }
  // The largest is the centre; areas within 1e-9 of each other tie (equal racks whose areas
  // differ in rounding only), and ties go to the lowest, then leftmost.
  size_t centre = 0;
  for (size_t i = 1; i < holes.size(); ++i) {
    const double ai = std::abs(SignedArea(holes[i])), ac = std::abs(SignedArea(holes[centre]));
    if (ai > ac * (1 + 1e-9)) {
      centre = i;
    } else if (ai >= ac * (1 - 1e-9)) {
      const Eigen::Vector2d li = LowestVertex(holes[i]), lc = LowestVertex(holes[centre]);
      if (li.y() < lc.y() || (li.y() == lc.y() && li.x() < lc.x())) centre = i;
    }
  }
  region.hole = holes[centre];
  holes.erase(holes.begin() + static_cast<std::ptrdiff_t>(centre));
  region.other_holes = std::move(holes);
  SortObstacles(region.other_holes);
  return region;
}

absl::StatusOr<Region> MakeRegionFrom(std::vector<Ring> rings, const std::vector<std::string>& names, bool merged) {
  std::optional<RingContact> contact;
  if (absl::Status s = CheckIntersections(rings, names, &contact); !s.ok()) {
    if (!merged) return s;
    // The union's boundary touches itself: the obstacles pinch the site there.
    return absl::InvalidArgumentError(absl::StrCat("merging the obstacles pinches the site to a point: ", s.message()));
  }
  // Rings that do not meet: an obstacle is inside the fence, or another obstacle, exactly when
  // any of its vertices is.
  std::vector<char> inside(rings.size(), 1);
  bool nested = false;
  if (!contact) {
    for (size_t r = 1; r < rings.size(); ++r) {
      const Eigen::Vector2d p = rings[r].row(0).transpose();
      if (!PointInRing(rings[0], p)) {
        if (PointInRing(rings[r], rings[0].row(0).transpose())) {
          return absl::InvalidArgumentError(absl::StrCat(names[r], " covers the whole site: nothing is left to cover"));
        }
        return absl::InvalidArgumentError(absl::StrCat(names[r], " lies outside the exterior ring (near ", At(p),
                                                       "): an obstacle or keep-out zone must overlap the site"));
      }
      for (size_t q = 1; q < rings.size() && !nested; ++q) {
        nested = q != r && PointInRing(rings[q], p);
      }
    }
  }
  if (!contact && !nested) return Assemble(rings);
  if (merged) {
    // What the union gave back still meets: only where two boundaries share a single point.
    return absl::InvalidArgumentError(absl::StrCat(
        "the obstacles ", contact && contact->a == 0 ? "and the fence " : "", "pinch the site to a point near ",
        At(contact ? contact->where : Eigen::Vector2d::Zero()), ": move them apart or overlap them"));
  }
  absl::StatusOr<std::vector<Ring>> clean = SubtractObstacles(rings, names);
  if (!clean.ok()) return clean.status();
  // Named before the rings move (the order of a call's arguments is unspecified; found by the
  // geojson fuzz target: tests/fuzz/corpus/geojson/regression-merged-ring-names).
  const std::vector<std::string> clean_names = RingNames(clean->size(), {});
  return MakeRegionFrom(*std::move(clean), clean_names, /*merged=*/true);
}

}  // namespace

absl::StatusOr<Region> MakeRegion(const std::vector<std::vector<Eigen::Vector2d>>& rings,
                                  const std::vector<std::string>& given_names) {
  if (rings.empty()) return absl::InvalidArgumentError("polygon has no exterior ring");
  if (rings.size() > static_cast<size_t>(kMaxObstacleRings) + 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("polygon has ", rings.size() - 1, " obstacle rings; at most ", kMaxObstacleRings, " are read"));
  }
  const std::vector<std::string> names = RingNames(rings.size(), given_names);
  std::vector<Ring> normal;
  for (size_t r = 0; r < rings.size(); ++r) {
    absl::StatusOr<Ring> ring = NormalizeRing(rings[r], names[r]);
    if (!ring.ok()) return ring.status();
    normal.push_back(*std::move(ring));
  }
  const double scale = BoundingDiagonal(normal[0]);
  for (size_t r = 0; r < normal.size(); ++r) {
    if (std::abs(SignedArea(normal[r])) <= 1e-14 * scale * scale) {
      return absl::InvalidArgumentError(absl::StrCat(names[r], " has zero area"));
    }
  }
  return MakeRegionFrom(std::move(normal), names, /*merged=*/false);
}

absl::Status ChooseCentre(Region& region, const Eigen::Vector2d& point) {
  if (!point.allFinite()) return absl::InvalidArgumentError("must be two finite numbers");
  const double diagonal = BoundingDiagonal(region.outer);
  const double clearance = DistanceToRing(region.outer, point);
  if (!PointInRing(region.outer, point) && clearance > 1e-9 * diagonal) {
    return absl::InvalidArgumentError(absl::StrCat(At(point), " lies outside the site"));
  }
  if (region.virtual_hole) {
    if (clearance < kMinPivotClearance * diagonal) {
      return absl::InvalidArgumentError(absl::StrCat(
          "the pivot ", At(point), " lies ", clearance, " m from the fence; on a site without an obstacle it must lie ",
          kMinPivotClearance * diagonal, " m (", kMinPivotClearance, " of the site's size) or more inside it"));
    }
    region.hole = VirtualObstacle(region.outer, point);
    region.centre = point;
    return absl::OkStatus();
  }
  // The obstacle holding the point; one it lies on the boundary of counts (within rounding).
  const std::vector<const Ring*> rings = HoleRings(region);
  size_t holder = rings.size(), nearest = 0;
  double nearest_distance = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < rings.size(); ++k) {
    const double d = DistanceToRing(*rings[k], point);
    if (PointInRing(*rings[k], point) || d <= 1e-9 * diagonal) {
      holder = k;
      break;
    }
    if (d < nearest_distance) nearest_distance = d, nearest = k;
  }
  if (holder == rings.size()) {
    const Ring& near = *rings[nearest];
    return absl::InvalidArgumentError(absl::StrCat(
        At(point),
        " lies in no obstacle: on a site with obstacles it names the one mapped to the inner circle, so it "
        "must lie inside one (the nearest is ",
        nearest_distance, " m away, the obstacle with a vertex at ", At(Eigen::Vector2d(near(0, 0), near(0, 1))), ")"));
  }
  if (holder > 0) {
    const size_t k = holder - 1;
    std::swap(region.hole, region.other_holes[k]);
    SortObstacles(region.other_holes);
  }
  region.centre = point;
  return absl::OkStatus();
}

int ObstacleCount(const Region& region) {
  return static_cast<int>(region.other_holes.size()) + (region.virtual_hole ? 0 : 1);
}

std::vector<const Ring*> HoleRings(const Region& region) {
  std::vector<const Ring*> out = {&region.hole};
  for (const Ring& r : region.other_holes) out.push_back(&r);
  return out;
}

bool PointInRegion(const Region& region, const Eigen::Vector2d& p) {
  if (!PointInRing(region.outer, p) || PointInRing(region.hole, p)) return false;
  for (const Ring& r : region.other_holes) {
    if (PointInRing(r, p)) return false;
  }
  return true;
}

namespace {

// The middle of the widest stretch of the line y = `y` inside the ring (between a pair of its
// crossings with the ring's edges, counted from the left). The line through the middle of the
// bounding box always crosses a ring of positive area.
Eigen::Vector2d MidpointInside(const Ring& ring, double y) {
  std::vector<double> xs;
  const int n = static_cast<int>(ring.rows());
  for (int i = 0, j = n - 1; i < n; j = i++) {
    const double yi = ring(i, 1), yj = ring(j, 1);
    if ((yi > y) != (yj > y)) xs.push_back(ring(j, 0) + (y - yj) * (ring(i, 0) - ring(j, 0)) / (yi - yj));
  }
  std::sort(xs.begin(), xs.end());
  Eigen::Vector2d best(ring(0, 0), ring(0, 1));
  double widest = -1;
  for (size_t k = 0; k + 1 < xs.size(); k += 2) {
    if (xs[k + 1] - xs[k] > widest) widest = xs[k + 1] - xs[k], best = Eigen::Vector2d(0.5 * (xs[k] + xs[k + 1]), y);
  }
  return best;
}

// Signed distance from p to the ring: positive inside.
double SignedDistance(const Ring& ring, const Eigen::Vector2d& p) {
  const double d = DistanceToRing(ring, p);
  return PointInRing(ring, p) ? d : -d;
}

}  // namespace

Eigen::Vector2d FarthestInsidePoint(const Ring& ring, double precision, double* distance) {
  // Square cells over the bounding box, the most promising first (its centre's distance plus its
  // half-diagonal bounds every point of it); a cell that cannot beat the best by `precision` is
  // dropped (Agafonkin's polylabel).
  struct Cell {
    Eigen::Vector2d c;
    double h, d, max;
  };
  auto make = [&](const Eigen::Vector2d& c, double h) {
    const double d = SignedDistance(ring, c);
    return Cell{c, h, d, d + h * std::sqrt(2.0)};
  };
  auto less = [](const Cell& a, const Cell& b) { return a.max < b.max; };
  std::priority_queue<Cell, std::vector<Cell>, decltype(less)> queue(less);
  const Eigen::Vector2d lo = ring.colwise().minCoeff().transpose(), hi = ring.colwise().maxCoeff().transpose();
  // Cells as large as the box's shorter side, but at most 64 along its longer one (a sliver of
  // a ring would otherwise start with as many cells as its aspect ratio).
  const double size =
      std::max(std::min(hi.x() - lo.x(), hi.y() - lo.y()), std::max(hi.x() - lo.x(), hi.y() - lo.y()) / 64);
  double h = size / 2;
  for (double x = lo.x(); x < hi.x(); x += size) {
    for (double y = lo.y(); y < hi.y(); y += size) queue.push(make(Eigen::Vector2d(x + h, y + h), h));
  }
  // Start from a point surely inside: the middle of the widest inside stretch of the horizontal
  // line through the box's middle (it does not depend on where the ring starts, which a stored
  // region's canonical form changes).
  Cell best = make(MidpointInside(ring, 0.5 * (lo.y() + hi.y())), 0);
  // Each cell costs a pass over the ring's edges: at most 2e7 edge visits in all.
  const int max_cells = static_cast<int>(std::clamp(2e7 / static_cast<double>(ring.rows()), 200.0, 20000.0));
  for (int cells = 0; !queue.empty() && cells < max_cells; ++cells) {
    const Cell cell = queue.top();
    queue.pop();
    if (cell.d > best.d) best = cell;
    if (cell.max - best.d <= precision) continue;
    const double k = cell.h / 2;
    for (const Eigen::Vector2d& o :
         {Eigen::Vector2d(-k, -k), Eigen::Vector2d(k, -k), Eigen::Vector2d(-k, k), Eigen::Vector2d(k, k)}) {
      queue.push(make(cell.c + o, k));
    }
  }
  if (distance) *distance = best.d;
  return best.c;
}

Ring VirtualObstacle(const Ring& outer, const Eigen::Vector2d& pivot) {
  const double clearance = DistanceToRing(outer, pivot);
  const double radius = std::min(kVirtualObstacleFraction * BoundingDiagonal(outer), 0.25 * clearance);
  constexpr int kSides = 16;
  Ring ring(kSides, 2);
  for (int i = 0; i < kSides; ++i) {
    const double a = -2 * M_PI * i / kSides;  // clockwise
    ring.row(i) << pivot.x() + radius * std::cos(a), pivot.y() + radius * std::sin(a);
  }
  return ring;
}

}  // namespace covplan
