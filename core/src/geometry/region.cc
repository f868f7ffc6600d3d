#include "covplan/geometry/region.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/box_intersection_d.h>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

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
  int ring;   // 0 exterior, 1 hole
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

std::string RingName(int ring) { return ring == 0 ? "exterior ring" : "interior ring"; }

// Edges i and i+1 of a ring share a vertex; they only conflict when they fold back on each other.
bool Adjacent(const Segment& s, const Segment& t, int n) {
  if (s.ring != t.ring) return false;
  const int d = std::abs(s.index - t.index);
  return d == 1 || d == n - 1;
}

// Checks every pair of edges whose bounding boxes meet (CGAL's box intersection, O(n log^2 n +
// k) for k such pairs, so a long zigzag costs about as much as a square): the rings must be
// simple and must not meet each other. Of several faults the one the x-ordered scan meets first
// is reported, so the message does not depend on the box algorithm's order.
absl::Status CheckIntersections(const Ring& outer, const Ring& hole) {
  std::vector<Segment> segments = RingSegments(outer, 0);
  const std::vector<Segment> hole_segments = RingSegments(hole, 1);
  segments.insert(segments.end(), hole_segments.begin(), hole_segments.end());
  std::stable_sort(segments.begin(), segments.end(),
                   [](const Segment& s, const Segment& t) { return s.xmin() < t.xmin(); });
  const int n_outer = static_cast<int>(outer.rows());
  const int n_hole = static_cast<int>(hole.rows());
  // The fault of the pair (s, t), s before t in x order; OK when they may meet as they do.
  auto check = [&](const Segment& s, const Segment& t) -> absl::Status {
    const int n = s.ring == 0 ? n_outer : n_hole;
    if (Adjacent(s, t, n)) {
      // Sharing one vertex is expected; a fold back (spike) is a self-touch.
      const Eigen::Vector2d& shared = (s.b == t.a) ? s.b : s.a;
      const Eigen::Vector2d& s_other = (shared == s.a) ? s.b : s.a;
      const Eigen::Vector2d& t_other = (shared == t.a) ? t.b : t.a;
      if (Orientation(s_other, shared, t_other) == 0 && (s_other - shared).dot(t_other - shared) > 0) {
        return absl::InvalidArgumentError(absl::StrCat(RingName(s.ring), " touches itself: edges ",
                                                       std::min(s.index, t.index), " and ", std::max(s.index, t.index),
                                                       " fold back onto each other"));
      }
      return absl::OkStatus();
    }
    const Contact contact = SegmentContact(s.a, s.b, t.a, t.b);
    if (contact == Contact::kNone) return absl::OkStatus();
    if (s.ring == t.ring) {
      return absl::InvalidArgumentError(
          absl::StrCat(RingName(s.ring), (contact == Contact::kCross ? " intersects itself" : " touches itself"),
                       ": edges ", std::min(s.index, t.index), " and ", std::max(s.index, t.index)));
    }
    const Segment& h = s.ring == 1 ? s : t;
    const Segment& o = s.ring == 1 ? t : s;
    if (contact == Contact::kCross) {
      return absl::InvalidArgumentError(
          absl::StrCat("interior ring is not strictly inside the exterior ring: its edge ", h.index,
                       " crosses exterior edge ", o.index));
    }
    return absl::InvalidArgumentError(
        absl::StrCat("interior ring touches the exterior ring: its edge ", h.index, " meets exterior edge ", o.index));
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
  std::pair<size_t, size_t> first(segments.size(), segments.size());
  absl::Status fault;
  CGAL::box_self_intersection_d(boxes.begin(), boxes.end(), [&](const Box& a, const Box& b) {
    const size_t i = std::min(a.info(), b.info()), j = std::max(a.info(), b.info());
    if (std::make_pair(i, j) >= first) return;
    absl::Status s = check(segments[i], segments[j]);
    if (!s.ok()) {
      first = {i, j};
      fault = std::move(s);
    }
  });
  return fault;
}

// Drops the closing point and repeated consecutive points, checks finiteness and size.
absl::StatusOr<Ring> NormalizeRing(const std::vector<Eigen::Vector2d>& points, int ring_id) {
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      return absl::InvalidArgumentError(absl::StrCat(RingName(ring_id), " point ", i, " has a non-finite coordinate"));
    }
  }
  std::vector<Eigen::Vector2d> kept;
  kept.reserve(points.size());
  for (const Eigen::Vector2d& p : points) {
    if (kept.empty() || kept.back() != p) kept.push_back(p);
  }
  while (kept.size() > 1 && kept.front() == kept.back()) kept.pop_back();
  if (kept.size() < 3) {
    return absl::InvalidArgumentError(
        absl::StrCat(RingName(ring_id), " has fewer than 3 distinct points (", kept.size(), ")"));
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
  return std::abs(SignedArea(region.outer)) - std::abs(SignedArea(region.hole));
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

absl::StatusOr<Region> MakeRegion(const std::vector<std::vector<Eigen::Vector2d>>& rings) {
  if (rings.empty()) return absl::InvalidArgumentError("polygon has no exterior ring");
  if (rings.size() == 1) {
    return absl::InvalidArgumentError(
        "polygon has no hole: covplan maps regions with exactly one obstacle (one interior ring)");
  }
  if (rings.size() > 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("polygon has ", rings.size() - 1,
                     " holes: more than one obstacle is not supported (give exactly one interior ring)"));
  }
  absl::StatusOr<Ring> outer = NormalizeRing(rings[0], 0);
  if (!outer.ok()) return outer.status();
  absl::StatusOr<Ring> hole = NormalizeRing(rings[1], 1);
  if (!hole.ok()) return hole.status();

  const double scale = BoundingDiagonal(*outer);
  for (int ring_id = 0; ring_id < 2; ++ring_id) {
    const Ring& ring = ring_id == 0 ? *outer : *hole;
    if (std::abs(SignedArea(ring)) <= 1e-14 * scale * scale) {
      return absl::InvalidArgumentError(absl::StrCat(RingName(ring_id), " has zero area"));
    }
  }
  if (absl::Status s = CheckIntersections(*outer, *hole); !s.ok()) return s;

  Region region;
  region.outer = SignedArea(*outer) > 0 ? *outer : Reversed(*outer);
  region.hole = SignedArea(*hole) < 0 ? *hole : Reversed(*hole);
  // The rings do not meet, so the hole is inside exactly when any of its vertices is.
  if (!PointInRing(region.outer, region.hole.row(0).transpose())) {
    return absl::InvalidArgumentError("interior ring is not strictly inside the exterior ring: it lies outside");
  }
  return region;
}

}  // namespace covplan
