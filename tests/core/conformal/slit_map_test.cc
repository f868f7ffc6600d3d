// The map of a region with several obstacles onto an annulus minus circular slits, and of an open
// site about its virtual obstacle.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "covplan/conformal/annulus_map.h"
#include "testing/regions.h"

namespace covplan {
namespace {

using testing::CirclePoints;
using testing::Points;

using testing::BoxPoints;
using testing::ManyObstacleCorpus;
using testing::Warehouse;

// A disk of radius 1 about the origin with a centre disk of radius 0.25 and four equal square
// obstacles of side 0.12 centred at radius 0.6, a quarter turn apart: every slit has the same
// radius by symmetry, the arcs are a quarter turn apart.
Region FourFoldSite(int first) {
  std::vector<Points> rings = {CirclePoints({0, 0}, 1.0, 256), CirclePoints({0, 0}, 0.25, 96)};
  std::vector<Points> squares;
  for (int k = 0; k < 4; ++k) {
    const double a = M_PI / 2 * k + 0.3;
    const Eigen::Vector2d c(0.6 * std::cos(a), 0.6 * std::sin(a));
    Points square;
    for (int i = 0; i < 4; ++i) {
      const double b = a + M_PI / 4 + M_PI / 2 * i;
      square.push_back(c + 0.06 * std::sqrt(2.0) * Eigen::Vector2d(std::cos(b), std::sin(b)));
    }
    squares.push_back(square);
  }
  for (int k = 0; k < 4; ++k) rings.push_back(squares[(first + k) % 4]);
  return testing::MustRegion(rings);
}

AnnulusMap MustSlitMap(const Region& region, int vertices) {
  MapOptions options;
  options.mesh.target_vertices = vertices;
  absl::StatusOr<AnnulusMap> map = AnnulusMap::Build(region, options);
  EXPECT_TRUE(map.ok()) << map.status();
  return *std::move(map);
}

std::vector<Slit> SlitsByObstacle(const AnnulusMap& map) {
  std::vector<Slit> slits = map.slits();
  std::sort(slits.begin(), slits.end(), [](const Slit& a, const Slit& b) { return a.obstacle < b.obstacle; });
  return slits;
}

// The map commutes with the site's quarter turn: w(R p) = i w(p), whatever the angle's origin
// (the exact map composed with the turn is the map again, turned). The mesh is not symmetric, so the
// discrete map breaks the symmetry by its error: measured on 500 seeded points, its median falls
// about fourfold per fourfold refinement. The Beltrami correction (varpi, with every slit held)
// halves it: medians 7.8e-6 at 20k and 1.9e-6 at 80k, against 1.3e-5 and 3.3e-6 for the rolled map
// alone (the largest defect, at the squares' corners, stays 2.3e-4 and 7.1e-5 either way).
TEST(SlitMap, TheMapCommutesWithTheSitesQuarterTurnToItsError) {
  const Region site = FourFoldSite(0);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector2d> points;
  const Eigen::Rotation2D<double> quarter(M_PI / 2);
  while (points.size() < 500) {
    const Eigen::Vector2d p(u(rng), u(rng));
    if (p.norm() > 0.97 || p.norm() < 0.28) continue;
    bool near = false;
    Eigen::Vector2d q = p;
    for (int turn = 0; turn < 4; ++turn, q = quarter * q) {
      for (const Ring& r : site.other_holes) near = near || DistanceToRing(r, q) < 0.02 || PointInRing(r, q);
    }
    if (!near) points.push_back(p);
  }
  Eigen::MatrixX2d P(points.size(), 2), Q(points.size(), 2);
  for (size_t k = 0; k < points.size(); ++k) {
    P.row(k) = points[k].transpose();
    Q.row(k) = (quarter * points[k]).transpose();
  }
  std::vector<double> medians;
  for (int vertices : {20000, 80000}) {
    const AnnulusMap map = MustSlitMap(site, vertices);
    const absl::StatusOr<Eigen::MatrixX2d> a = map.ToAnnulus(P), b = map.ToAnnulus(Q);
    ASSERT_TRUE(a.ok() && b.ok());
    std::vector<double> defect;
    for (size_t k = 0; k < points.size(); ++k) {
      defect.push_back((quarter * Eigen::Vector2d(a->row(k).transpose()) - b->row(k).transpose()).norm());
    }
    std::nth_element(defect.begin(), defect.begin() + defect.size() / 2, defect.end());
    medians.push_back(defect[defect.size() / 2]);
    std::printf("%d vertices: median symmetry defect %.3e\n", map.stats().vertices, medians.back());
  }
  EXPECT_LT(medians[0], 1e-5);
  EXPECT_LT(medians[1], 2.5e-6);
  EXPECT_GT(medians[0] / medians[1], 3);
}

TEST(SlitMap, SymmetricObstaclesGetEqualSlitsAQuarterTurnApart) {
  const Region site = FourFoldSite(0);
  const AnnulusMap map = MustSlitMap(site, 20000);
  const std::vector<Slit> slits = SlitsByObstacle(map);
  ASSERT_EQ(slits.size(), 4u);  // the disk is the centre obstacle, the squares are slits
  EXPECT_EQ(map.stats().distortion.flipped, 0);
  // Floating squares shorten the way from the disk to the fence: the modulus falls, so the inner
  // radius exceeds the concentric annulus's 0.25.
  EXPECT_GT(map.inner_radius(), 0.255);
  EXPECT_LT(map.inner_radius(), 0.28);
  std::vector<double> middles;
  for (const Slit& s : slits) {
    // Equal by symmetry up to the mesh's own asymmetry (1.1e-4 at 20k vertices, 2.4e-5 at 320k).
    EXPECT_NEAR(s.radius / slits[0].radius, 1.0, 3e-4) << s.obstacle;
    EXPECT_GT(s.radius, map.inner_radius());
    EXPECT_LT(s.radius, 1.0);
    EXPECT_LT(s.angle_from, s.angle_to);
    EXPECT_LT(s.angle_to - s.angle_from, M_PI / 2);
    EXPECT_NEAR(s.angle_to - s.angle_from, slits[0].angle_to - slits[0].angle_from, 1e-3);
    middles.push_back(0.5 * (s.angle_from + s.angle_to));
  }
  std::vector<double> wrapped;
  for (double m : middles) wrapped.push_back(m - 2 * M_PI * std::floor(m / (2 * M_PI)));
  std::sort(wrapped.begin(), wrapped.end());
  for (size_t k = 0; k < wrapped.size(); ++k) {
    const double gap = std::remainder(wrapped[(k + 1) % 4] - wrapped[k], 2 * M_PI);
    EXPECT_NEAR(std::abs(gap), M_PI / 2, 2e-3) << k;
  }
  // A point beside each square maps next to its slit's circle.
  for (size_t j = 0; j < site.other_holes.size(); ++j) {
    const Eigen::Vector2d c = site.other_holes[j].colwise().mean().transpose();
    const Eigen::Vector2d beside = c + 0.065 * c.normalized();
    absl::StatusOr<Eigen::MatrixX2d> w = map.ToAnnulus(beside.transpose());
    ASSERT_TRUE(w.ok()) << w.status();
    EXPECT_NEAR(w->row(0).norm() / slits[j].radius, 1.0, 0.02) << j;
  }
}

TEST(SlitMap, TheOrderTheObstaclesAreGivenInDoesNotChangeTheMap) {
  const AnnulusMap a = MustSlitMap(FourFoldSite(0), 8000);
  const AnnulusMap b = MustSlitMap(FourFoldSite(3), 8000);
  EXPECT_EQ(a.inner_radius(), b.inner_radius());
  const std::vector<Slit> sa = SlitsByObstacle(a), sb = SlitsByObstacle(b);
  ASSERT_EQ(sa.size(), sb.size());
  for (size_t k = 0; k < sa.size(); ++k) {
    EXPECT_EQ(sa[k].radius, sb[k].radius);
    EXPECT_EQ(sa[k].angle_from, sb[k].angle_from);
  }
  EXPECT_EQ(a.AnnulusVertices(), b.AnnulusVertices());
}

TEST(SlitMap, RadiiConvergeUnderRefinement) {
  // Against 80k vertices the largest relative error of a slit radius falls about fourfold for
  // each fourfold refinement: the mesh is graded at the squares' corners (MeshRegion). Measured
  // against the Richardson extrapolation of 320k and 640k (error ~ 1/N): 4.3e-4 at 5k, 1.1e-4 at
  // 20k, 3.1e-5 at 80k, 9.9e-6 at 320k; uniform meshes stalled at 8.0e-5, 6.0e-5 and 2.3e-5 from
  // 20k on (bench/slit_map_bench has the warehouse's and the campus's rows).
  const AnnulusMap fine = MustSlitMap(FourFoldSite(0), 80000);
  const AnnulusMap coarse = MustSlitMap(FourFoldSite(0), 20000);
  const AnnulusMap rough = MustSlitMap(FourFoldSite(0), 5000);
  const std::vector<Slit> f = SlitsByObstacle(fine), c = SlitsByObstacle(coarse), r = SlitsByObstacle(rough);
  // The centre radius converges the same way (1.2e-5 at 20k against 80k).
  const double coarse_inner = std::abs(coarse.inner_radius() / fine.inner_radius() - 1);
  const double rough_inner = std::abs(rough.inner_radius() / fine.inner_radius() - 1);
  std::printf("inner radius against 80k: %.2e at 5k, %.2e at 20k\n", rough_inner, coarse_inner);
  EXPECT_LT(coarse_inner, 3e-5);
  EXPECT_LT(coarse_inner, rough_inner / 2);
  double coarse_error = 0, rough_error = 0;
  for (size_t k = 0; k < f.size(); ++k) {
    coarse_error = std::max(coarse_error, std::abs(c[k].radius / f[k].radius - 1));
    rough_error = std::max(rough_error, std::abs(r[k].radius / f[k].radius - 1));
  }
  EXPECT_LT(coarse_error, 3e-4);
  EXPECT_LT(coarse_error, rough_error / 2);
  EXPECT_EQ(fine.stats().distortion.flipped, 0);
}

// Every radius's certified bracket holds its estimate, narrows under refinement, and, since each
// holds the exact radius, every two meshes' brackets overlap and the 80k estimate (1e-5 from the
// exact radius) lies in the coarser brackets.
TEST(SlitMap, EveryRadiusHasACertifiedBracketThatNarrowsUnderRefinement) {
  const std::vector<int> sizes = {2000, 8000, 32000};
  std::vector<AnnulusMap> maps;
  for (int n : sizes) maps.push_back(MustSlitMap(FourFoldSite(0), n));
  const AnnulusMap fine = MustSlitMap(FourFoldSite(0), 80000);
  const std::vector<Slit> reference = SlitsByObstacle(fine);
  std::vector<std::vector<Slit>> slits;
  for (const AnnulusMap& m : maps) slits.push_back(SlitsByObstacle(m));
  for (size_t k = 0; k < reference.size(); ++k) {
    for (size_t i = 0; i < maps.size(); ++i) {
      const Slit& s = slits[i][k];
      EXPECT_LE(s.radius_lower, s.radius) << sizes[i];
      EXPECT_GE(s.radius_upper, s.radius) << sizes[i];
      EXPECT_GT(s.radius_lower, 0) << sizes[i];
      EXPECT_LT(s.radius_upper, 1) << sizes[i];
      EXPECT_GE(reference[k].radius, s.radius_lower) << sizes[i] << " obstacle " << k;
      EXPECT_LE(reference[k].radius, s.radius_upper) << sizes[i] << " obstacle " << k;
      for (size_t j = 0; j < i; ++j) {
        EXPECT_LE(std::max(s.radius_lower, slits[j][k].radius_lower),
                  std::min(s.radius_upper, slits[j][k].radius_upper));
      }
      std::printf("obstacle %zu at %d vertices: r = %.8f in [%.8f, %.8f], width %.2e relative\n", k, sizes[i], s.radius,
                  s.radius_lower, s.radius_upper, (s.radius_upper - s.radius_lower) / s.radius);
    }
    // Each fourfold refinement narrows it (by more than 2: the bound is a product of two errors).
    EXPECT_LT(slits[2][k].radius_upper - slits[2][k].radius_lower,
              (slits[0][k].radius_upper - slits[0][k].radius_lower) / 4);
  }
}

TEST(SlitMap, AWarehouseOfTwelveRacksMapsWithSlitsOrderedAlongTheRow) {
  const Region site = Warehouse(12);
  ASSERT_EQ(ObstacleCount(site), 12);
  // Equal racks: the centre one is the lowest-leftmost, the others follow along the row.
  EXPECT_EQ(site.hole.col(0).minCoeff(), 3.0);
  const AnnulusMap map = MustSlitMap(site, 20000);
  const std::vector<Slit> slits = SlitsByObstacle(map);
  ASSERT_EQ(slits.size(), 11u);
  double last = map.inner_radius();
  for (size_t k = 0; k < slits.size(); ++k) {
    // Farther from the centre rack, nearer the fence's potential.
    EXPECT_GT(slits[k].radius, last) << k;
    EXPECT_LT(slits[k].radius, 1.0) << k;
    last = slits[k].radius;
  }
  // Saved and loaded, the slits come back.
  absl::StatusOr<AnnulusMap> back = AnnulusMap::Deserialize(map.Serialize());
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->slits().size(), map.slits().size());
  for (size_t k = 0; k < slits.size(); ++k) {
    EXPECT_EQ(back->slits()[k].obstacle, map.slits()[k].obstacle);
    EXPECT_EQ(back->slits()[k].radius, map.slits()[k].radius);
    EXPECT_EQ(back->slits()[k].radius_lower, map.slits()[k].radius_lower);
    EXPECT_EQ(back->slits()[k].radius_upper, map.slits()[k].radius_upper);
    // Every rack's radius is bracketed (each has its own cut to the fence or the centre rack).
    EXPECT_GT(map.slits()[k].radius_lower, 0) << k;
    EXPECT_LT(map.slits()[k].radius_upper, 1) << k;
  }
  absl::StatusOr<Eigen::MatrixX2d> w = back->ToAnnulus(Eigen::RowVector2d(1.5, 20));
  ASSERT_TRUE(w.ok()) << w.status();
  absl::StatusOr<Eigen::MatrixX2d> x = back->ToWorld(*w);
  ASSERT_TRUE(x.ok()) << x.status();
  EXPECT_NEAR((x->row(0) - Eigen::RowVector2d(1.5, 20)).norm(), 0, 1e-6);
}

TEST(SlitMap, AnOpenSiteMapsAboutItsVirtualObstacle) {
  const Region yard = testing::MustRegion({BoxPoints(0, 0, 80, 50)});
  ASSERT_TRUE(yard.virtual_hole);
  const AnnulusMap map = MustSlitMap(yard, 8000);
  EXPECT_TRUE(map.slits().empty());
  EXPECT_EQ(map.stats().distortion.flipped, 0);
  // A disk of radius rho in a disk of radius R maps to inner radius rho / R: the yard is about a
  // disk of its inradius 25 m about a virtual obstacle of 0.19 m, so r is small.
  EXPECT_LT(map.inner_radius(), 0.05);
  EXPECT_GT(map.inner_radius(), 0.001);
}

// Known limit (README): at a slit's tip the map folds (w ~ (z - z_tip)^2) and a few triangles
// there can stay flipped after the repairs (3 of 309,480 in this corpus). Every flipped
// triangle must touch a further obstacle: anywhere else a fold is a bug.
TEST(SlitMap, AGeneratedCorpusMapsWithFlipsOnlyAtSlitTips) {
  int flipped = 0, triangles = 0;
  for (const auto& [name, site] : ManyObstacleCorpus()) {
    // The largest warehouse also at 50k vertices, where a tip's triangle stays flipped.
    for (int vertices : {15000, name == "warehouse of 12 racks" ? 50000 : 0}) {
      if (vertices == 0) continue;
      SCOPED_TRACE(name + ", " + std::to_string(vertices) + " vertices");
      const AnnulusMap map = MustSlitMap(site, vertices);
      EXPECT_EQ(map.slits().size(), site.other_holes.size());
      for (const Slit& s : map.slits()) {
        EXPECT_GT(s.radius, map.inner_radius());
        EXPECT_LT(s.radius, 1.0);
      }
      const TriMesh world = map.WorldMesh();
      const Eigen::MatrixX2d& w = map.AnnulusVertices();
      triangles += static_cast<int>(world.F.rows());
      for (Eigen::Index f = 0; f < world.F.rows(); ++f) {
        const Eigen::Vector2d a = w.row(world.F(f, 0)), b = w.row(world.F(f, 1)), c = w.row(world.F(f, 2));
        if ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x() > 0) continue;
        ++flipped;
        double nearest = std::numeric_limits<double>::infinity();
        for (int k = 0; k < 3; ++k) {
          for (const Ring& ring : site.other_holes) {
            nearest = std::min(nearest, DistanceToRing(ring, world.V.row(world.F(f, k)).transpose()));
          }
        }
        EXPECT_LT(nearest, 1e-6) << "a flipped triangle away from the further obstacles, face " << f;
      }
    }
  }
  std::printf("%d flipped of %d triangles\n", flipped, triangles);
  EXPECT_LE(flipped, 3);
}

