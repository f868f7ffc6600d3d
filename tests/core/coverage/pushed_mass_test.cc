#include "covplan/coverage/pushed_mass.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "testing/maps.h"

namespace covplan {
namespace {

PushedMass MustPush(const AnnulusMap& map, const Density& density, const PushedMassOptions& options = {}) {
  const TriMesh world = map.WorldMesh();
  absl::StatusOr<Eigen::VectorXd> masses = density.TriangleMasses(world);
  EXPECT_TRUE(masses.ok()) << masses.status();
  absl::StatusOr<PushedMass> mass = PushedMass::Build(map.AnnulusMesh(), world.V, *masses, map.inner_radius(), options);
  EXPECT_TRUE(mass.ok()) << mass.status();
  return std::move(*mass);
}

double Angle(const Eigen::Vector2d& v) {
  const double a = std::atan2(v.y(), v.x());
  return a < 0 ? a + 2 * M_PI : a;
}

TEST(PushedMass, ConservesTheTotalMass) {
  const AnnulusMap& map = *testing::YardMap();
  const Density density = testing::MustDensity(testing::YardMixtureJson());
  const Eigen::VectorXd masses = *density.TriangleMasses(map.WorldMesh());
  const PushedMass mass = MustPush(map, density);
  const double total = masses.sum();
  EXPECT_NEAR(mass.total(), total, 1e-12 * total);
  EXPECT_NEAR(mass.Cumulative(2 * M_PI), total, 1e-12 * total);
  EXPECT_NEAR(mass.polar_nodes().mass.sum(), total, 1e-12 * total);
  EXPECT_NEAR(mass.triangle_nodes().mass.sum(), total, 1e-12 * total);
  double bins = 0;
  for (int k = 0; k < mass.polar_bins(); ++k) bins += mass.bin_mass(k);
  EXPECT_NEAR(bins, total, 1e-12 * total);
  // Any partition into sectors, wrapping through angle 0 or not, adds up to the total.
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-10, 10);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<double> bars(7);
    for (double& b : bars) b = u(rng);
    std::sort(bars.begin(), bars.end());
    const double base = bars[0];
    for (double& b : bars) b = base + std::fmod(b - base, 2 * M_PI);
    std::sort(bars.begin(), bars.end());
    double sum = 0;
    for (size_t i = 0; i < bars.size(); ++i) {
      sum += mass.Sector(bars[i], i + 1 < bars.size() ? bars[i + 1] : bars[0] + 2 * M_PI);
    }
    EXPECT_NEAR(sum, total, 1e-12 * total);
  }
}

TEST(PushedMass, CumulativeIsMonotoneAndContinuous) {
  const PushedMass mass = MustPush(*testing::YardMap(), testing::MustDensity(testing::YardMixtureJson()));
  // The angular density is bounded, so C moves by at most omega_max * h over an interval h.
  double omega = 0;
  for (int k = 0; k < mass.polar_bins(); ++k) omega = std::max(omega, mass.bin_mass(k) / mass.polar_bin_width());
  double previous = 0;
  for (int i = 1; i <= 20000; ++i) {
    const double theta = 2 * M_PI * i / 20000;
    const double c = mass.Cumulative(theta);
    EXPECT_GE(c, previous - 1e-12 * mass.total());
    previous = c;
    const double h = 1e-9;
    // Twice the bin maximum bounds the density at a point for these meshes.
    EXPECT_LE(std::abs(mass.Cumulative(theta + h) - mass.Cumulative(theta - h)), 2 * h * 2 * omega + 1e-12 * mass.total());
  }
}

