#include "testing/world_integration.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace covplan::testing {
namespace {

using Polygon = std::vector<Eigen::Vector2d>;

// The edge of `ring` nearest p and where along it p lies.
std::pair<int, double> OnRing(const Ring& ring, const Eigen::Vector2d& p) {
  int best = 0;
  double best_d = std::numeric_limits<double>::infinity(), best_t = 0;
  const int n = static_cast<int>(ring.rows());
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d a = ring.row(i), b = ring.row((i + 1) % n);
    const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    const double d = (a + t * (b - a) - p).norm();
    if (d < best_d) best_d = d, best = i, best_t = t;
  }
  if (best_d > 1e-6 * (1 + p.norm())) throw std::runtime_error("bar end is not on the ring");
  return {best, best_t};
}

// Ring points strictly after `from` up to `to` (exclusive), going forwards.
void Walk(const Ring& ring, const Eigen::Vector2d& from, const Eigen::Vector2d& to, Polygon& out) {
  const int n = static_cast<int>(ring.rows());
  const auto [ef, tf] = OnRing(ring, from);
  const auto [et, tt] = OnRing(ring, to);
  if (ef == et && tt >= tf) return;  // along one edge, forwards
  for (int k = 1; k <= n; ++k) {
    const int v = (ef + k) % n;
    out.push_back(ring.row(v).transpose());
    if (v == et) return;
  }
}

// Keeps the part of `in` where (p - origin) . normal <= offset.
Polygon ClipHalfPlane(const Polygon& in, const Eigen::Vector2d& normal, double offset) {
  Polygon out;
  const size_t n = in.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = in[i];
    const Eigen::Vector2d& b = in[(i + 1) % n];
    const double ga = a.dot(normal) - offset, gb = b.dot(normal) - offset;
    if (ga <= 0) out.push_back(a);
    if ((ga < 0 && gb > 0) || (ga > 0 && gb < 0)) out.push_back(a + ga / (ga - gb) * (b - a));
  }
  return out;
}

// Signed fans from the first vertex: right for any polygon Sutherland-Hodgman returns.
double Integrate(const Density& density, const Polygon& p) {
  static constexpr double kA1 = 0.059715871789770, kB1 = 0.470142064105115;
  static constexpr double kA2 = 0.797426985353087, kB2 = 0.101286507323456;
  static constexpr double kW1 = 0.132394152788506, kW2 = 0.125939180544827;
  static constexpr std::array<std::array<double, 4>, 7> rule = {{{1.0 / 3, 1.0 / 3, 1.0 / 3, 0.225},
                                                                 {kA1, kB1, kB1, kW1},
                                                                 {kB1, kA1, kB1, kW1},
                                                                 {kB1, kB1, kA1, kW1},
                                                                 {kA2, kB2, kB2, kW2},
                                                                 {kB2, kA2, kB2, kW2},
                                                                 {kB2, kB2, kA2, kW2}}};
  double total = 0;
  for (size_t i = 1; i + 1 < p.size(); ++i) {
    const Eigen::Vector2d a = p[0], b = p[i], c = p[i + 1];
    const double area = 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
    if (area == 0) continue;
    double sum = 0;
    for (const auto& q : rule) sum += q[3] * density.Evaluate(q[0] * a + q[1] * b + q[2] * c);
    total += area * sum;
  }
  return total;
}

// Where p lies on the closed ring: the nearest edge and the parameter along it, and the distance.
struct RingPlace {
  int edge = 0;
  double t = 0, distance = 0;
  double key() const { return edge + t; }
};
RingPlace PlaceOnRing(const Ring& ring, const Eigen::Vector2d& p) {
  RingPlace best;
  best.distance = std::numeric_limits<double>::infinity();
  const int n = static_cast<int>(ring.rows());
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d a = ring.row(i), b = ring.row((i + 1) % n);
    const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    const double d = (a + t * (b - a) - p).norm();
    if (d < best.distance) best = {i, t, d};
  }
  return best;
}

bool InsidePolygon(const Polygon& poly, const Eigen::Vector2d& p) {
  bool inside = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      inside = !inside;
  }
  return inside;
}

}  // namespace

