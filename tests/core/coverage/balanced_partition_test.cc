#include "covplan/coverage/balanced_partition.h"

#include <cmath>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "covplan/coverage/coverage_model.h"
#include "testing/maps.h"
#include "testing/regions.h"

namespace covplan {
namespace {

// A seeded random mixture over the yard: 1 to 5 components of sigma_min to 15 m, with or without a
// floor.
std::string RandomMixture(std::mt19937& rng, double sigma_min) {
  std::uniform_real_distribution<double> x(5, 125), y(5, 75), sigma(sigma_min, 15), weight(100, 5000), u(0, 1);
  std::ostringstream json;
  const int k = 1 + static_cast<int>(u(rng) * 5);
  json << R"({"type": "gaussian_mixture", "floor": )" << (u(rng) < 0.5 ? 0.0 : 0.05) << R"(, "components": [)";
  for (int i = 0; i < k; ++i) {
    const double sx = sigma(rng), sy = sigma(rng), rho = 0.8 * (u(rng) - 0.5);
    json << (i ? ", " : "") << R"({"weight": )" << weight(rng) << R"(, "mean": [)" << x(rng) << ", " << y(rng)
         << R"(], "covariance": [[)" << sx * sx << ", " << rho * sx * sy << "], [" << rho * sx * sy << ", " << sy * sy
         << "]]}";
  }
  json << "]}";
  return json.str();
}

// Equal to 1e-12 of M / N for every N to 256 on mixtures of components 3 m wide or more. What bounds
// it is the bars' own precision: an angle's last place (up to 8.9e-16 rad below 2 pi) at the
// angular density omega is a mass of omega x 8.9e-16, and a sector has two bars; narrower
// components make omega larger, and there the error stays within that.
TEST(BalancedBars, EveryWorkloadIsEqualToTheLastDigits) {
  std::mt19937 rng(20261216);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 9; ++trial) {
    const bool narrow = trial >= 6;  // components down to 1 m: held to the angle's precision
    const std::string json = RandomMixture(rng, narrow ? 1.0 : 3.0);
    const std::shared_ptr<const CoverageModel> model = testing::MustModel(testing::YardMap(), testing::Yard(), json);
    const PushedMass& mass = model->mass();
    for (int n : {1, 2, 3, 4, 7, 16, 33, 64, 128, 256}) {
      const std::vector<double> bars = BalancedBars(mass, u(rng) * mass.total(), n);
      ASSERT_EQ(static_cast<int>(bars.size()), n);
      double worst = 0, omega = 0;
      for (int i = 0; i < n; ++i) {
        const double end = i + 1 < n ? bars[i + 1] : bars[0] + 2 * M_PI;
        if (i > 0) {
          ASSERT_GT(bars[i], bars[i - 1]);
        }
        worst = std::max(worst, std::abs(mass.Sector(bars[i], end) * n / mass.total() - 1));
        const double h = 1e-7;  // the angular density right at the bar
        omega = std::max(omega, (mass.Unwrapped(bars[i] + h) - mass.Unwrapped(bars[i] - h)) / (2 * h));
      }
      const double last_place = 2 * omega * 8.9e-16 * n / mass.total();
      EXPECT_LT(worst, std::max(1e-12, last_place)) << "N = " << n << ", " << json;
      if (!narrow) {
        EXPECT_LT(worst, 1e-12) << "N = " << n << ", " << json;
      }
    }
  }
}

TEST(BalancedBars, ANarrowPeakIsSplitInOrderWithNoNegativeSector) {
  const std::shared_ptr<const CoverageModel> model = testing::MustModel(
      testing::CaseStudyMap(), testing::CaseStudy(),
      R"({"type": "gaussian_mixture", "components": [{"weight": 1, "mean": [30, 30], "covariance": [[0.004, 0], [0, 0.004]]}]})");
  const PushedMass& mass = model->mass();
  for (int n : {2, 4, 16, 64}) {
    for (double c0 : {0.0, 0.3, 0.77}) {
      const std::vector<double> bars = BalancedBars(mass, c0 * mass.total() / n, n);
      for (int i = 0; i < n; ++i) {
        if (i > 0) {
          ASSERT_GT(bars[i], bars[i - 1]);
        }
        const double w = mass.Sector(bars[i], i + 1 < n ? bars[i + 1] : bars[0] + 2 * M_PI);
        EXPECT_GT(w, 0);
        EXPECT_NEAR(w, mass.total() / n, 1e-9 * mass.total()) << "N = " << n;
      }
    }
  }
}

}  // namespace
}  // namespace covplan
