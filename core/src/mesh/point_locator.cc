#include "covplan/mesh/point_locator.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace covplan {
namespace {

// Closest point of triangle (a, b, c) to p, as barycentric weights (Ericson's region tests).
Eigen::Vector3d ClosestBarycentric(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                   const Eigen::Vector2d& c) {
  const Eigen::Vector2d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const Eigen::Vector2d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Eigen::Vector2d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return {1 - v - w, v, w};
}

}  // namespace

Eigen::Vector3d Barycentric(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                            const Eigen::Vector2d& c) {
  const Eigen::Vector2d e1 = b - a, e2 = c - a, d = p - a;
  const double det = e1.x() * e2.y() - e1.y() * e2.x();
  const double l1 = (d.x() * e2.y() - d.y() * e2.x()) / det;
  const double l2 = (e1.x() * d.y() - e1.y() * d.x()) / det;
  return {1 - l1 - l2, l1, l2};
}

PointLocator::PointLocator(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F) : V_(V), F_(F) {
  lo_ = V.colwise().minCoeff().transpose();
  const Eigen::Vector2d hi = V.colwise().maxCoeff().transpose();
  const Eigen::Vector2d extent = (hi - lo_).cwiseMax(1e-300);
  const double target_cells = std::max<double>(1.0, static_cast<double>(F.rows()));
  cell_ = std::sqrt(extent.x() * extent.y() / target_cells);
  if (!(cell_ > 0)) cell_ = std::max(extent.x(), extent.y());
  nx_ = std::max(1, static_cast<int>(std::ceil(extent.x() / cell_)));
  ny_ = std::max(1, static_cast<int>(std::ceil(extent.y() / cell_)));
  // Two passes over the faces' cell ranges: count, then fill (CSR).
  std::vector<int> count(static_cast<size_t>(nx_) * ny_ + 1, 0);
  auto range = [&](int f, int& x0, int& x1, int& y0, int& y1) {
    Eigen::Vector2d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const Eigen::Vector2d mn = a.cwiseMin(b).cwiseMin(c) - lo_, mx = a.cwiseMax(b).cwiseMax(c) - lo_;
    x0 = std::clamp(static_cast<int>(mn.x() / cell_), 0, nx_ - 1);
    x1 = std::clamp(static_cast<int>(mx.x() / cell_), 0, nx_ - 1);
    y0 = std::clamp(static_cast<int>(mn.y() / cell_), 0, ny_ - 1);
    y1 = std::clamp(static_cast<int>(mx.y() / cell_), 0, ny_ - 1);
  };
  for (int f = 0; f < F.rows(); ++f) {
    int x0, x1, y0, y1;
    range(f, x0, x1, y0, y1);
    for (int iy = y0; iy <= y1; ++iy)
      for (int ix = x0; ix <= x1; ++ix) ++count[CellIndex(ix, iy) + 1];
  }
  for (size_t i = 1; i < count.size(); ++i) count[i] += count[i - 1];
  cell_start_ = count;
  cell_faces_.resize(count.back());
  for (int f = 0; f < F.rows(); ++f) {
    int x0, x1, y0, y1;
    range(f, x0, x1, y0, y1);
    for (int iy = y0; iy <= y1; ++iy)
      for (int ix = x0; ix <= x1; ++ix) cell_faces_[count[CellIndex(ix, iy)]++] = f;
  }
}

void PointLocator::Candidates(const Eigen::Vector2d& p, double radius, std::vector<int>& out) const {
  out.clear();
  const Eigen::Vector2d q = p - lo_;
  const int x0 = std::clamp(static_cast<int>(std::floor((q.x() - radius) / cell_)), 0, nx_ - 1);
  const int x1 = std::clamp(static_cast<int>(std::floor((q.x() + radius) / cell_)), 0, nx_ - 1);
  const int y0 = std::clamp(static_cast<int>(std::floor((q.y() - radius) / cell_)), 0, ny_ - 1);
  const int y1 = std::clamp(static_cast<int>(std::floor((q.y() + radius) / cell_)), 0, ny_ - 1);
  for (int iy = y0; iy <= y1; ++iy) {
    for (int ix = x0; ix <= x1; ++ix) {
      const int c = CellIndex(ix, iy);
      out.insert(out.end(), cell_faces_.begin() + cell_start_[c], cell_faces_.begin() + cell_start_[c + 1]);
    }
  }
}

std::optional<Location> PointLocator::Locate(const Eigen::Vector2d& p, double tolerance) const {
  if (F_.rows() == 0 || !p.allFinite()) return std::nullopt;
  thread_local std::vector<int> candidates;
  Candidates(p, 0.0, candidates);
  for (int f : candidates) {
    const Eigen::Vector3d l = Barycentric(p, V_.row(F_(f, 0)), V_.row(F_(f, 1)), V_.row(F_(f, 2)));
    if (l.minCoeff() >= 0) return Location{f, l, 0.0};
  }
  // Not strictly inside any face (on the boundary, in a rounding gap, or outside): nearest face.
  Candidates(p, tolerance, candidates);
  Location best;
  best.distance = std::numeric_limits<double>::infinity();
  for (int f : candidates) {
    const Eigen::Vector2d a = V_.row(F_(f, 0)), b = V_.row(F_(f, 1)), c = V_.row(F_(f, 2));
    const Eigen::Vector3d l = ClosestBarycentric(p, a, b, c);
    const double d = (l[0] * a + l[1] * b + l[2] * c - p).norm();
    if (d < best.distance) best = Location{f, l, d};
  }
  if (best.face < 0 || best.distance > tolerance) return std::nullopt;
  return best;
}

std::vector<Location> PointLocator::LocateAll(const Eigen::Vector2d& p, double tolerance) const {
  std::vector<Location> out;
  if (F_.rows() == 0 || !p.allFinite()) return out;
  std::vector<int> candidates;
  Candidates(p, tolerance, candidates);
  for (int f : candidates) {
    const Eigen::Vector2d a = V_.row(F_(f, 0)), b = V_.row(F_(f, 1)), c = V_.row(F_(f, 2));
    const Eigen::Vector3d l = ClosestBarycentric(p, a, b, c);
    const double d = (l[0] * a + l[1] * b + l[2] * c - p).norm();
    if (d <= tolerance) out.push_back(Location{f, l, d});
  }
  return out;
}

}  // namespace covplan
