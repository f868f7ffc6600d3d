#include "covplan/conformal/annulus_map.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "testing/regions.h"

namespace covplan {
namespace {

AnnulusMap MustMap(const Region& region, int vertices) {
  MapOptions options;
  options.mesh.target_vertices = vertices;
  absl::StatusOr<AnnulusMap> map = AnnulusMap::Build(region, options);
  if (!map.ok()) throw std::runtime_error(std::string(map.status().message()));
  return *std::move(map);
}

void ExpectBracketed(const AnnulusMap& map) {
  const ModulusEstimate& m = map.stats().modulus;
  EXPECT_LT(m.lower, m.value);
  EXPECT_LT(m.value, m.upper);
}

TEST(AnnulusMap, ConcentricCircles) {
  // Polygons with 400 sides: the polygon's own modulus differs from ln(R/r)/2pi by O(1/n^2),
  // which for similar, aligned polygons largely cancels; allow 2e-5 for it.
  const double exact = testing::ConcentricModulus(1.0, 0.5);
  const AnnulusMap map = MustMap(testing::CircleRegion(1.0, 0.5, 0.0, 400, 400), 20000);
  ExpectBracketed(map);
  EXPECT_LE(map.stats().modulus.lower, exact * (1 + 2e-5));
  EXPECT_GE(map.stats().modulus.upper, exact * (1 - 2e-5));
  EXPECT_NEAR(map.modulus(), exact, 2e-4 * exact);
  EXPECT_NEAR(map.inner_radius(), 0.5, 1e-3);
  EXPECT_EQ(map.stats().distortion.flipped, 0);
  EXPECT_LT(map.stats().distortion.mean, 0.01);
}

// Pointwise against the exact map: the disk |z| < 1 less the disk of radius 0.5 about (0.25, 0)
// goes onto a concentric annulus by the Moebius map phi(z) = (z - a) / (1 - a z), a real, that sends
// both circles' real diameters to diameters (a = 0.344131, inner radius 0.547066); tau is phi up to
// a turn (its angle starts at the cut), fitted as the mean of tau / phi's phases. On 461 points of
// the domain off both circles by 0.02 (polygons of 2048 and 1024 sides, so the geometry is good to
// 1e-6), the largest |tau - phi| falls as 1/N: 5.6e-5 at 24k vertices and 1.4e-5 at 81k (without the
// Beltrami correction varpi, 8.6e-5 and 1.9e-5).
TEST(AnnulusMap, MatchesTheExactMoebiusMapOfEccentricCircles) {
  const double d = 0.25, r = 0.5, x1 = d - r, x2 = d + r, sum = x1 + x2, product = x1 * x2;
  const double a = ((1 + product) - std::sqrt((1 + product) * (1 + product) - sum * sum)) / sum;
  auto phi = [&](const Eigen::Vector2d& p) {
    const std::complex<double> z(p.x(), p.y());
    return (z - a) / (1.0 - a * z);
  };
  std::vector<Eigen::Vector2d> points;
  for (int i = 0; i < 60; ++i) {
    for (int j = 1; j < 10; ++j) {
      const double t = 2 * M_PI * i / 60, radius = 0.5 + 0.05 * j;
      const Eigen::Vector2d p(radius * std::cos(t), radius * std::sin(t));
      if ((p - Eigen::Vector2d(d, 0)).norm() > r + 0.02 && p.norm() < 0.98) points.push_back(p);
    }
  }
  Eigen::MatrixX2d P(points.size(), 2);
  for (size_t k = 0; k < points.size(); ++k) P.row(k) = points[k].transpose();
  std::vector<double> worst;
  for (int vertices : {20000, 80000}) {
    const AnnulusMap map = MustMap(testing::CircleRegion(1.0, r, d, 2048, 1024), vertices);
    EXPECT_NEAR(map.inner_radius(), std::abs(phi({x2, 0})), 2e-5);
    const absl::StatusOr<Eigen::MatrixX2d> w = map.ToAnnulus(P);
    ASSERT_TRUE(w.ok()) << w.status();
    std::complex<double> turn = 0;
    for (size_t k = 0; k < points.size(); ++k) {
      const std::complex<double> ratio = std::complex<double>((*w)(k, 0), (*w)(k, 1)) / phi(points[k]);
      turn += ratio / std::abs(ratio);
    }
    turn /= std::abs(turn);
    double largest = 0;
    for (size_t k = 0; k < points.size(); ++k) {
      largest = std::max(largest, std::abs(std::complex<double>((*w)(k, 0), (*w)(k, 1)) - turn * phi(points[k])));
    }
    std::printf("%d vertices: largest |tau - phi| %.3e\n", map.stats().vertices, largest);
    worst.push_back(largest);
  }
  EXPECT_LT(worst[0], 7e-5);
  EXPECT_LT(worst[1], 1.6e-5);
  EXPECT_GT(worst[0] / worst[1], 3);
}

TEST(AnnulusMap, EccentricCircles) {
  const double exact = testing::EccentricModulus(1.0, 0.5, 0.25);
  EXPECT_NEAR(exact, 0.096000128787717463, 1e-15);  // moduli.json's example
  const AnnulusMap map = MustMap(testing::CircleRegion(1.0, 0.5, 0.25, 400, 400), 20000);
  ExpectBracketed(map);
  EXPECT_LE(map.stats().modulus.lower, exact * (1 + 2e-5));
  EXPECT_GE(map.stats().modulus.upper, exact * (1 - 2e-5));
  EXPECT_NEAR(map.modulus(), exact, 3e-4 * exact);
  EXPECT_EQ(map.stats().distortion.flipped, 0);
}

TEST(AnnulusMap, MapsAGivenMeshAsItIs) {
  const TriMesh mesh = testing::StructuredAnnulus(2.0, 1.0, 24, 150);
  absl::StatusOr<AnnulusMap> map = AnnulusMap::Build(mesh, {});
  ASSERT_TRUE(map.ok()) << map.status();
  EXPECT_EQ(map->stats().vertices, mesh.V.rows());  // no ears to split in this mesh
  EXPECT_EQ(map->stats().split_triangles, 0);
  const double exact = testing::ConcentricModulus(2.0, 1.0);
  ExpectBracketed(*map);
  EXPECT_NEAR(map->modulus(), exact, 1e-3 * exact);
  // The image of the structured mesh is again (nearly) the same structured mesh, scaled.
  EXPECT_LT(map->stats().distortion.max, 0.02);
}

TEST(AnnulusMap, IsOrientationPreservingAndBijective) {
  for (const auto& [name, region] : testing::Corpus()) {
    SCOPED_TRACE(name);
    const AnnulusMap map = MustMap(region, 4000);
    const MapStats& s = map.stats();
    EXPECT_EQ(s.distortion.flipped, 0);
    EXPECT_LT(s.distortion.max, 1.0);
    ExpectBracketed(map);
    // Inner boundary to the inner circle, outer to the unit circle, counter-clockwise kept:
    // the exterior ring's image turns once counter-clockwise about the origin.
    absl::StatusOr<Eigen::MatrixX2d> outer = map.ToAnnulus(region.outer);
    absl::StatusOr<Eigen::MatrixX2d> hole = map.ToAnnulus(region.hole);
    ASSERT_TRUE(outer.ok() && hole.ok());
    double winding = 0;
    for (Eigen::Index i = 0; i < outer->rows(); ++i) {
      // Ring vertices sit within the 2^-30 canonical snapping of the mesh boundary.
      EXPECT_NEAR(outer->row(i).norm(), 1.0, 1e-7);
      const Eigen::Vector2d a = outer->row(i), b = outer->row((i + 1) % outer->rows());
      winding += std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b));
    }
    EXPECT_NEAR(winding, 2 * M_PI, 1e-6);
    for (Eigen::Index i = 0; i < hole->rows(); ++i) EXPECT_NEAR(hole->row(i).norm(), map.inner_radius(), 1e-7);
    // No overlap: the image is itself a valid annulus mesh (AnalyzeAnnulus checks that every
    // triangle is positive and that their areas add up to the area between the boundary loops).
    TriMesh image = map.AnnulusMesh();
    EXPECT_TRUE(AnalyzeAnnulus(image).ok());
    double sum = 0;
    for (int f = 0; f < image.F.rows(); ++f) sum += 0.5 * TwiceSignedArea(image, f);
    const double ring = M_PI * (1 - map.inner_radius() * map.inner_radius());
    EXPECT_NEAR(sum, ring, 0.02 * ring);
  }
}

