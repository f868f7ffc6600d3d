#include "covplan/density/density.h"

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/LU>

namespace covplan {
namespace {

// A structured mesh of the rectangle [x0, x1] x [y0, y1]: n x n cells, two triangles each.
TriMesh GridMesh(double x0, double y0, double x1, double y1, int n) {
  TriMesh mesh;
  mesh.V.resize((n + 1) * (n + 1), 2);
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) {
      mesh.V.row(i * (n + 1) + j) << x0 + (x1 - x0) * j / n, y0 + (y1 - y0) * i / n;
    }
  }
  mesh.F.resize(2 * n * n, 3);
  int f = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j, b = a + 1, c = a + n + 1, d = c + 1;
      mesh.F.row(f++) << a, b, d;
      mesh.F.row(f++) << a, d, c;
    }
  }
  return mesh;
}

Density MustDensity(const std::string& json) {
  absl::StatusOr<DensityModel> model = ParseDensityJson(json);
  EXPECT_TRUE(model.ok()) << model.status();
  absl::StatusOr<Density> density = Density::Create(*model);
  EXPECT_TRUE(density.ok()) << density.status();
  return *density;
}

TEST(Density, UniformMassIsTheAreaExactly) {
  const Density density = MustDensity(R"({"type": "uniform"})");
  const absl::StatusOr<Eigen::VectorXd> mass = density.TriangleMasses(GridMesh(-3, 1, 5, 4, 17));
  ASSERT_TRUE(mass.ok()) << mass.status();
  EXPECT_NEAR(mass->sum(), 8.0 * 3.0, 1e-12 * 24);
  EXPECT_DOUBLE_EQ(density.Evaluate({100, -100}), 1.0);
}

TEST(Density, GaussianMixtureEvaluatesTheNormalDensityPlusTheFloor) {
  const Density density = MustDensity(R"({"type": "gaussian_mixture", "floor": 0.25, "components": [
      {"weight": 3, "mean": [1, 2], "covariance": [[2, 0.5], [0.5, 1]]}]})");
  const Eigen::Matrix2d cov{{2, 0.5}, {0.5, 1}};
  const Eigen::Vector2d x(1.7, 1.1), d = x - Eigen::Vector2d(1, 2);
  const double expected =
      0.25 + 3 * std::exp(-0.5 * d.dot(cov.inverse() * d)) / (2 * M_PI * std::sqrt(cov.determinant()));
  EXPECT_NEAR(density.Evaluate(x), expected, 1e-15);
}

TEST(Density, GaussianMassOverAWideSquareIsItsWeight) {
  const Density density = MustDensity(R"({"type": "gaussian_mixture", "components": [
      {"weight": 5, "mean": [0.3, -0.2], "covariance": [[1, 0.3], [0.3, 0.5]]}]})");
  // +-12 standard deviations: the tail outside is below 1e-30.
  const absl::StatusOr<Eigen::VectorXd> mass = density.TriangleMasses(GridMesh(-12, -12, 12, 12, 240));
  ASSERT_TRUE(mass.ok()) << mass.status();
  EXPECT_NEAR(mass->sum(), 5.0, 1e-6);
}

TEST(Density, RasterIsBilinearAndExactForALinearField) {
  // Values of f(x, y) = 1 + 2x + 3y on a 5 x 4 grid over [0, 4] x [0, 3]: bilinear reproduces f,
  // and the degree-5 rule integrates it exactly on any triangle, cell lines or not.
  std::string values;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 5; ++j) values += (values.empty() ? "" : ", ") + std::to_string(1 + 2 * j + 3 * i);
  }
  const Density density = MustDensity(R"({"type": "raster", "bounds": [0, 0, 4, 3], "width": 5, "height": 4,
                                          "values": [)" +
                                      values + "]}");
  EXPECT_NEAR(density.Evaluate({2.5, 1.25}), 1 + 5 + 3.75, 1e-12);
  EXPECT_EQ(density.Evaluate({4.5, 1}), 0.0);  // outside the bounds
  EXPECT_EQ(density.Evaluate({1, -0.1}), 0.0);
  const absl::StatusOr<Eigen::VectorXd> mass = density.TriangleMasses(GridMesh(0.3, 0.2, 3.7, 2.9, 7));
  ASSERT_TRUE(mass.ok()) << mass.status();
  // Integral of 1 + 2x + 3y over [0.3, 3.7] x [0.2, 2.9].
  const double w = 3.4, h = 2.7, cx = 2.0, cy = 1.55;
  EXPECT_NEAR(mass->sum(), w * h * (1 + 2 * cx + 3 * cy), 1e-11);
}

