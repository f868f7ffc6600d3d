// SimplifyPolyline: Douglas-Peucker keeps the ends and every vertex needed for the tolerance.
#include "covplan/geometry/polyline_simplify.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace covplan {
namespace {

// Distance from p to the closest point of the polyline, metres.
double DistanceToPolyline(const Eigen::MatrixX2d& line, const Eigen::Vector2d& p) {
  double best = (line.row(0).transpose() - p).norm();
  for (Eigen::Index i = 0; i + 1 < line.rows(); ++i) {
    const Eigen::Vector2d a = line.row(i), b = line.row(i + 1);
    const double t = std::clamp((p - a).dot(b - a) / std::max((b - a).squaredNorm(), 1e-300), 0.0, 1.0);
    best = std::min(best, (a + t * (b - a) - p).norm());
  }
  return best;
}

TEST(SimplifyPolyline, KeepsEveryDroppedVertexWithinTheTolerance) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.02);
  const int n = 2000;
  Eigen::MatrixX2d line(n, 2);
  for (int i = 0; i < n; ++i) {
    const double t = i / (n - 1.0);
    line.row(i) << 50 * t + noise(rng), 10 * std::sin(6 * t) + noise(rng);
  }
  for (double tolerance : {0.01, 0.05, 0.5}) {
    const Eigen::MatrixX2d kept = SimplifyPolyline(line, tolerance);
    EXPECT_LT(kept.rows(), n);
    EXPECT_EQ(kept.row(0), line.row(0));
    EXPECT_EQ(kept.row(kept.rows() - 1), line.row(n - 1));
    double worst = 0;
    for (int i = 0; i < n; ++i) worst = std::max(worst, DistanceToPolyline(kept, line.row(i).transpose()));
    EXPECT_LE(worst, tolerance + 1e-12) << tolerance;
  }
  // A coarser tolerance keeps fewer vertices.
  EXPECT_LT(SimplifyPolyline(line, 0.5).rows(), SimplifyPolyline(line, 0.05).rows());
}

TEST(SimplifyPolyline, KeepsATurnThatDoublesBack) {
  // Out and back along one line: every vertex is on the chord's line, but not on its segment.
  Eigen::MatrixX2d line(3, 2);
  line << 0, 0, 10, 0, 5, 0;
  EXPECT_EQ(SimplifyPolyline(line, 0.1).rows(), 3);
  Eigen::MatrixX2d two(2, 2);
  two << 0, 0, 1, 1;
  EXPECT_EQ(SimplifyPolyline(two, 0.1), two);
}

}  // namespace
}  // namespace covplan
