#include "covplan/geometry/polygon_paths.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <utility>

namespace covplan {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Whether segments pq and ab cross at a point interior to both: each one's ends more than eps
// (a distance) either side of the other's line (touching, or crossing by less, does not count).
bool ProperlyCross(const Eigen::Vector2d& p, const Eigen::Vector2d& q, const Eigen::Vector2d& a,
                   const Eigen::Vector2d& b, double eps) {
  const double d1 = Cross(q - p, a - p), d2 = Cross(q - p, b - p);
  const double d3 = Cross(b - a, p - a), d4 = Cross(b - a, q - a);
  const double s1 = (q - p).norm() * eps, s2 = (b - a).norm() * eps;
  return ((d1 > s1 && d2 < -s1) || (d1 < -s1 && d2 > s1)) && ((d3 > s2 && d4 < -s2) || (d3 < -s2 && d4 > s2));
}

Eigen::Vector2d ClosestOnSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return a + t * ab;
}

}  // namespace

PolygonPaths::PolygonPaths(const Region& region) : outer_(region.outer) {
  eps_ = 1e-9 * BoundingDiagonal(region.outer);
  for (const Ring* hole : HoleRings(region)) holes_.push_back(*hole);
  std::vector<const Ring*> rings = {&outer_};
  for (const Ring& hole : holes_) rings.push_back(&hole);
  for (const Ring* ring : rings) {
    const Eigen::Index n = ring->rows();
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Vector2d prev = ring->row((i + n - 1) % n), v = ring->row(i), next = ring->row((i + 1) % n);
      edges_.push_back({v, next});
      vertices_.push_back(v);
      // Both rings keep the domain on their left (outer CCW, hole CW): a right turn is a reflex
      // corner of the domain, where shortest paths may bend.
      if (Cross(v - prev, next - v) < 0) {
        corners_.push_back(v);
        corner_sides_.push_back({prev, next});
      }
    }
  }
  for (const Edge& e : edges_) segments_.emplace_back(e.a, e.b);
  const int k = static_cast<int>(corners_.size());
  for (const Eigen::Vector2d& c : corners_) corner_seen_.emplace_back(segments_, c, eps_);
  // A shortest path bends at a corner only round it: the line along each of its legs has both of
  // the corner's ring neighbours on one side (it is tangent there). So between two corners only
  // the lines tangent at both ends are needed (the reduced visibility graph): a site of many
  // obstacles has a few tangents per pair of obstacles instead of every pair of corners in sight.
  // A route's legs from a source and to a target are tested in full (VisibleCorners).
  auto tangent = [&](int c, const Eigen::Vector2d& to) {
    const Eigen::Vector2d d = to - corners_[c];
    const double a = Cross(d, corner_sides_[c].first - corners_[c]);
    const double b = Cross(d, corner_sides_[c].second - corners_[c]);
    return !(a > 0 && b < 0) && !(a < 0 && b > 0);
  };
  std::vector<std::vector<std::pair<int, double>>> adjacent(k);
  for (int i = 0; i < k; ++i) {
    for (int j = i + 1; j < k; ++j) {
      if (!tangent(i, corners_[j]) || !tangent(j, corners_[i]) || !corner_seen_[i].Sees(corners_[j])) continue;
      const double d = (corners_[i] - corners_[j]).norm();
      adjacent[i].emplace_back(j, d);
      adjacent[j].emplace_back(i, d);
    }
  }
  // Dijkstra from every corner, with the first hop of each route.
  corner_distance_ = Eigen::MatrixXd::Constant(k, k, kInf);
  corner_next_ = Eigen::MatrixXi::Constant(k, k, -1);
  using Item = std::pair<double, int>;
  std::vector<Item> heap;
  for (int source = 0; source < k; ++source) {
    auto dist = corner_distance_.col(source);  // symmetric: column `source` is row `source`
    auto first = corner_next_.row(source);
    dist[source] = 0;
    first[source] = source;
    heap.assign(1, {0.0, source});
    while (!heap.empty()) {
      std::pop_heap(heap.begin(), heap.end(), std::greater<>());
      const auto [d, c] = heap.back();
      heap.pop_back();
      if (d > dist[c]) continue;
      for (const auto& [next, length] : adjacent[c]) {
        if (d + length < dist[next]) {
          dist[next] = d + length;
          first[next] = c == source ? next : first[c];
          heap.emplace_back(dist[next], next);
          std::push_heap(heap.begin(), heap.end(), std::greater<>());
        }
      }
    }
  }
}

