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

}  // namespace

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
