#include "covplan/coverage/bar_dynamics.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "covplan/coverage/coverage_model.h"
#include "testing/maps.h"
#include "testing/regions.h"

namespace covplan {
namespace {

// Bars half-way between agents of a depot in a short row: nearly all the work in one sector.
std::vector<double> DepotBars(int n) {
  std::vector<double> bars(n);
  for (int i = 0; i < n; ++i) bars[i] = 0.01 * i;
  return bars;
}

void ExpectOrderedAndPositive(const BarDynamics& d, double total) {
  for (int i = 1; i < d.size(); ++i) ASSERT_GT(d.bars()[i], d.bars()[i - 1]);
  ASSERT_LT(d.bars().back(), d.bars()[0] + 2 * M_PI);
  const Eigen::VectorXd m = d.Workloads();
  ASSERT_GE(m.minCoeff(), -1e-12 * total);
  ASSERT_NEAR(m.sum(), total, 1e-12 * total);
}

TEST(CyclicTridiagonal, MatchesADenseSolve) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int n : {1, 2, 3, 4, 7, 64}) {
    Eigen::VectorXd a(n), b(n), c(n), d(n);
    for (int i = 0; i < n; ++i) a[i] = u(rng), c[i] = u(rng), b[i] = 3 + u(rng), d[i] = u(rng);
    Eigen::MatrixXd m = Eigen::MatrixXd::Zero(n, n);
    for (int i = 0; i < n; ++i) {
      m(i, i) += b[i];
      m(i, (i + n - 1) % n) += a[i];
      m(i, (i + 1) % n) += c[i];
    }
    const Eigen::VectorXd x = SolveCyclicTridiagonal(a, b, c, d);
    EXPECT_LT((m * x - d).norm(), 1e-12) << "n = " << n;
  }
}

TEST(BarDynamics, NormalisedLawSettlesInTheSameTimeForEveryFleetSize) {
  const PushedMass& mass = testing::YardMixtureModel().mass();
  std::vector<double> settled;
  for (int n : {4, 16, 64, 256}) {
    BarDynamics d(mass, BarLaw::kNormalized, 0.03);
    ASSERT_TRUE(d.Reset(DepotBars(n)).ok());
    double t = 0;
    while (d.Imbalance() > 1e-3 && t < 100) {
      d.Step(0.05);
      t += 0.05;
      ExpectOrderedAndPositive(d, mass.total());
    }
    settled.push_back(t);
  }
  // From all the work in one sector to imbalance 1e-3: the same few time units for 4 to 256.
  for (double t : settled) EXPECT_LT(t, 15.0);
  EXPECT_LT(*std::max_element(settled.begin(), settled.end()) / *std::min_element(settled.begin(), settled.end()), 2.0);
}

TEST(BarDynamics, HugeStepsCannotBreakTheOrderOrMakeANegativeWorkload) {
  // A concentrated density (no floor) and steps far above any explicit stability limit.
  const std::shared_ptr<const CoverageModel> model = testing::MustModel(
      testing::YardMap(), testing::Yard(),
      R"({"type": "gaussian_mixture", "components": [{"weight": 1, "mean": [20, 55], "covariance": [[0.05, 0], [0, 0.05]]}]})");
  for (BarLaw law : {BarLaw::kNormalized, BarLaw::kPaper}) {
    BarDynamics d(model->mass(), law, 0.03);
    ASSERT_TRUE(d.Reset(DepotBars(8)).ok());
    for (double dt : {0.05, 1.0, 50.0, 1e4}) {
      for (int s = 0; s < 20; ++s) {
        d.Step(dt);
        ExpectOrderedAndPositive(d, model->mass().total());
      }
    }
    if (law == BarLaw::kNormalized) {
      EXPECT_LT(d.Imbalance(), 1e-9);
    }
  }
}

TEST(BarDynamics, APinnedBarHolds) {
  const PushedMass& mass = testing::YardMixtureModel().mass();
  for (BarLaw law : {BarLaw::kNormalized, BarLaw::kPaper}) {
    BarDynamics d(mass, law, 0.03);
    ASSERT_TRUE(d.Reset({0.1, 1.0, 2.0, 4.0}).ok());
    d.Pin(2, 2.5);
    EXPECT_EQ(d.bars()[2], 2.5);
    for (int s = 0; s < 800; ++s) d.Step(0.05);
    EXPECT_EQ(d.bars()[2], 2.5);
    EXPECT_LT(d.Imbalance(), law == BarLaw::kNormalized ? 1e-9 : 0.5);
  }
}

TEST(BarDynamics, RefusesBarsOutOfOrder) {
  BarDynamics d(testing::YardMixtureModel().mass(), BarLaw::kNormalized, 0.03);
  EXPECT_EQ(d.Reset({0.0, 2.0, 1.0}).message(), "bars[2]: not increasing");
  EXPECT_EQ(d.Reset({0.0, 1.0, 7.0}).message(), "bars: span more than one turn");
  EXPECT_FALSE(d.Reset({}).ok());
}

}  // namespace
}  // namespace covplan