TEST(AnnulusMap, RoundTripsPointsBothWays) {
  for (const Eigen::Vector2d& shift : {Eigen::Vector2d(0, 0), Eigen::Vector2d(500000, 5000000)}) {
    const Region region = testing::Transformed(testing::Yard(), 0.0, 1.0, shift);
    const AnnulusMap map = MustMap(region, 5000);
    const Eigen::MatrixX2d x = testing::SamplePoints(region, 2000, 42);
    absl::StatusOr<Eigen::MatrixX2d> w = map.ToAnnulus(x);
    ASSERT_TRUE(w.ok()) << w.status();
    absl::StatusOr<Eigen::MatrixX2d> back = map.ToWorld(*w);
    ASSERT_TRUE(back.ok()) << back.status();
    const double size = BoundingDiagonal(region.outer);
    EXPECT_LT((*back - x).rowwise().norm().maxCoeff(), 1e-9 * size);
    for (Eigen::Index i = 0; i < w->rows(); ++i) {
      EXPECT_GE(w->row(i).norm(), map.inner_radius() * (1 - 1e-9));
      EXPECT_LE(w->row(i).norm(), 1 + 1e-9);
    }
  }
}

TEST(AnnulusMap, MapsEveryPointOfTheAnnulusBack) {
  const Region region = testing::SquareFrame(0.5);
  const AnnulusMap map = MustMap(region, 3000);
  Eigen::MatrixX2d w(6, 2);
  const double r0 = map.inner_radius();
  // Points on the true circles, between the image's chords and the arcs.
  w << 1, 0, 0, -1, std::cos(1.0), std::sin(1.0), r0, 0, 0, r0, 0.5 * (1 + r0), 0;
  absl::StatusOr<Eigen::MatrixX2d> x = map.ToWorld(w);
  ASSERT_TRUE(x.ok()) << x.status();
  for (Eigen::Index i = 0; i < x->rows(); ++i) {
    const Eigen::Vector2d p = x->row(i);
    EXPECT_LE(p.cwiseAbs().maxCoeff(), 1 + 1e-9);
    EXPECT_GE(p.cwiseAbs().maxCoeff(), 0.5 - 1e-9);
  }
}

