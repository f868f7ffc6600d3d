#include "covplan/coverage/sector_dynamics.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "covplan/coverage/length_metric.h"
#include "testing/maps.h"

namespace covplan {
namespace {

PushedMass MustPush(const AnnulusMap& map, const Density& density) {
  const TriMesh world = map.WorldMesh();
  absl::StatusOr<PushedMass> mass =
      PushedMass::Build(map.AnnulusMesh(), world.V, *density.TriangleMasses(world), map.inner_radius());
  EXPECT_TRUE(mass.ok()) << mass.status();
  return std::move(*mass);
}

const PushedMass& ConcentricUniform() {
  static const PushedMass mass = MustPush(*testing::ConcentricMap(), testing::MustDensity(R"({"type": "uniform"})"));
  return mass;
}

const PushedMass& YardMixture() {
  static const PushedMass mass = MustPush(*testing::YardMap(), testing::MustDensity(testing::YardMixtureJson()));
  return mass;
}

// Seeded random bars (increasing, within one turn) and agents at mid radius in their sectors.
void RandomStart(int n, double r0, unsigned seed, std::vector<double>* bars, Eigen::MatrixX2d* agents) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 2 * M_PI);
  bars->resize(n);
  for (double& b : *bars) b = u(rng);
  std::sort(bars->begin(), bars->end());
  agents->resize(n, 2);
  const double r = std::sqrt(r0);
  for (int i = 0; i < n; ++i) {
    const double next = i + 1 < n ? (*bars)[i + 1] : (*bars)[0] + 2 * M_PI;
    const double mid = 0.5 * ((*bars)[i] + next);
    agents->row(i) << r * std::cos(mid), r * std::sin(mid);
  }
}

void RunUntilBalanced(SectorDynamics& dynamics, double tolerance, int max_steps) {
  for (int s = 0; s < max_steps && dynamics.Imbalance() > tolerance; ++s) dynamics.Step(0.05);
}

TEST(SectorDynamics, UniformDensityOnConcentricCirclesGivesEquallySpacedBars) {
  const PushedMass& mass = ConcentricUniform();
  for (int n = 1; n <= 8; ++n) {
    std::vector<double> bars;
    Eigen::MatrixX2d agents;
    RandomStart(n, mass.inner_radius(), 100 + n, &bars, &agents);
    SectorDynamics dynamics(mass, {});
    ASSERT_TRUE(dynamics.Reset(bars, agents).ok());
    RunUntilBalanced(dynamics, 1e-10, 20000);
    ASSERT_LT(dynamics.Imbalance(), 1e-10) << n;
    for (int i = 0; i < n; ++i) {
      const double next = i + 1 < n ? dynamics.bars()[i + 1] : dynamics.bars()[0] + 2 * M_PI;
      EXPECT_NEAR(next - dynamics.bars()[i], 2 * M_PI / n, 1e-6) << "N = " << n << ", bar " << i;
    }
  }
}

TEST(SectorDynamics, WorkloadsEqualizeOnANonUniformDensity) {
  const PushedMass& mass = YardMixture();
  for (int n : {2, 4, 7}) {
    std::vector<double> bars;
    Eigen::MatrixX2d agents;
    RandomStart(n, mass.inner_radius(), 7 * n, &bars, &agents);
    SectorDynamics dynamics(mass, {});
    ASSERT_TRUE(dynamics.Reset(bars, agents).ok());
    const double before = dynamics.Imbalance();
    RunUntilBalanced(dynamics, 1e-8, 40000);
    const Eigen::VectorXd m = dynamics.Workloads();
    EXPECT_LT((m.maxCoeff() - m.minCoeff()) / m.mean(), 1e-6) << "N = " << n << ", from " << before;
    EXPECT_NEAR(m.sum(), mass.total(), 1e-12 * mass.total());
  }
}

TEST(SectorDynamics, LyapunovFunctionNeverIncreases) {
  const PushedMass& mass = YardMixture();
  for (int pinned : {-1, 2}) {
    std::vector<double> bars;
    Eigen::MatrixX2d agents;
    RandomStart(5, mass.inner_radius(), 99, &bars, &agents);
    SectorDynamics dynamics(mass, {});
    ASSERT_TRUE(dynamics.Reset(bars, agents).ok());
    if (pinned >= 0) dynamics.Pin(pinned, 1.0);
    double v = dynamics.Lyapunov();
    const double v0 = v;
    ASSERT_GT(v0, 1.0);  // a random start is far from balanced
    for (int s = 0; s < 3000; ++s) {
      dynamics.Step(0.05);
      const double next = dynamics.Lyapunov();
      ASSERT_LE(next, v + 1e-12 * v0) << "step " << s << (pinned >= 0 ? " (pinned)" : "");
      v = next;
    }
    EXPECT_LT(v, 1e-6 * v0);
    if (pinned >= 0) {
      EXPECT_NEAR(std::remainder(dynamics.bars()[pinned] - 1.0, 2 * M_PI), 0, 1e-15);
    }
  }
}

TEST(SectorDynamics, CyclicOrderIsKept) {
  const PushedMass& mass = YardMixture();
  std::vector<double> bars;
  Eigen::MatrixX2d agents;
  RandomStart(6, mass.inner_radius(), 5, &bars, &agents);
  SectorDynamics dynamics(mass, {});
  ASSERT_TRUE(dynamics.Reset(bars, agents).ok());
  for (int s = 0; s < 2000; ++s) {
    dynamics.Step(0.05);
    const std::vector<double>& b = dynamics.bars();
    ASSERT_GE(b[0], 0);
    ASSERT_LT(b[0], 2 * M_PI);
    for (size_t i = 1; i < b.size(); ++i) ASSERT_GT(b[i], b[i - 1]);
    ASSERT_LT(b.back(), b[0] + 2 * M_PI);
  }
}

