#include "covplan/coverage/planner.h"

#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "testing/maps.h"
#include "testing/regions.h"

namespace covplan {
namespace {

const CoverageModel& YardModel() {
  static const CoverageModel model = *CoverageModel::Create(
      testing::YardMap(), testing::Yard(), testing::MustDensity(testing::YardMixtureJson()));
  return model;
}

CoveragePlan MustPlan(const CoverageModel& model, const PlanOptions& options) {
  absl::StatusOr<CoveragePlan> plan = PlanCoverage(model, options);
  EXPECT_TRUE(plan.ok()) << plan.status();
  return std::move(*plan);
}

PlanOptions With(Strategy strategy) {
  PlanOptions o;
  o.strategy = strategy;
  return o;
}

// Every recorded point, every final position, inside the real region (closed), off the obstacle.
// The preimage of the ray at `angle`, crossing by crossing, from every mesh edge: what the
// planner's angular edge index must reproduce.
int CrossingsByAllEdges(const AnnulusMap& map, double angle) {
  const Eigen::MatrixX2d& image = map.AnnulusVertices();
  const TriMesh mesh = map.WorldMesh();
  const Eigen::Vector2d u(std::cos(angle), std::sin(angle));
  std::vector<double> radii;
  std::set<std::pair<int, int>> seen;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = std::min(mesh.F(f, k), mesh.F(f, (k + 1) % 3)), b = std::max(mesh.F(f, k), mesh.F(f, (k + 1) % 3));
      if (!seen.insert({a, b}).second) continue;
      const Eigen::Vector2d pa = image.row(a), pb = image.row(b);
      const double ca = Cross(u, pa), cb = Cross(u, pb);
      if (std::abs(ca) <= 1e-14 && pa.dot(u) > 0) radii.push_back(pa.dot(u));
      if (std::abs(cb) <= 1e-14 && pb.dot(u) > 0) radii.push_back(pb.dot(u));
      if ((ca < -1e-14 && cb > 1e-14) || (ca > 1e-14 && cb < -1e-14)) {
        const Eigen::Vector2d p = pa + ca / (ca - cb) * (pb - pa);
        if (p.dot(u) > 0) radii.push_back(p.dot(u));
      }
    }
  }
  std::sort(radii.begin(), radii.end());
  int distinct = 0;
  double last = -1;
  for (double r : radii) {
    if (r - last > 1e-12) ++distinct;
    last = r;
  }
  return distinct;
}

TEST(CoverageModelTest, BarPolylinesFromTheEdgeIndexMatchEveryEdge) {
  const CoverageModel& model = YardModel();
  std::vector<double> angles;
  for (int k = 0; k < 1024; k += 37) angles.push_back(2 * M_PI * k / 1024);  // bin boundaries
  for (int k = 0; k < 40; ++k) angles.push_back(0.1 + 0.157 * k);           // and in between
  for (double angle : angles) {
    const Eigen::MatrixX2d line = model.BarPolyline(angle);
    EXPECT_EQ(line.rows(), CrossingsByAllEdges(model.map(), angle)) << "angle " << angle;
  }
}

void ExpectInsideRegion(const CoverageModel& model, const CoveragePlan& plan) {
  const PolygonPaths& domain = model.paths();
  for (size_t i = 0; i < plan.paths.size(); ++i) {
    for (Eigen::Index k = 0; k < plan.paths[i].rows(); ++k) {
      ASSERT_TRUE(domain.Contains(plan.paths[i].row(k).transpose())) << "agent " << i << " point " << k;
    }
  }
  for (Eigen::Index i = 0; i < plan.positions.rows(); ++i) EXPECT_TRUE(domain.Contains(plan.positions.row(i).transpose()));
  for (Eigen::Index i = 0; i < plan.centroids.rows(); ++i) EXPECT_TRUE(domain.Contains(plan.centroids.row(i).transpose()));
}

TEST(Planner, SectorialWithThePaperParametersBalancesAndStaysInside) {
  const CoverageModel& model = YardModel();
  const CoveragePlan plan = MustPlan(model, {});
  EXPECT_EQ(plan.agents, 4);
  EXPECT_LT(plan.imbalance, 1e-4);
  ASSERT_EQ(plan.workloads.size(), 4);
  EXPECT_NEAR(plan.workloads.sum(), plan.total_mass, 1e-12 * plan.total_mass);
  EXPECT_NEAR(plan.total_mass, model.mass().total(), 0);
  EXPECT_NEAR((plan.workloads.maxCoeff() - plan.workloads.minCoeff()) / plan.workloads.mean(), plan.imbalance, 1e-15);
  ASSERT_TRUE(plan.converged_at.has_value());
  EXPECT_GT(*plan.converged_at, 0);
  ASSERT_TRUE(plan.k_best.has_value());
  ASSERT_EQ(plan.search.size(), 30u);
  double best = 1e300;
  for (const SearchRecord& r : plan.search) best = std::min(best, r.cost_world);
  EXPECT_EQ(plan.search[*plan.k_best - 1].cost_world, best);
  EXPECT_EQ(plan.collisions, 0);
  ASSERT_TRUE(plan.cost_mapped.has_value());
  EXPECT_GT(plan.cost_world, 0);
  ExpectInsideRegion(model, plan);
  for (int i = 0; i < 4; ++i) {
    EXPECT_GT(plan.path_lengths[i], 0);
    EXPECT_GE(plan.paths[i].rows(), 2);
    // The path starts at the start and ends where the agent is.
    EXPECT_TRUE(plan.paths[i].bottomRows(1).isApprox(plan.positions.row(i)));
  }
}