TEST(AnnulusMap, RejectsPointsOutsideWithTheirIndex) {
  const AnnulusMap map = MustMap(testing::SquareFrame(0.5), 2000);
  Eigen::MatrixX2d x(2, 2);
  x << 0.75, 0.75, 0.1, 0.1;  // the second is inside the obstacle
  absl::StatusOr<Eigen::MatrixX2d> w = map.ToAnnulus(x);
  ASSERT_EQ(w.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(w.status().message().find("points[1]"), absl::string_view::npos);
  EXPECT_NE(w.status().message().find("outside the region"), absl::string_view::npos);
  Eigen::MatrixX2d a(1, 2);
  a << 0.5 * map.inner_radius(), 0;
  absl::StatusOr<Eigen::MatrixX2d> back = map.ToWorld(a);
  ASSERT_EQ(back.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(back.status().message().find("points[0]"), absl::string_view::npos);
  EXPECT_NE(back.status().message().find("outside the annulus"), absl::string_view::npos);
}

TEST(AnnulusMap, IsInvariantUnderTranslationRotationAndScale) {
  const Region yard = testing::Yard();
  const AnnulusMap base = MustMap(yard, 4000);
  const Eigen::MatrixX2d x = testing::SamplePoints(yard, 200, 3);
  const absl::StatusOr<Eigen::MatrixX2d> w0 = base.ToAnnulus(x);
  ASSERT_TRUE(w0.ok());
  struct Case {
    double angle, scale;
    Eigen::Vector2d shift;
  };
  // 1 m to 100 km across: the yard is 139 m on the diagonal.
  for (const Case& c : {Case{0.0, 1.0, {5e5, 5e6}}, Case{1.1, 1.0, {0, 0}}, Case{-0.4, 1.0 / 139, {2, 3}},
                        Case{2.5, 720.0, {-7e5, 1e6}}}) {
    SCOPED_TRACE(c.angle);
    const Region moved = testing::Transformed(yard, c.angle, c.scale, c.shift);
    const AnnulusMap map = MustMap(moved, 4000);
    EXPECT_EQ(map.modulus(), base.modulus());  // exactly
    EXPECT_EQ(map.stats().modulus.lower, base.stats().modulus.lower);
    EXPECT_EQ(map.stats().vertices, base.stats().vertices);
    Eigen::MatrixX2d y(x.rows(), 2);
    for (Eigen::Index i = 0; i < x.rows(); ++i) {
      const Eigen::Vector2d p = x.row(i);
      y.row(i) = (c.shift + c.scale * Eigen::Vector2d(std::cos(c.angle) * p.x() - std::sin(c.angle) * p.y(),
                                                      std::sin(c.angle) * p.x() + std::cos(c.angle) * p.y()))
                     .transpose();
    }
    absl::StatusOr<Eigen::MatrixX2d> w = map.ToAnnulus(y);
    ASSERT_TRUE(w.ok()) << w.status();
    EXPECT_LT((*w - *w0).rowwise().norm().maxCoeff(), 1e-7);
  }
}

TEST(AnnulusMap, SplitsEarsAndKeepsDistortionFinite) {
  // A fence corner of 25 degrees: refinement leaves its triangle with all three vertices on the
  // fence (an ear), whatever the mesh's size.
  const AnnulusMap map = MustMap(
      testing::MustRegion({{{0, 0}, {10, -2.2}, {10, 2.2}}, {{6.5, -0.5}, {7.5, -0.5}, {7.5, 0.5}, {6.5, 0.5}}}), 3000);
  EXPECT_GT(map.stats().split_triangles, 0);
  EXPECT_TRUE(std::isfinite(map.stats().distortion.max));
  EXPECT_LT(map.stats().distortion.max, 0.9);
}

TEST(AnnulusMap, ReportsStagesAndCanBeCancelled) {
  const Region region = testing::SquareFrame(0.5);
  const AnnulusMap map = MustMap(region, 2000);
  std::vector<std::string> names;
  for (const auto& [name, s] : map.stats().stages) {
    names.push_back(name);
    EXPECT_GE(s, 0);
  }
  EXPECT_EQ(names, (std::vector<std::string>{"canonicalize", "mesh", "topology", "cut", "assemble",
                                             "harmonic_and_conjugate", "correction", "index"}));
  MapOptions options;
  options.mesh.target_vertices = 2000;
  std::vector<double> fractions;
  options.progress = [&](std::string_view stage, double fraction) {
    fractions.push_back(fraction);
    return stage != "cut";
  };
  absl::StatusOr<AnnulusMap> cancelled = AnnulusMap::Build(region, options);
  EXPECT_EQ(cancelled.status().code(), absl::StatusCode::kCancelled);
  EXPECT_EQ(fractions.size(), 4u);
  EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
}

TEST(AnnulusMap, RectangleCornersSpanTheRectangle) {
  const AnnulusMap map = MustMap(testing::Yard(), 3000);
  const Eigen::MatrixXd rc = map.RectangleCorners();
  double xmax = 0, ymin = 1, ymax = 0;
  for (Eigen::Index f = 0; f < rc.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      xmax = std::max(xmax, rc(f, 2 * k));
      ymin = std::min(ymin, rc(f, 2 * k + 1));
      ymax = std::max(ymax, rc(f, 2 * k + 1));
    }
    // Each face is positively oriented in the rectangle: the periodic cut is consistent.
    const Eigen::Vector2d a(rc(f, 0), rc(f, 1)), b(rc(f, 2), rc(f, 3)), c(rc(f, 4), rc(f, 5));
    EXPECT_GT((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x(), 0) << "face " << f;
  }
  EXPECT_NEAR(xmax, map.modulus(), 1e-12);
  // The two sides of the cut are the curves y = c(x) and y = c(x) + 1, glued exactly by iota.
  EXPECT_GT(ymax - ymin, 1.0);
  EXPECT_LT(ymax - ymin, 1.5);
}

}  // namespace
}  // namespace covplan