TEST(PushedMass, SectorsAreAdditiveAndPeriodic) {
  const PushedMass mass = MustPush(*testing::YardMap(), testing::MustDensity(testing::YardMixtureJson()));
  const double t = mass.total();
  EXPECT_NEAR(mass.Sector(1.0, 1.0 + 2 * M_PI), t, 1e-12 * t);
  EXPECT_NEAR(mass.Sector(-3.0, -3.0 + 4 * M_PI), 2 * t, 1e-12 * t);
  EXPECT_EQ(mass.Sector(2.0, 2.0), 0.0);
  EXPECT_NEAR(mass.Sector(5.5, 7.0) + mass.Sector(7.0, 9.0), mass.Sector(5.5, 9.0), 1e-12 * t);
  EXPECT_NEAR(mass.Sector(5.5, 7.0), mass.Sector(5.5 - 2 * M_PI, 7.0 - 2 * M_PI), 1e-12 * t);
}

TEST(PushedMass, AUniformDensityOnConcentricCirclesIsUniformInAngle) {
  // The structured annulus's map is rotation-equivariant: vertex j of the inner ring lands at an
  // angle offset +- 2 pi j / 840, so the sector between the images of vertices j and k holds
  // exactly (k - j) / 840 of the mass.
  const AnnulusMap& map = *testing::ConcentricMap();
  const PushedMass mass = MustPush(map, testing::MustDensity(R"({"type": "uniform"})"));
  const Eigen::MatrixX2d& image = map.AnnulusVertices();
  const double a0 = Angle(image.row(0)), a1 = Angle(image.row(1));
  const double orientation = std::remainder(a1 - a0, 2 * M_PI) > 0 ? 1 : -1;
  for (int k : {1, 7, 105, 210, 419, 600}) {
    const double b = a0 + orientation * 2 * M_PI * k / 840;
    const double sector = orientation > 0 ? mass.Sector(a0, b) : mass.Sector(b, a0);
    EXPECT_NEAR(sector, mass.total() * k / 840, 1e-9 * mass.total()) << k;
  }
}

TEST(PushedMass, WorkloadsFollowTheWorldDensity) {
  // A sector's workload is the world mass of its preimage: the mass of the triangles whose image
  // lies in the sector, up to the triangles the bars cut.
  const AnnulusMap& map = *testing::YardMap();
  const Density density = testing::MustDensity(testing::YardMixtureJson());
  const PushedMass mass = MustPush(map, density);
  const MassNodes& tri = mass.triangle_nodes();
  for (const auto& [a, b] : {std::pair{0.3, 1.9}, std::pair{4.0, 7.5}}) {
    double inside = 0, cut = 0;
    for (Eigen::Index t = 0; t < tri.mass.size(); ++t) {
      double angle = tri.polar[t].angle;
      if (angle < a) angle += 2 * M_PI;
      const double margin = 0.15;  // wider than any triangle's angular span on this mesh
      if (angle > a + margin && angle < b - margin) inside += tri.mass[t];
      if (std::abs(angle - a) <= margin || std::abs(angle - b) <= margin ||
          std::abs(angle - 2 * M_PI - a) <= margin) {
        cut += tri.mass[t];
      }
    }
    const double sector = mass.Sector(a, b);
    EXPECT_GE(sector, inside - 1e-9);
    EXPECT_LE(sector, inside + cut + 1e-9);
  }
}

TEST(PushedMass, RefusesBadInput) {
  const AnnulusMap& map = *testing::YardMap();
  const TriMesh world = map.WorldMesh();
  Eigen::VectorXd masses = Eigen::VectorXd::Ones(world.F.rows());
  PushedMassOptions options;
  options.polar_bins = 500;  // does not divide 2048
  EXPECT_FALSE(PushedMass::Build(map.AnnulusMesh(), world.V, masses, map.inner_radius(), options).ok());
  masses[3] = -1;
  EXPECT_FALSE(PushedMass::Build(map.AnnulusMesh(), world.V, masses, map.inner_radius()).ok());
  EXPECT_FALSE(PushedMass::Build(map.AnnulusMesh(), world.V, Eigen::VectorXd::Zero(world.F.rows()),
                                 map.inner_radius()).ok());
}

}  // namespace
}  // namespace covplan