bool PolygonPaths::Contains(const Eigen::Vector2d& p) const {
  const bool in_outer = PointInRing(outer_, p) || DistanceToRing(outer_, p) <= eps_;
  if (!in_outer) return false;
  return std::all_of(holes_.begin(), holes_.end(),
                     [&](const Ring& hole) { return !PointInRing(hole, p) || DistanceToRing(hole, p) <= eps_; });
}

Eigen::Vector2d PolygonPaths::Project(const Eigen::Vector2d& p) const {
  if (Contains(p)) return p;
  Eigen::Vector2d best = p;
  double best_d = kInf;
  for (const Edge& e : edges_) {
    const Eigen::Vector2d c = ClosestOnSegment(p, e.a, e.b);
    const double d = (c - p).squaredNorm();
    if (d < best_d) best_d = d, best = c;
  }
  return best;
}

bool PolygonPaths::Visible(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
  const Eigen::Vector2d ab = b - a;
  const double len = ab.norm();
  if (len <= eps_) return true;
  const double lo_x = std::min(a.x(), b.x()) - eps_, hi_x = std::max(a.x(), b.x()) + eps_;
  const double lo_y = std::min(a.y(), b.y()) - eps_, hi_y = std::max(a.y(), b.y()) + eps_;
  for (const Edge& e : edges_) {
    if (std::max(e.a.x(), e.b.x()) < lo_x || std::min(e.a.x(), e.b.x()) > hi_x || std::max(e.a.y(), e.b.y()) < lo_y ||
        std::min(e.a.y(), e.b.y()) > hi_y) {
      continue;
    }
    // Crossing by less than eps (a point on the boundary, in rounding) is touching.
    if (ProperlyCross(a, b, e.a, e.b, eps_)) return false;
  }
  // No crossing: the segment is inside or outside between the boundary vertices it touches. Split
  // it at those and test the middle of each piece.
  std::vector<double> cuts = {0.0, 1.0};
  for (const Eigen::Vector2d& v : vertices_) {
    const double t = (v - a).dot(ab) / (len * len);
    if (t <= 0 || t >= 1) continue;
    if (std::abs(Cross(ab, v - a)) <= eps_ * len) cuts.push_back(t);
  }
  std::sort(cuts.begin(), cuts.end());
  for (size_t i = 0; i + 1 < cuts.size(); ++i) {
    if (cuts[i + 1] - cuts[i] <= 1e-15) continue;
    if (!Contains(a + 0.5 * (cuts[i] + cuts[i + 1]) * ab)) return false;
  }
  return true;
}

double PolygonPaths::FreeDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& direction, double limit) const {
  if (!(limit > 0) || !p.allFinite() || !direction.allFinite()) return 0;
  // The nearest crossing of the ray with an edge, past p itself (p may lie on one).
  double hit = limit;
  for (const Edge& e : edges_) {
    const Eigen::Vector2d ab = e.b - e.a, ap = e.a - p;
    const double denom = Cross(direction, ab);
    if (std::abs(denom) <= 1e-15 * ab.norm()) continue;  // parallel: along the edge is in the closed domain
    const double t = Cross(ap, ab) / denom, s = Cross(ap, direction) / denom;
    const double slack = eps_ / std::max(ab.norm(), eps_);
    if (s < -slack || s > 1 + slack || t <= eps_) continue;
    hit = std::min(hit, t);
  }
  // Up to the hit the ray crosses no edge: it is inside all the way or leaves at once.
  return Visible(p, p + hit * direction) ? hit : 0.0;
}

