#include "covplan/coverage/sector_cost.h"

#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "covplan/coverage/balanced_partition.h"
#include "covplan/coverage/coverage_model.h"
#include "covplan/coverage/length_metric.h"
#include "testing/maps.h"
#include "testing/regions.h"

namespace covplan {
namespace {

TEST(SectorCost, GradientAndHessianMatchFiniteDifferences) {
  const PushedMass& mass = testing::YardMixtureModel().mass();
  SectorQuadrature q(mass);
  q.Update({0.2, 1.5, 3.0, 5.0});
  const double r0 = mass.inner_radius(), h = 1e-6;
  // Points over their sector (narrower than pi): no node of it lies opposite, where d has a kink.
  for (int i = 0; i < 4; ++i) {
    const double a = q.bars()[i], b = q.SectorEnd(i);
    for (double radius : {r0 * 1.05, std::sqrt(r0), 0.9}) {
      for (double angle : {a + 0.2 * (b - a), a + 0.5 * (b - a), a + 0.9 * (b - a)}) {
        const Eigen::Vector2d p(radius * std::cos(angle), radius * std::sin(angle));
        const SectorCost c = EvaluateSectorCost(q, i, p, SectorMetric::kLength);
        Eigen::Vector2d grad;
        Eigen::Matrix2d hess;
        for (int k = 0; k < 2; ++k) {
          const Eigen::Vector2d e = h * Eigen::Vector2d::Unit(k);
          const SectorCost plus = EvaluateSectorCost(q, i, p + e, SectorMetric::kLength);
          const SectorCost minus = EvaluateSectorCost(q, i, p - e, SectorMetric::kLength);
          grad[k] = (plus.value - minus.value) / (2 * h);
          hess.col(k) = (plus.gradient - minus.gradient) / (2 * h);
        }
        const double scale = c.gradient.norm() + c.mass;
        EXPECT_LT((grad - c.gradient).norm(), 1e-5 * scale) << i << " " << radius << " " << angle;
        // Nodes crossing from in sight to behind the disk make the Hessian jump: compare loosely.
        EXPECT_LT((hess - c.hessian).norm(), 2e-2 * c.hessian.norm() + 1e-3 * c.mass)
            << i << " " << radius << " " << angle;
      }
    }
  }
}

// The centroid is the lowest point of the sector's cost: no point of a dense polar grid over the
// whole annulus is lower, for sectors from narrow to the whole turn.
TEST(SectorCentroid, IsTheGlobalMinimiser) {
  const PushedMass& mass = testing::YardMixtureModel().mass();
  const double r0 = mass.inner_radius();
  for (int n : {1, 2, 3, 5}) {
    for (double c0 : {0.1, 0.55}) {
      SectorQuadrature q(mass);
      q.Update(BalancedBars(mass, c0 * mass.total(), n));
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector2d c = SectorCentroid(q, i, SectorMetric::kLength, nullptr);
        const double best = EvaluateSectorCost(q, i, c, SectorMetric::kLength, false).value;
        double lowest = 1e300;
        for (int a = 0; a < 240; ++a) {
          for (int r = 0; r <= 12; ++r) {
            const double radius = r0 + (1 - r0) * r / 12, angle = 2 * M_PI * a / 240;
            const Eigen::Vector2d p(radius * std::cos(angle), radius * std::sin(angle));
            lowest = std::min(lowest, EvaluateSectorCost(q, i, p, SectorMetric::kLength, false).value);
          }
        }
        EXPECT_LE(best, lowest * (1 + 1e-9)) << "N = " << n << ", sector " << i;
      }
    }
  }
}

TEST(SectorCentroid, EuclideanCentroidOfAWideSectorFallsInTheHoleTheGeodesicOneDoesNot) {
  // Uniform density on concentric circles 0.5 <= |x| <= 1: the half annulus from 0 to pi has its
  // centre of mass at 4 (1 - r0^3) / (3 pi (1 - r0^2)) = 0.4951 on the y axis, inside the hole.
  const CoverageModel model =
      *CoverageModel::Create(testing::ConcentricMap(), testing::MustDensity(R"({"type": "uniform"})"));
  SectorQuadrature q(model.mass());
  q.Update({0.0, M_PI});
  const double r0 = model.mass().inner_radius();
  const double expected = 4 * (1 - r0 * r0 * r0) / (3 * M_PI * (1 - r0 * r0));
  const Eigen::Vector2d euclid = SectorCentroid(q, 0, SectorMetric::kEuclideanBarrier, nullptr);
  EXPECT_NEAR(euclid.norm(), expected, 2e-3);
  EXPECT_LT(euclid.norm(), r0);
  EXPECT_NEAR(std::atan2(euclid.y(), euclid.x()), M_PI / 2, 1e-3);
  const Eigen::Vector2d geodesic = SectorCentroid(q, 0, SectorMetric::kLength, nullptr);
  EXPECT_GE(geodesic.norm(), r0 * (1 - 1e-12));
  EXPECT_NEAR(std::atan2(geodesic.y(), geodesic.x()), M_PI / 2, 1e-3);
}

TEST(PositivePart, RaisesOnlyTheNegativeEigenvalues) {
  Eigen::Matrix2d h;
  h << 1, 2, 2, 1;  // eigenvalues 3 and -1
  const Eigen::Matrix2d p = PositivePart(h, 0.5);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(p);
  EXPECT_NEAR(eig.eigenvalues()[0], 0.5, 1e-12);
  EXPECT_NEAR(eig.eigenvalues()[1], 3, 1e-12);
  EXPECT_TRUE(PositivePart(Eigen::Matrix2d::Identity(), 0.5).isApprox(Eigen::Matrix2d::Identity()));
}

}  // namespace
}  // namespace covplan