TEST(Density, JsonRoundTripsEveryModel) {
  for (const std::string json : {R"({"type": "uniform"})",
                                 R"({"type": "gaussian_mixture", "floor": 0.5, "components": [
                                     {"weight": 2, "mean": [3, 4], "covariance": [[1, 0], [0, 2]]},
                                     {"weight": 1, "mean": [-1, 0], "covariance": [[0.5, 0.1], [0.1, 0.5]]}]})",
                                 R"({"type": "raster", "bounds": [0, 0, 1, 1], "width": 2, "height": 2,
                                     "values": [1, 2, 3, 4]})"}) {
    const Density a = MustDensity(json);
    const Density b = MustDensity(DensityToJson(a.model()));
    EXPECT_STREQ(DensityTypeName(a.model()), DensityTypeName(b.model()));
    for (const Eigen::Vector2d& p : {Eigen::Vector2d(0.3, 0.4), Eigen::Vector2d(2.5, 3.5)}) {
      EXPECT_EQ(a.Evaluate(p), b.Evaluate(p)) << json;
    }
  }
}

struct BadDensity {
  std::string json;
  std::string message;  // the start of the expected error
};

TEST(Density, EachBadDensityGetsItsOwnMessageNamingTheField) {
  const std::vector<BadDensity> cases = {
      {"{not json", "density: is not valid JSON (parse error at line 1, column 3"},
      {R"([1, 2])", "density: must be a JSON object"},
      {R"({})", "density.type: missing"},
      {R"({"type": "fog"})", "density.type: unknown type \"fog\""},
      {R"({"type": "gaussian_mixture"})", "density.components: missing"},
      {R"({"type": "gaussian_mixture", "components": []})", "density.components: must be a non-empty array"},
      {R"({"type": "gaussian_mixture", "components": [{"weight": -1, "mean": [0, 0], "covariance": [[1, 0], [0, 1]]}]})",
       "density.components[0].weight: is negative"},
      {R"({"type": "gaussian_mixture", "components": [{"weight": 1e999, "mean": [0, 0], "covariance": [[1, 0], [0, 1]]}]})",
       "density: is not valid JSON (number overflow parsing '1e999')"},
      {R"({"type": "gaussian_mixture", "components": [{"weight": 1, "mean": [0, 0], "covariance": [[1, 0], [0, 1]]},
                                                       {"weight": 1, "mean": [0, 0], "covariance": [[1, 2], [2, 1]]}]})",
       "density.components[1].covariance: is not positive definite"},
      {R"({"type": "gaussian_mixture", "components": [{"weight": 1, "mean": [0, 0], "covariance": [[1, 0.2], [0.1, 1]]}]})",
       "density.components[0].covariance: is not symmetric"},
      {R"({"type": "gaussian_mixture", "components": [{"weight": 1, "mean": [0], "covariance": [[1, 0], [0, 1]]}]})",
       "density.components[0].mean: must be an array of 2 numbers"},
      {R"({"type": "gaussian_mixture", "floor": -0.5, "components": [{"weight": 1, "mean": [0, 0], "covariance": [[1, 0], [0, 1]]}]})",
       "density.floor: is negative"},
      {R"({"type": "raster", "bounds": [0, 0, 1, 1], "width": 2, "height": 2, "values": [1, 2, 3]})",
       "density.values: has 3 entries"},
      {R"({"type": "raster", "bounds": [0, 0, 1, 1], "width": 2, "height": 2, "values": [1, -2, 3, 4]})",
       "density.values[1]: is negative"},
      {R"({"type": "raster", "bounds": [0, 0, 1, 1], "width": 2, "height": 2, "values": [1, 2, null, 4]})",
       "density.values[2]: must be a number"},
      {R"({"type": "raster", "bounds": [1, 0, 0, 1], "width": 2, "height": 2, "values": [1, 2, 3, 4]})",
       "density.bounds: must have xmax > xmin"},
      {R"({"type": "raster", "bounds": [0, 0, 1, 1], "width": 1, "height": 2, "values": [1, 2]})", "density.width"},
  };
  std::set<std::string> messages;
  for (const BadDensity& c : cases) {
    const absl::StatusOr<DensityModel> model = ParseDensityJson(c.json);
    ASSERT_FALSE(model.ok()) << c.json;
    EXPECT_EQ(model.status().code(), absl::StatusCode::kInvalidArgument);
    const std::string message(model.status().message());
    EXPECT_EQ(message.rfind(c.message, 0), 0u) << "got: " << message << "\nwanted: " << c.message;
    messages.insert(message);
  }
  EXPECT_EQ(messages.size(), cases.size());
}

