#include "covplan/coverage/length_metric.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "covplan/geometry/polygon_paths.h"
#include "testing/regions.h"

namespace covplan {
namespace {

constexpr double kR0 = 0.5;

Eigen::MatrixX2d AnnulusSamples(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> radius(kR0, 1.0), angle(0, 2 * M_PI);
  Eigen::MatrixX2d out(n, 2);
  for (int i = 0; i < n; ++i) {
    const double r = radius(rng), t = angle(rng);
    out.row(i) << r * std::cos(t), r * std::sin(t);
  }
  return out;
}

TEST(AnnulusDistance, TangentArcTangentBehindTheDisk) {
  // (1, 0) to (-1, 0): tangents sqrt(1 - r0^2), each seeing pi/3 past the disk, and the arc r0 pi/3.
  const double expected = 2 * std::sqrt(1 - kR0 * kR0) + kR0 * (M_PI - 2 * std::acos(kR0));
  EXPECT_NEAR(AnnulusDistance({1, 0}, {-1, 0}, kR0), expected, 1e-15);
  // Points that see each other: the chord.
  EXPECT_NEAR(AnnulusDistance({1, 0}, {0, 1}, kR0), std::sqrt(2.0), 1e-15);
  // Both on the inner circle, a quarter turn apart: the arc.
  EXPECT_NEAR(AnnulusDistance({kR0, 0}, {0, kR0}, kR0), kR0 * M_PI / 2, 1e-15);
}

TEST(AnnulusDistance, AgreesWithShortestPathsAroundAFinePolygon) {
  // The disk as a circumscribed 256-gon inside a square fence: exact polygon shortest paths,
  // within the polygon's excess length (1 / cos(pi / 256) - 1 = 7.5e-5) of the circle's.
  const int n = 256;
  const double circumradius = kR0 / std::cos(M_PI / n);
  testing::Points hole = testing::CirclePoints({0, 0}, circumradius, n);
  const PolygonPaths paths(testing::MustRegion({testing::SquarePoints(2.0), hole}));
  const Eigen::MatrixX2d p = AnnulusSamples(60, 11);
  for (int i = 0; i + 1 < p.rows(); i += 2) {
    const Eigen::Vector2d a = p.row(i), b = p.row(i + 1);
    // Sample points in the thin sliver between the circle and the polygon are pushed out.
    const Eigen::Vector2d a_out = a.norm() < circumradius ? Eigen::Vector2d(a * (circumradius / a.norm())) : a;
    const Eigen::Vector2d b_out = b.norm() < circumradius ? Eigen::Vector2d(b * (circumradius / b.norm())) : b;
    const double exact = AnnulusDistance(a, b, kR0);
    EXPECT_NEAR(paths.Distance(a_out, b_out), exact, 2e-4 * exact + 1e-4) << a.transpose() << " to " << b.transpose();
  }
}

TEST(AnnulusDistance, GradientMatchesFiniteDifferences) {
  const Eigen::MatrixX2d p = AnnulusSamples(200, 3);
  const double h = 1e-6;
  for (int i = 0; i + 1 < p.rows(); i += 2) {
    Eigen::Vector2d a = p.row(i), b = p.row(i + 1);
    if (a.norm() < kR0 + 2 * h) a *= (kR0 + 2 * h) / a.norm();
    Eigen::Vector2d grad;
    AnnulusDistance(a, b, kR0, &grad);
    Eigen::Vector2d numeric;
    for (int k = 0; k < 2; ++k) {
      Eigen::Vector2d e = Eigen::Vector2d::Zero();
      e[k] = h;
      numeric[k] = (AnnulusDistance(a + e, b, kR0) - AnnulusDistance(a - e, b, kR0)) / (2 * h);
    }
    EXPECT_NEAR((grad - numeric).norm(), 0, 1e-6) << a.transpose() << " to " << b.transpose();
    EXPECT_NEAR(grad.norm(), 1, 1e-12);  // a distance function: unit gradient
  }
}

TEST(AnnulusDistance, IsAMetric) {
  const Eigen::MatrixX2d p = AnnulusSamples(30, 5);
  for (int i = 0; i < p.rows(); ++i) {
    for (int j = 0; j < p.rows(); ++j) {
      const Eigen::Vector2d a = p.row(i), b = p.row(j);
      const double d = AnnulusDistance(a, b, kR0);
      EXPECT_NEAR(d, AnnulusDistance(b, a, kR0), 1e-14);
      EXPECT_GE(d, (a - b).norm() - 1e-15);
      for (int k = 0; k < p.rows(); ++k) {
        const Eigen::Vector2d c = p.row(k);
        EXPECT_LE(d, AnnulusDistance(a, c, kR0) + AnnulusDistance(c, b, kR0) + 1e-14);
      }
    }
  }
}

TEST(PolarPoint, HoldsTheTangentAndHiddenAngle) {
  const PolarPoint q = MakePolarPoint({0, -0.8}, kR0);
  EXPECT_NEAR(q.radius, 0.8, 1e-15);
  EXPECT_NEAR(q.angle, 1.5 * M_PI, 1e-15);
  EXPECT_NEAR(q.tangent, std::sqrt(0.64 - 0.25), 1e-15);
  EXPECT_NEAR(q.hidden, std::acos(0.5 / 0.8), 1e-15);
}

}  // namespace
}  // namespace covplan