std::vector<PolygonPaths::Sight> PolygonPaths::VisibleCorners(const Eigen::Vector2d& q) const {
  std::vector<Sight> out;
  for (size_t c = 0; c < corners_.size(); ++c) {
    if (corner_seen_[c].Sees(q)) out.push_back({static_cast<int>(c), (q - corners_[c]).norm()});
  }
  return out;
}

PolygonPaths::Field PolygonPaths::FieldFrom(const Eigen::Vector2d& source) const {
  Field field;
  field.paths_ = this;
  field.source_ = Project(source);
  field.offset_ = (field.source_ - source).norm();
  field.seen_ = VisibilityPolygon(segments_, field.source_, eps_);
  const std::vector<Sight> sights = VisibleCorners(field.source_);
  const int k = static_cast<int>(corners_.size());
  field.via_corner_.assign(k, kInf);
  field.first_.assign(k, -1);
  for (const Sight& s : sights) {
    for (int c = 0; c < k; ++c) {
      const double d = s.distance + corner_distance_(s.corner, c);
      if (d < field.via_corner_[c]) field.via_corner_[c] = d, field.first_[c] = s.corner;
    }
  }
  return field;
}

PolygonPaths::Query PolygonPaths::MakeQuery(const Eigen::Vector2d& q) const {
  Query out;
  out.point = Project(q);
  out.offset = (out.point - q).norm();
  out.sights = VisibleCorners(out.point);
  return out;
}

double PolygonPaths::Field::To(const Eigen::Vector2d& q) const { return To(paths_->MakeQuery(q)); }

PolygonPaths::Field::Route PolygonPaths::Field::RouteTo(const Query& q) const {
  return RouteTo(q.point, q.offset, q.sights, true);
}

PolygonPaths::Field::Route PolygonPaths::Field::RouteTo(const Eigen::Vector2d& point, double offset,
                                                        const std::vector<Sight>& sights, bool own) const {
  Route route;
  route.offset = offset_ + offset;
  route.from = source_;
  route.first = point;
  if (seen_.Sees(point)) return route;
  double best = kInf;
  for (const Sight& s : sights) {
    const double d = via_corner_[s.corner] + (own ? s.distance : (point - paths_->corners_[s.corner]).norm());
    if (d < best) {
      best = d;
      route.before = via_corner_[s.corner];
      route.corner = s.corner;
    }
  }
  if (!(best < kInf)) {
    route.before = kInf;
    route.corner = -1;
    return route;
  }
  route.from = paths_->corners_[route.corner];
  route.first = paths_->corners_[first_[route.corner]];
  return route;
}

std::vector<Eigen::Vector2d> PolygonPaths::Field::PathTo(const Eigen::Vector2d& q) const {
  const Query query = paths_->MakeQuery(q);
  const Route route = RouteTo(query);
  if (!(route.before < kInf)) return {};
  std::vector<Eigen::Vector2d> out;
  if (route.corner >= 0) {
    // source -> first_ (a corner it sees) -> next hops of the corner graph -> the last corner.
    const int k = static_cast<int>(paths_->corners_.size());
    int c = first_[route.corner];
    out.push_back(paths_->corners_[c]);
    for (int guard = 0; c != route.corner && guard < k; ++guard) {
      c = paths_->corner_next_(c, route.corner);
      if (c < 0) return {};
      out.push_back(paths_->corners_[c]);
    }
  }
  out.push_back(query.point);
  return out;
}

double PolygonPaths::Field::To(const Query& q) const {
  const double extra = offset_ + q.offset;
  if (seen_.Sees(q.point)) return extra + (source_ - q.point).norm();
  double best = kInf;
  for (const Sight& s : q.sights) best = std::min(best, via_corner_[s.corner] + s.distance);
  return extra + best;
}

double PolygonPaths::Distance(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const { return FieldFrom(a).To(b); }

}  // namespace covplan
