#include "covplan/geometry/polygon_paths.h"

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "testing/regions.h"

namespace covplan {
namespace {

using testing::MustRegion;

// The L-shaped site: [0, 4] x [0, 4] less its top-right quarter (re-entrant corner at (2, 2)), with
// a small square obstacle near the origin.
Region LShape() {
  return MustRegion({{{0, 0}, {4, 0}, {4, 2}, {2, 2}, {2, 4}, {0, 4}}, {{0.5, 0.5}, {1, 0.5}, {1, 1}, {0.5, 1}}});
}

TEST(PolygonPaths, AroundASquareObstacleTheRouteBendsAtItsCorners) {
  const PolygonPaths paths(testing::SquareFrame(0.5));
  // (-0.75, 0) to (0.75, 0): over the top of the hole, via (-0.5, 0.5) and (0.5, 0.5).
  const double leg = std::hypot(0.25, 0.5);
  EXPECT_NEAR(paths.Distance({-0.75, 0}, {0.75, 0}), 2 * leg + 1, 1e-12);
  // (-0.75, -0.75) to (0.75, 0.75): via one hole corner, (0.5, -0.5) or (-0.5, 0.5).
  EXPECT_NEAR(paths.Distance({-0.75, -0.75}, {0.75, 0.75}), std::hypot(1.25, 0.25) + std::hypot(0.25, 1.25), 1e-12);
  // Points that see each other: the straight segment, along the hole's side included.
  EXPECT_NEAR(paths.Distance({-0.75, 0.9}, {0.75, 0.6}), std::hypot(1.5, 0.3), 1e-12);
  EXPECT_TRUE(paths.Visible({-0.5, 0.5}, {0.5, 0.5}));
  EXPECT_FALSE(paths.Visible({-0.75, 0}, {0.75, 0}));
  EXPECT_EQ(paths.corners().size(), 4u);  // the hole's four corners; the outer square has none
}

TEST(PolygonPaths, AroundAReentrantCornerOfTheOuterBoundary) {
  const PolygonPaths paths(LShape());
  // (3.5, 1.5) to (1.5, 3.5): the segment leaves the L through the missing quarter.
  EXPECT_FALSE(paths.Visible({3.5, 1.5}, {1.5, 3.5}));
  EXPECT_NEAR(paths.Distance({3.5, 1.5}, {1.5, 3.5}), 2 * std::hypot(1.5, 0.5), 1e-12);
  // (3.5, 0.25) to (0.25, 3.5): clears the corner at (2, 2) but the obstacle at [0.5, 1]^2 is
  // off the line x + y = 3.75; the straight segment.
  EXPECT_NEAR(paths.Distance({3.5, 0.25}, {0.25, 3.5}), std::hypot(3.25, 3.25), 1e-12);
  // (0.75, 0.3) to (1.5, 3.9): the obstacle is in the way; one bend at its corner (1, 0.5).
  EXPECT_FALSE(paths.Visible({0.75, 0.3}, {1.5, 3.9}));
  EXPECT_NEAR(paths.Distance({0.75, 0.3}, {1.5, 3.9}), std::hypot(0.25, 0.2) + std::hypot(0.5, 3.4), 1e-12);
  // (3.9, 1) to (1.5, 3.9): one bend at the re-entrant corner.
  EXPECT_NEAR(paths.Distance({3.9, 1}, {1.5, 3.9}), std::hypot(1.9, 1) + std::hypot(0.5, 1.9), 1e-12);
  // (1.75, 0.25) to (0.25, 1.75) grazes the obstacle's corner (1, 1): still the straight segment.
  EXPECT_NEAR(paths.Distance({1.75, 0.25}, {0.25, 1.75}), std::hypot(1.5, 1.5), 1e-12);
}

TEST(PolygonPaths, RouteWithTwoBendsAroundObstacleAndCorner) {
  // A U-shaped site: from the bottom of the left arm to the top of the right arm the route bends
  // at both inner corners of the U.
  const Region u = MustRegion({{{0, 0}, {3, 0}, {3, 3}, {2, 3}, {2, 1}, {1, 1}, {1, 3}, {0, 3}},
                               {{0.2, 0.2}, {0.3, 0.2}, {0.3, 0.3}, {0.2, 0.3}}});
  const PolygonPaths paths(u);
  const double expected =
      std::hypot(0.5, 1.5) + 1.0 + std::hypot(0.5, 1.5);  // (0.5, 2.5) -> (1, 1) -> (2, 1) -> (2.5, 2.5)
  EXPECT_NEAR(paths.Distance({0.5, 2.5}, {2.5, 2.5}), expected, 1e-12);
}

TEST(PolygonPaths, ContainsTheClosedDomainOnly) {
  const PolygonPaths paths(testing::SquareFrame(0.5));
  EXPECT_TRUE(paths.Contains({0.75, 0}));
  EXPECT_TRUE(paths.Contains({0.5, 0}));   // on the obstacle's side
  EXPECT_TRUE(paths.Contains({1, 0.3}));   // on the fence
  EXPECT_FALSE(paths.Contains({0.2, 0}));  // in the obstacle
  EXPECT_FALSE(paths.Contains({1.2, 0}));  // outside
  EXPECT_TRUE(paths.Project({0.2, 0}).isApprox(Eigen::Vector2d(0.5, 0)));
}

TEST(PolygonPaths, FieldFromAnOutsidePointAddsTheWayBackIn) {
  const PolygonPaths paths(testing::SquareFrame(0.5));
  const PolygonPaths::Field field = paths.FieldFrom({0.3, 0});  // in the obstacle: 0.2 to (0.5, 0)
  EXPECT_NEAR(field.To({0.75, 0}), 0.2 + 0.25, 1e-12);
  EXPECT_NEAR(field.To(paths.MakeQuery({0.75, 0})), 0.2 + 0.25, 1e-12);
}

TEST(PolygonPaths, MetricPropertiesOnTheYard) {
  const Region yard = testing::Yard();
  const PolygonPaths paths(yard);
  const Eigen::MatrixX2d p = testing::SamplePoints(yard, 40, 7);
  for (int i = 0; i < p.rows(); ++i) {
    const PolygonPaths::Field from_i = paths.FieldFrom(p.row(i));
    for (int j = 0; j < p.rows(); ++j) {
      const Eigen::Vector2d a = p.row(i), b = p.row(j);
      const double d = from_i.To(b);
      EXPECT_NEAR(d, paths.Distance(b, a), 1e-9 * (1 + d));
      EXPECT_GE(d, (a - b).norm() - 1e-12);
      if (paths.Visible(a, b)) {
        EXPECT_NEAR(d, (a - b).norm(), 1e-12);
      }
      for (int k = 0; k < 5; ++k) {
        const Eigen::Vector2d c = p.row(k);
        EXPECT_LE(d, from_i.To(c) + paths.Distance(c, b) + 1e-9);
      }
    }
  }
}

TEST(PolygonPaths, ScalesWithTheRegion) {
  const Region frame = testing::SquareFrame(0.5);
  const Region big = testing::Transformed(frame, 0.4, 250.0, {1000, -30});
  const PolygonPaths a(frame), b(big);
  auto map = [](const Eigen::Vector2d& x) -> Eigen::Vector2d {
    return Eigen::Vector2d(1000, -30) + 250.0 * Eigen::Vector2d(std::cos(0.4) * x.x() - std::sin(0.4) * x.y(),
                                                                std::sin(0.4) * x.x() + std::cos(0.4) * x.y());
  };
  const Eigen::Vector2d p(-0.75, 0.1), q(0.8, -0.2);
  EXPECT_NEAR(b.Distance(map(p), map(q)), 250.0 * a.Distance(p, q), 1e-9 * 250);
}

// Whether segment ab stays in the site, tested without PolygonPaths: no ring edge crossed
// properly, and points along it inside the fence and outside every obstacle (up to 1e-9 m).
bool SeesDirectly(const Region& site, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  std::vector<const Ring*> rings = {&site.outer};
  for (const Ring* h : HoleRings(site)) rings.push_back(h);
  for (const Ring* r : rings) {
    for (Eigen::Index i = 0; i < r->rows(); ++i) {
      const Eigen::Vector2d p = r->row(i), q = r->row((i + 1) % r->rows());
      const double d1 = Cross(b - a, p - a), d2 = Cross(b - a, q - a), d3 = Cross(q - p, a - p),
                   d4 = Cross(q - p, b - p);
      const double e = 1e-9 * (b - a).norm() * (q - p).norm();
      if (((d1 > e && d2 < -e) || (d1 < -e && d2 > e)) && ((d3 > e && d4 < -e) || (d3 < -e && d4 > e))) return false;
    }
  }
  for (int k = 1; k < 64; ++k) {
    const Eigen::Vector2d m = a + (b - a) * (k / 64.0);
    bool on_boundary = false;
    for (const Ring* r : rings) on_boundary = on_boundary || DistanceToRing(*r, m) <= 1e-9;
    if (!on_boundary && !PointInRegion(site, m)) return false;
  }
  return true;
}

// Among many obstacles (rotated boxes and octagons at random): every distance equals a brute-force
// shortest path over the full visibility graph of every ring vertex, so the reduced graph (tangent
// lines only) loses no route.
TEST(PolygonPaths, AmongManyObstaclesDistancesMatchTheFullVisibilityGraph) {
  std::mt19937 rng(2612);
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<testing::Points> rings = {{{0, 0}, {120, 0}, {120, 80}, {0, 80}}};
  std::vector<Eigen::Vector3d> placed;  // centre and radius
  for (int tries = 0; placed.size() < 12 && tries < 5000; ++tries) {
    const Eigen::Vector2d c(10 + 100 * unit(rng), 10 + 60 * unit(rng));
    const double r = 3 + 5 * unit(rng);
    bool clear = true;
    for (const Eigen::Vector3d& o : placed) clear = clear && (c - o.head<2>()).norm() > r + o.z() + 2;
    if (!clear) continue;
    placed.emplace_back(c.x(), c.y(), r);
    const int n = placed.size() % 2 == 0 ? 4 : 8;
    const double turn = unit(rng) * M_PI;
    testing::Points ring;
    for (int k = 0; k < n; ++k) {
      const double t = turn + 2 * M_PI * k / n;
      ring.emplace_back(c.x() + r * std::cos(t), c.y() + r * std::sin(t));
    }
    rings.push_back(ring);
  }
  const Region site = MustRegion(rings);
  ASSERT_EQ(1 + site.other_holes.size(), 12u);
  const PolygonPaths paths(site);
  const Eigen::MatrixX2d drawn = testing::SamplePoints(site, 48, 7);  // outside the centre obstacle
  std::vector<Eigen::Vector2d> kept;
  for (Eigen::Index i = 0; i < drawn.rows() && kept.size() < 24; ++i) {
    if (PointInRegion(site, drawn.row(i).transpose())) kept.push_back(drawn.row(i).transpose());
  }
  ASSERT_EQ(kept.size(), 24u);
  // Nodes: every ring vertex, then the samples.
  std::vector<Eigen::Vector2d> nodes;
  for (Eigen::Index i = 0; i < site.outer.rows(); ++i) nodes.push_back(site.outer.row(i).transpose());
  for (const Ring* h : HoleRings(site)) {
    for (Eigen::Index i = 0; i < h->rows(); ++i) nodes.push_back(h->row(i).transpose());
  }
  const size_t first_sample = nodes.size();
  nodes.insert(nodes.end(), kept.begin(), kept.end());
  const size_t n = nodes.size();
  Eigen::MatrixXd d = Eigen::MatrixXd::Constant(n, n, std::numeric_limits<double>::infinity());
  for (size_t i = 0; i < n; ++i) {
    d(i, i) = 0;
    for (size_t j = i + 1; j < n; ++j) {
      if (SeesDirectly(site, nodes[i], nodes[j])) d(i, j) = d(j, i) = (nodes[i] - nodes[j]).norm();
    }
  }
  for (size_t m = 0; m < n; ++m)
    for (size_t i = 0; i < n; ++i)
      for (size_t j = 0; j < n; ++j) d(i, j) = std::min(d(i, j), d(i, m) + d(m, j));
  int compared = 0;
  for (size_t i = first_sample; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      ASSERT_TRUE(std::isfinite(d(i, j)));
      EXPECT_NEAR(paths.Distance(nodes[i], nodes[j]), d(i, j), 1e-9 * d(i, j)) << i << " " << j;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 24 * 23 / 2);
}

}  // namespace
}  // namespace covplan