std::vector<SectorFace> SectorFaces(const Region& region, const std::vector<std::vector<Eigen::MatrixX2d>>& bars,
                                    double tolerance) {
  // Rings with the site on their left: the fence counter-clockwise, the obstacles clockwise.
  std::vector<const Ring*> rings = {&region.outer, &region.hole};
  for (const Ring& h : region.other_holes) rings.push_back(&h);
  const int n = static_cast<int>(bars.size());
  // Piece ends: (bar, piece, end 0 = first point / 1 = last point), each on a ring.
  struct End {
    int bar, piece, end, ring;
    RingPlace place;
  };
  std::vector<End> ends;
  std::vector<std::vector<int>> on_ring(rings.size());  // ends on each ring, by place along it
  for (int b = 0; b < n; ++b) {
    for (int k = 0; k < static_cast<int>(bars[b].size()); ++k) {
      const Eigen::MatrixX2d& piece = bars[b][k];
      if (piece.rows() < 2) throw std::runtime_error("a bar piece has fewer than two points");
      for (int e = 0; e < 2; ++e) {
        const Eigen::Vector2d p = piece.row(e == 0 ? 0 : piece.rows() - 1).transpose();
        End best{b, k, e, -1, {}};
        best.place.distance = std::numeric_limits<double>::infinity();
        for (size_t r = 0; r < rings.size(); ++r) {
          const RingPlace place = PlaceOnRing(*rings[r], p);
          if (place.distance < best.place.distance) best.ring = static_cast<int>(r), best.place = place;
        }
        if (best.place.distance > tolerance) {
          throw std::runtime_error("bar " + std::to_string(b) + " piece " + std::to_string(k) +
                                   ": an end is not on the site's boundary");
        }
        on_ring[best.ring].push_back(static_cast<int>(ends.size()));
        ends.push_back(best);
      }
    }
  }
  for (auto& list : on_ring) {
    std::sort(list.begin(), list.end(), [&](int a, int b) { return ends[a].place.key() < ends[b].place.key(); });
  }
  std::vector<int> position(ends.size());  // of each end in its ring's list
  for (auto& list : on_ring) {
    for (size_t i = 0; i < list.size(); ++i) position[list[i]] = static_cast<int>(i);
  }
  // A dart leaves an end into the site along its piece; its face is on its left.
  std::vector<char> used(ends.size(), 0);
  std::vector<SectorFace> faces;
  for (size_t start = 0; start < ends.size(); ++start) {
    if (used[start]) continue;
    SectorFace face;
    face.sector = -1;
    int dart = static_cast<int>(start);
    for (size_t guard = 0; guard <= ends.size(); ++guard) {
      if (used[dart]) break;
      used[dart] = 1;
      const End& from = ends[dart];
      const Eigen::MatrixX2d& piece = bars[from.bar][from.piece];
      const bool out = from.end == 0;  // going out along the bar: its own sector on the left
      const int sector = out ? from.bar : (from.bar + n - 1) % n;
      if (face.sector >= 0 && face.sector != sector) {
        throw std::runtime_error("a face is bounded by the bars of sectors " + std::to_string(face.sector) + " and " +
                                 std::to_string(sector));
      }
      face.sector = sector;
      for (Eigen::Index i = 0; i < piece.rows(); ++i)
        face.outline.push_back(piece.row(out ? i : piece.rows() - 1 - i).transpose());
      // The piece's other end (a piece's two ends are stored side by side), then forwards along
      // its ring to the next end there.
      const int arrive = dart ^ 1;
      const End& at = ends[arrive];
      const std::vector<int>& list = on_ring[at.ring];
      const int next = list[(position[arrive] + 1) % list.size()];
      const Ring& ring = *rings[at.ring];
      const int m = static_cast<int>(ring.rows());
      const RingPlace a = at.place, b = ends[next].place;
      const bool same_edge_ahead = a.edge == b.edge && b.t > a.t && next != arrive;
      if (!same_edge_ahead) {
        for (int k = 1; k <= m; ++k) {
          const int v = (a.edge + k) % m;
          face.outline.push_back(ring.row(v).transpose());
          if (v == b.edge) break;
        }
      }
      dart = next;
    }
    faces.push_back(std::move(face));
  }
  // Obstacles no piece touches lie inside one face each.
  for (size_t r = 1; r < rings.size(); ++r) {
    if (!on_ring[r].empty()) continue;
    const Eigen::Vector2d p = rings[r]->row(0).transpose();
    int owner = -1;
    for (size_t f = 0; f < faces.size(); ++f) {
      if (InsidePolygon(faces[f].outline, p)) {
        if (owner >= 0) throw std::runtime_error("an obstacle lies in two faces");
        owner = static_cast<int>(f);
      }
    }
    if (owner < 0) throw std::runtime_error("an obstacle lies in no face");
    Polygon hole;
    for (Eigen::Index i = rings[r]->rows() - 1; i >= 0; --i) hole.push_back(rings[r]->row(i).transpose());
    faces[owner].holes.push_back(std::move(hole));
  }
  return faces;
}

std::vector<Eigen::Vector2d> SectorPolygon(const Region& region, const Eigen::MatrixX2d& bar_a,
                                           const Eigen::MatrixX2d& bar_b) {
  Polygon out;
  for (Eigen::Index i = 0; i < bar_a.rows(); ++i) out.push_back(bar_a.row(i).transpose());
  Walk(region.outer, bar_a.row(bar_a.rows() - 1).transpose(), bar_b.row(bar_b.rows() - 1).transpose(), out);
  for (Eigen::Index i = bar_b.rows() - 1; i >= 0; --i) out.push_back(bar_b.row(i).transpose());
  Walk(region.hole, bar_b.row(0).transpose(), bar_a.row(0).transpose(), out);
  return out;
}

double IntegrateOverPolygon(const Density& density, const std::vector<Eigen::Vector2d>& polygon, double cell) {
  Eigen::Vector2d lo = polygon.front(), hi = polygon.front();
  for (const Eigen::Vector2d& p : polygon) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  double total = 0;
  for (double y = std::floor(lo.y() / cell) * cell; y < hi.y(); y += cell) {
    // The row's strip first, then each cell of it: small polygons to clip.
    const Polygon strip = ClipHalfPlane(ClipHalfPlane(polygon, {0, -1}, -y), {0, 1}, y + cell);
    if (strip.size() < 3) continue;
    double x_lo = strip.front().x(), x_hi = x_lo;
    for (const Eigen::Vector2d& p : strip) x_lo = std::min(x_lo, p.x()), x_hi = std::max(x_hi, p.x());
    for (double x = std::floor(x_lo / cell) * cell; x < x_hi; x += cell) {
      const Polygon piece = ClipHalfPlane(ClipHalfPlane(strip, {-1, 0}, -x), {1, 0}, x + cell);
      if (piece.size() >= 3) total += Integrate(density, piece);
    }
  }
  return total;
}

}  // namespace covplan::testing