namespace covplan {
namespace {

// The map meshes the site in its canonical frame; a gap too narrow to mesh is named in the site's
// own metres and coordinates (a 100 m site far from the origin, its building 1e-5 m from the fence).
TEST(AnnulusMap, AGapTooNarrowToMeshIsNamedInTheSitesMetres) {
  const double gap = 1e-5;
  const Region site = testing::MustRegion({{{1000, 2000}, {1100, 2000}, {1100, 2100}, {1000, 2100}},
                                           {{1020, 2000 + gap}, {1020, 2050}, {1080, 2050}, {1080, 2000 + gap}}});
  MapOptions options;
  options.mesh.target_vertices = 100;
  absl::StatusOr<AnnulusMap> map = AnnulusMap::Build(site, options);
  ASSERT_FALSE(map.ok());
  EXPECT_EQ(map.status().code(), absl::StatusCode::kInvalidArgument);
  const std::string message(map.status().message());
  const size_t at = message.find("narrowest gap is ");
  ASSERT_NE(at, std::string::npos) << message;
  const double named = std::stod(message.substr(at + 17));
  // To the canonical frame's snapping (2^-30 of the site's size, about 1e-7 m here); the canonical
  // units the message gave before are 100 times smaller.
  EXPECT_NEAR(named, gap, 2e-7) << message;
  const size_t near = message.find("near (");
  ASSERT_NE(near, std::string::npos) << message;
  double x = 0, y = 0;
  ASSERT_EQ(std::sscanf(message.c_str() + near, "near (%lf, %lf)", &x, &y), 2) << message;
  EXPECT_GE(x, 1020 - 1e-6) << message;
  EXPECT_LE(x, 1080 + 1e-6) << message;
  EXPECT_NEAR(y, 2000, 1e-4) << message;
}

}  // namespace
}  // namespace covplan
