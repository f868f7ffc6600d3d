#include "covplan/coverage/sector_dynamics.h"

#include <cmath>

#include <gtest/gtest.h>

#include "covplan/coverage/balanced_partition.h"
#include "covplan/coverage/coverage_model.h"
#include "covplan/coverage/fleet_start.h"
#include "covplan/coverage/length_metric.h"
#include "testing/maps.h"
#include "testing/regions.h"

namespace covplan {
namespace {

TEST(SectorDynamics, UniformDensityOnConcentricCirclesGivesEquallySpacedBars) {
  const CoverageModel model =
      *CoverageModel::Create(testing::ConcentricMap(), testing::MustDensity(R"({"type": "uniform"})"));
  for (int n = 1; n <= 8; ++n) {
    SectorDynamics dynamics(model.mass(), {});
    const SectorStart start = SortAgents(DepotPositions(model.mass().inner_radius(), n));
    ASSERT_TRUE(dynamics.Reset(start.bars, start.agents).ok());
    for (int s = 0; s < 600; ++s) dynamics.Step(0.05);
    for (int i = 0; i < n; ++i) {
      const double next = i + 1 < n ? dynamics.bars()[i + 1] : dynamics.bars()[0] + 2 * M_PI;
      EXPECT_NEAR(next - dynamics.bars()[i], 2 * M_PI / n, 1e-6) << "N = " << n << ", bar " << i;
    }
  }
}

TEST(SectorDynamics, AgentsReachTheirCentroidsAndStayInTheAnnulus) {
  const PushedMass& mass = testing::YardMixtureModel().mass();
  const double r0 = mass.inner_radius();
  for (AgentLaw law : {AgentLaw::kToCentroid, AgentLaw::kGradient}) {
    SectorParams params;
    params.agents = law;
    SectorDynamics dynamics(mass, params);
    const SectorStart start = SortAgents(DepotPositions(r0, 5));
    ASSERT_TRUE(dynamics.Reset(start.bars, start.agents).ok());
    for (int s = 0; s < 2000; ++s) {
      dynamics.Step(0.05);
      for (int i = 0; i < 5; ++i) {
        const double r = dynamics.agents().row(i).norm();
        ASSERT_GE(r, r0 * (1 - 1e-12));
        ASSERT_LE(r, 1 + 1e-12);
      }
    }
    EXPECT_LT(dynamics.Imbalance(), 1e-9);
    for (int i = 0; i < 5; ++i) {
      EXPECT_LT((dynamics.agents().row(i).transpose() - dynamics.Centroid(i)).norm(), 1e-5) << i;
    }
  }
}

TEST(SectorDynamics, NoOvershootNextToTheInnerCircleAtAnyStep) {
  // A sector whose centroid is pressed against the inner circle, an agent on the far side of it:
  // with huge steps the distance to the centroid never grows (implicit steps, exact geodesics).
  const PushedMass& mass = testing::YardMixtureModel().mass();
  const double r0 = mass.inner_radius();
  for (AgentLaw law : {AgentLaw::kToCentroid, AgentLaw::kGradient}) {
    for (double dt : {0.05, 1.0, 100.0}) {
      SectorParams params;
      params.agents = law;
      SectorDynamics dynamics(mass, params);
      Eigen::MatrixX2d agents(2, 2);
      agents << r0 * 1.001, 0.0, -r0 * 1.001, 0.0;
      ASSERT_TRUE(dynamics.Reset(BalancedBars(mass, 0.2 * mass.total(), 2), agents).ok());
      dynamics.HoldBars(true);
      double previous = 1e300;
      for (int s = 0; s < 200; ++s) {
        dynamics.Step(dt);
        const double distance = AnnulusDistance(dynamics.agents().row(0).transpose(), dynamics.Centroid(0), r0);
        ASSERT_LE(distance, previous * (1 + 1e-9) + 1e-9) << "dt " << dt << " step " << s;
        previous = distance;
        ASSERT_GE(dynamics.agents().row(0).norm(), r0 * (1 - 1e-12));
      }
      EXPECT_LT(previous, 1e-6) << "dt " << dt;
    }
  }
}

TEST(SectorDynamics, BarrierKeepsEuclideanAgentsOffTheInnerDisk) {
  const CoverageModel model =
      *CoverageModel::Create(testing::ConcentricMap(), testing::MustDensity(R"({"type": "uniform"})"));
  SectorParams params;
  params.metric = SectorMetric::kEuclideanBarrier;
  SectorDynamics dynamics(model.mass(), params);
  const double r0 = model.mass().inner_radius();
  Eigen::MatrixX2d agents(2, 2);
  agents << 0.0, 0.8, 0.0, -0.8;
  ASSERT_TRUE(dynamics.Reset({0.0, M_PI}, agents).ok());
  for (int s = 0; s < 4000; ++s) {
    dynamics.Step(0.05);
    for (int i = 0; i < 2; ++i) ASSERT_GE(dynamics.agents().row(i).norm(), r0 * (1 - 1e-9));
  }
  for (int i = 0; i < 2; ++i) EXPECT_NEAR(dynamics.agents().row(i).norm(), r0, 1e-3);
}

TEST(SectorDynamics, IsDeterministic) {
  const PushedMass& mass = testing::YardMixtureModel().mass();
  auto run = [&] {
    SectorDynamics d(mass, {});
    const SectorStart start = SortAgents(DepotPositions(mass.inner_radius(), 6));
    EXPECT_TRUE(d.Reset(start.bars, start.agents).ok());
    for (int s = 0; s < 300; ++s) d.Step(0.05);
    return std::make_pair(d.bars(), Eigen::MatrixX2d(d.agents()));
  };
  EXPECT_EQ(run(), run());
}

}  // namespace
}  // namespace covplan