// The two sides of an obstacle map onto the same slit, and a side's boundary edges are chords that
// dip across the slit's circle into the other side's triangles: every point of every obstacle's
// boundary (and points just off it) still maps back to itself, never to the obstacle's other side.
TEST(SlitMap, PointsOnAnObstacleMapBackToTheirOwnSide) {
  int checked = 0;
  double worst = 0;
  for (const auto& [name, site] : ManyObstacleCorpus()) {
    SCOPED_TRACE(name);
    const AnnulusMap map = MustSlitMap(site, 15000);
    for (const Ring& ring : site.other_holes) {
      const Eigen::Index n = ring.rows();
      for (Eigen::Index i = 0; i < n; ++i) {
        const Eigen::Vector2d a = ring.row(i).transpose(), b = ring.row((i + 1) % n).transpose();
        // Outward from the obstacle into the site (a hole ring is clockwise).
        const Eigen::Vector2d out = Eigen::Vector2d(a.y() - b.y(), b.x() - a.x()).normalized();
        for (int k = 0; k < 97; ++k) {
          for (double off : {0.0, 1e-7, 1e-4}) {
            const Eigen::Vector2d p = a + (k + 0.5) / 97 * (b - a) + off * out;
            absl::StatusOr<Eigen::MatrixX2d> w = map.ToAnnulus(p.transpose());
            ASSERT_TRUE(w.ok()) << w.status();
            absl::StatusOr<Eigen::Vector2d> back = map.ToWorldNear(w->row(0).transpose(), p);
            ASSERT_TRUE(back.ok()) << back.status();
            const double d = (*back - p).norm();
            worst = std::max(worst, d);
            EXPECT_LT(d, 1e-6) << "(" << p.transpose() << ") comes back at (" << back->transpose() << ")";
            ++checked;
          }
        }
      }
    }
  }
  std::printf("%d points on obstacles: the farthest came back %.3g m away\n", checked, worst);
}

}  // namespace
}  // namespace covplan