TEST(Planner, BarsRunFromTheObstacleToTheOuterBoundary) {
  const CoverageModel& model = YardModel();
  const CoveragePlan plan = MustPlan(model, {});
  ASSERT_EQ(plan.bars.size(), 4u);
  const Region& region = model.domain();
  const double tolerance = 1e-6 * BoundingDiagonal(region.outer);
  for (const PlanBar& bar : plan.bars) {
    ASSERT_GE(bar.polyline.rows(), 3);
    EXPECT_LT(DistanceToRing(region.hole, bar.polyline.row(0).transpose()), tolerance);
    EXPECT_LT(DistanceToRing(region.outer, bar.polyline.bottomRows(1).transpose()), tolerance);
    for (Eigen::Index k = 0; k < bar.polyline.rows(); ++k) {
      EXPECT_TRUE(model.paths().Contains(bar.polyline.row(k).transpose()));
    }
    EXPECT_GE(bar.angle, 0);
    EXPECT_LT(bar.angle, 2 * M_PI);
  }
}

TEST(Planner, AgentsEndAtTheirCentroids) {
  const CoveragePlan plan = MustPlan(YardModel(), {});
  const double diagonal = BoundingDiagonal(YardModel().domain().outer);
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT((plan.positions.row(i) - plan.centroids.row(i)).norm(), 1e-3 * diagonal) << i;
  }
}

TEST(Planner, IsDeterministic) {
  const CoveragePlan a = MustPlan(YardModel(), {});
  const CoveragePlan b = MustPlan(YardModel(), {});
  EXPECT_EQ(a.workloads, b.workloads);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.cost_world, b.cost_world);
  EXPECT_EQ(a.k_best, b.k_best);
  EXPECT_EQ(a.steps, b.steps);
}

TEST(Planner, SectorialCbfBalancesWithoutCollisions) {
  const CoverageModel& model = YardModel();
  const CoveragePlan plan = MustPlan(model, With(Strategy::kSectorialCbf));
  EXPECT_EQ(plan.strategy, Strategy::kSectorialCbf);
  EXPECT_LT(plan.imbalance, 1e-4);
  EXPECT_EQ(plan.collisions, 0);
  ExpectInsideRegion(model, plan);
}

TEST(Planner, VoronoiMappedStaysInsideButDoesNotBalance) {
  const CoverageModel& model = YardModel();
  const CoveragePlan plan = MustPlan(model, With(Strategy::kVoronoiMapped));
  EXPECT_EQ(plan.collisions, 0);
  EXPECT_TRUE(plan.bars.empty());
  EXPECT_FALSE(plan.k_best.has_value());
  EXPECT_NEAR(plan.workloads.sum(), plan.total_mass, 1e-9 * plan.total_mass);
  EXPECT_GT(plan.imbalance, 1e-2);  // Lloyd equalises no workloads
  ExpectInsideRegion(model, plan);
}

TEST(Planner, PlainVoronoiDrivesAgentsIntoTheObstacleAndSaysSo) {
  // Concentric circles, two agents: each Euclidean Voronoi cell is a half annulus whose centre of
  // mass (radius 0.4951) lies in the hole of radius 0.5.
  const Region ring = testing::CircleRegion(1.0, 0.5, 0.0, 256, 128);
  absl::StatusOr<CoverageModel> model =
      CoverageModel::Create(testing::MustMap(ring, 3000), ring, testing::MustDensity(R"({"type": "uniform"})"));
  ASSERT_TRUE(model.ok()) << model.status();
  PlanOptions o = With(Strategy::kVoronoi);
  o.agents = 2;
  Eigen::MatrixX2d start(2, 2);
  start << 0.1, 0.8, -0.1, -0.8;
  o.start = start;
  const CoveragePlan plan = MustPlan(*model, o);
  EXPECT_EQ(plan.collisions, 2);
  EXPECT_FALSE(plan.cost_mapped.has_value());  // agents in the obstacle have no image in Xi
  for (int i = 0; i < 2; ++i) EXPECT_LT(plan.positions.row(i).norm(), 0.5);
  // The sectorial method on the same site keeps them out.
  o.strategy = Strategy::kSectorial;
  o.k_star = 6;
  const CoveragePlan sectorial = MustPlan(*model, o);
  EXPECT_EQ(sectorial.collisions, 0);
  ExpectInsideRegion(*model, sectorial);
}