TEST(Density, ValidationCatchesNanAndInfinityInModelsBuiltInCode) {
  RasterDensity raster;
  raster.bounds << 0, 0, 1, 1;
  raster.width = raster.height = 2;
  raster.values = {1, 2, std::nan(""), 4};
  EXPECT_EQ(ValidateDensity(raster).message(), "density.values[2]: is NaN");
  raster.values[2] = INFINITY;
  EXPECT_EQ(ValidateDensity(raster).message(), "density.values[2]: is infinite");
  GaussianMixtureDensity mixture;
  mixture.components.push_back({1.0, Eigen::Vector2d(NAN, 0), Eigen::Matrix2d::Identity()});
  EXPECT_EQ(ValidateDensity(mixture).message(), "density.components[0].mean: has a NaN or infinite coordinate");
  EXPECT_FALSE(Density::Create(mixture).ok());
}

TEST(Density, RasterBoundsThatMissTheRegionAreNamed) {
  const Density density = MustDensity(R"({"type": "raster", "bounds": [10, 10, 11, 11], "width": 2, "height": 2,
                                          "values": [1, 1, 1, 1]})");
  const absl::StatusOr<Eigen::VectorXd> mass = density.TriangleMasses(GridMesh(0, 0, 1, 1, 4));
  ASSERT_FALSE(mass.ok());
  EXPECT_EQ(mass.status().message().rfind("density.bounds: [10, 10, 11, 11] miss the region", 0), 0u) << mass.status();
}

TEST(Density, ZeroTotalMassOnTheRegionIsRefused) {
  // Non-zero only outside the region: the raster's support lies right of x = 2.
  const Density density = MustDensity(R"({"type": "raster", "bounds": [0, 0, 4, 1], "width": 5, "height": 2,
                                          "values": [0, 0, 0, 1, 1, 0, 0, 0, 1, 1]})");
  const absl::StatusOr<Eigen::VectorXd> mass = density.TriangleMasses(GridMesh(0, 0, 2, 1, 4));
  ASSERT_FALSE(mass.ok());
  EXPECT_EQ(mass.status().message(), "density: total mass on the region is zero (the density vanishes there)");
  const Density none = MustDensity(R"({"type": "gaussian_mixture", "components": [
      {"weight": 0, "mean": [0, 0], "covariance": [[1, 0], [0, 1]]}]})");
  EXPECT_FALSE(none.TriangleMasses(GridMesh(0, 0, 2, 1, 4)).ok());
}

}  // namespace
}  // namespace covplan