TEST(SectorDynamics, AgentsConvergeToGeodesicCentroidsAndStayInTheAnnulus) {
  const PushedMass& mass = YardMixture();
  std::vector<double> bars;
  Eigen::MatrixX2d agents;
  RandomStart(4, mass.inner_radius(), 17, &bars, &agents);
  SectorDynamics dynamics(mass, {});
  ASSERT_TRUE(dynamics.Reset(bars, agents).ok());
  const double r0 = mass.inner_radius();
  for (int s = 0; s < 6000; ++s) {
    dynamics.Step(0.05);
    for (int i = 0; i < 4; ++i) {
      const double r = dynamics.agents().row(i).norm();
      ASSERT_GE(r, r0 * (1 - 1e-12));
      ASSERT_LE(r, 1 + 1e-12);
    }
  }
  EXPECT_LT(dynamics.last_speed(), 1e-6);
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT((dynamics.agents().row(i).transpose() - dynamics.Centroid(i)).norm(), 1e-5) << i;
  }
}

TEST(SectorCentroid, EuclideanCentroidOfAWideSectorFallsInTheHoleTheGeodesicOneDoesNot) {
  const PushedMass& mass = ConcentricUniform();
  const double r0 = mass.inner_radius();
  ASSERT_NEAR(r0, 0.5, 1e-3);
  // Half the annulus, from angle 0 to pi: its centre of mass is at 4 (1 - r0^3) / (3 pi (1 - r0^2))
  // on the bisector, 0.4951 for r0 = 0.5, inside the inner circle.
  const Eigen::Vector2d euclid = SectorCentroid(mass, 0, M_PI, SectorMetric::kEuclideanBarrier);
  const double expected = 4 * (1 - r0 * r0 * r0) / (3 * M_PI * (1 - r0 * r0));
  EXPECT_NEAR(euclid.norm(), expected, 2e-3);
  EXPECT_LT(euclid.norm(), r0);
  EXPECT_NEAR(std::atan2(euclid.y(), euclid.x()), M_PI / 2, 1e-3);
  const Eigen::Vector2d geodesic = SectorCentroid(mass, 0, M_PI, SectorMetric::kLength);
  EXPECT_GE(geodesic.norm(), r0 * (1 - 1e-12));
  EXPECT_NEAR(std::atan2(geodesic.y(), geodesic.x()), M_PI / 2, 1e-3);
  // The geodesic centroid minimises the sector's cost: no nearby point does better.
  auto cost = [&](const Eigen::Vector2d& c) {
    double j = 0;
    const MassNodes& nodes = mass.triangle_nodes();
    for (Eigen::Index t = 0; t < nodes.mass.size(); ++t) {
      if (nodes.polar[t].angle > M_PI) continue;
      const double d = AnnulusDistance(c, nodes.annulus.row(t).transpose(), r0);
      j += nodes.mass[t] * d * d;
    }
    return j;
  };
  const double at = cost(geodesic);
  for (double angle = 0; angle < 2 * M_PI; angle += M_PI / 4) {
    Eigen::Vector2d moved = geodesic + 0.02 * Eigen::Vector2d(std::cos(angle), std::sin(angle));
    if (moved.norm() < r0) continue;
    EXPECT_GE(cost(moved), at * (1 - 1e-4));
  }
}

TEST(SectorDynamics, BarrierKeepsEuclideanAgentsOffTheInnerDisk) {
  const PushedMass& mass = ConcentricUniform();
  const double r0 = mass.inner_radius();
  SectorParams params;
  params.metric = SectorMetric::kEuclideanBarrier;
  SectorDynamics dynamics(mass, params);
  // Two agents: each half annulus's Euclidean centroid is in the hole; the barrier holds them out.
  Eigen::MatrixX2d agents(2, 2);
  agents << 0, 0.9, 0, -0.9;
  ASSERT_TRUE(dynamics.Reset({0.0, M_PI}, agents).ok());
  for (int s = 0; s < 4000; ++s) {
    dynamics.Step(0.05);
    for (int i = 0; i < 2; ++i) ASSERT_GE(dynamics.agents().row(i).norm(), r0 * (1 - 1e-9));
  }
  for (int i = 0; i < 2; ++i) EXPECT_NEAR(dynamics.agents().row(i).norm(), r0, 1e-3);
}

TEST(SectorDynamics, IsDeterministic) {
  const PushedMass& mass = YardMixture();
  std::vector<double> bars;
  Eigen::MatrixX2d agents;
  RandomStart(5, mass.inner_radius(), 3, &bars, &agents);
  SectorDynamics a(mass, {}), b(mass, {});
  ASSERT_TRUE(a.Reset(bars, agents).ok());
  ASSERT_TRUE(b.Reset(bars, agents).ok());
  for (int s = 0; s < 500; ++s) {
    a.Step(0.05);
    b.Step(0.05);
  }
  EXPECT_EQ(a.bars(), b.bars());
  EXPECT_EQ(a.agents(), b.agents());
}

TEST(SectorDynamics, RefusesBarsOutOfOrder) {
  const PushedMass& mass = YardMixture();
  SectorDynamics dynamics(mass, {});
  Eigen::MatrixX2d agents = Eigen::MatrixX2d::Constant(3, 2, 0.6);
  EXPECT_EQ(dynamics.Reset({0.0, 2.0, 1.0}, agents).message(), "bars[2]: not increasing");
  EXPECT_EQ(dynamics.Reset({0.0, 1.0, 7.0}, agents).message(), "bars: span more than one turn");
  EXPECT_FALSE(dynamics.Reset({0.0, 1.0}, agents).ok());
}

}  // namespace
}  // namespace covplan