TEST(Planner, StartPositionsAreTheUsersAndBadOnesAreNamed) {
  const CoverageModel& model = YardModel();
  PlanOptions o;
  o.k_star = 3;
  Eigen::MatrixX2d start(4, 2);
  start << 10, 10, 110, 10, 110, 60, 10, 60;
  o.start = start;
  const CoveragePlan plan = MustPlan(model, o);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(plan.paths[i].row(0).isApprox(start.row(i))) << i;
  ExpectInsideRegion(model, plan);

  start.row(2) << 50, 44;  // inside the building
  o.start = start;
  absl::StatusOr<CoveragePlan> bad = PlanCoverage(model, o);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(bad.status().message().rfind("start[2]", 0), 0u) << bad.status();
  o.start = Eigen::MatrixX2d(3, 2);
  EXPECT_EQ(PlanCoverage(model, o).status().message().rfind("start: has 3 positions for 4 agents", 0), 0u);
}

TEST(Planner, BadOptionsAreNamed) {
  const CoverageModel& model = YardModel();
  auto message = [&](auto&& change) {
    PlanOptions o;
    change(o);
    absl::StatusOr<CoveragePlan> plan = PlanCoverage(model, o);
    EXPECT_EQ(plan.status().code(), absl::StatusCode::kInvalidArgument);
    return std::string(plan.status().message());
  };
  EXPECT_EQ(message([](PlanOptions& o) { o.agents = 0; }).rfind("agents: ", 0), 0u);
  EXPECT_EQ(message([](PlanOptions& o) { o.k_star = 0; }).rfind("k_star: ", 0), 0u);
  EXPECT_EQ(message([](PlanOptions& o) { o.t_eps = -1; }).rfind("t_eps: ", 0), 0u);
  EXPECT_EQ(message([](PlanOptions& o) { o.k_psi = NAN; }).rfind("k_psi: ", 0), 0u);
  EXPECT_EQ(message([](PlanOptions& o) { o.dt = 0.5; }).rfind("dt: 0.5 is above the stability limit", 0), 0u);
  EXPECT_EQ(message([](PlanOptions& o) { o.dt = 1e-9; }).rfind("dt: the run would take", 0), 0u);
  EXPECT_EQ(message([](PlanOptions& o) { o.dt = -1; }).rfind("dt: must be 0 (automatic) or a positive number", 0), 0u);
  EXPECT_EQ(ParseStrategy("lloyd").status().message().rfind("strategy: unknown strategy \"lloyd\"", 0), 0u);
}

TEST(Planner, AutomaticTimeStepFollowsAConcentratedDensity) {
  // One narrow bump: its angular density in Xi is too steep for dt = 0.05 with k_psi = 0.03.
  const CoverageModel model = *CoverageModel::Create(
      testing::YardMap(), testing::Yard(),
      testing::MustDensity(R"({"type": "gaussian_mixture", "floor": 0.01, "components": [
          {"weight": 3000, "mean": [20, 55], "covariance": [[9, 0], [0, 6]]}]})"));
  PlanOptions o;
  o.k_star = 4;
  const CoveragePlan plan = MustPlan(model, o);
  EXPECT_LT(plan.dt, kDefaultDt);
  EXPECT_GT(plan.dt, 0);
  EXPECT_LT(plan.imbalance, 1e-4);
  o.dt = kDefaultDt;  // asked for explicitly: refused, with the limit
  EXPECT_EQ(PlanCoverage(model, o).status().message().rfind("dt: 0.05 is above the stability limit", 0), 0u);
}

TEST(Planner, InvariantUnderRotationScaleAndTranslationOfTheSite) {
  // The same site turned, scaled by 10 and moved: the same partition shares and cost x 100.
  const Region yard = testing::Yard();
  const Region moved = testing::Transformed(yard, 0.7, 10.0, {5000, -2000});
  const Density uniform = testing::MustDensity(R"({"type": "uniform"})");
  const CoverageModel a = *CoverageModel::Create(testing::YardMap(), yard, uniform);
  const CoverageModel b = *CoverageModel::Create(testing::MustMap(moved, 3000), moved, uniform);
  PlanOptions o;
  o.k_star = 10;
  const CoveragePlan pa = MustPlan(a, o), pb = MustPlan(b, o);
  EXPECT_NEAR(pb.total_mass, 100 * pa.total_mass, 1e-9 * pb.total_mass);
  EXPECT_NEAR(pb.cost_world, 100 * pa.cost_world, 2e-3 * pb.cost_world);
  EXPECT_LT(pb.imbalance, 1e-4);
}

}  // namespace
}  // namespace covplan
