#include "covplan/coverage/planner.h"

#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "covplan/coverage/coverage_cost.h"
#include "covplan/coverage/length_metric.h"
#include "covplan/coverage/sector_cost.h"
#include "covplan/coverage/sector_quadrature.h"
#include "testing/maps.h"
#include "testing/regions.h"
#include "testing/world_integration.h"

namespace covplan {
namespace {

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
  const CoverageModel& model = testing::YardMixtureModel();
  std::vector<double> angles;
  for (int k = 0; k < 1024; k += 37) angles.push_back(2 * M_PI * k / 1024);  // bin boundaries
  for (int k = 0; k < 40; ++k) angles.push_back(0.1 + 0.157 * k);            // and in between
  for (double angle : angles) {
    const std::vector<Eigen::MatrixX2d> pieces = model.BarPieces(angle);
    ASSERT_EQ(pieces.size(), 1u) << "angle " << angle;
    const Eigen::MatrixX2d& line = pieces.front();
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
  for (Eigen::Index i = 0; i < plan.positions.rows(); ++i)
    EXPECT_TRUE(domain.Contains(plan.positions.row(i).transpose()));
  for (Eigen::Index i = 0; i < plan.centroids.rows(); ++i)
    EXPECT_TRUE(domain.Contains(plan.centroids.row(i).transpose()));
}

TEST(Planner, SectorialWithThePaperParametersBalancesAndStaysInside) {
  const CoverageModel& model = testing::YardMixtureModel();
  const CoveragePlan plan = MustPlan(model, {});
  EXPECT_EQ(plan.agents, 4);
  EXPECT_LT(plan.imbalance, 1e-12);
  EXPECT_TRUE(plan.balanced);
  ASSERT_EQ(plan.workloads.size(), 4);
  EXPECT_NEAR(plan.workloads.sum(), plan.total_mass, 1e-12 * plan.total_mass);
  EXPECT_NEAR(plan.total_mass, model.mass().total(), 0);
  EXPECT_NEAR((plan.workloads.maxCoeff() - plan.workloads.minCoeff()) / plan.workloads.mean(), plan.imbalance, 1e-15);
  ASSERT_TRUE(plan.converged_at.has_value());
  EXPECT_GT(*plan.converged_at, 0);
  ASSERT_TRUE(plan.k_best.has_value());
  ASSERT_GT(plan.search.size(), 30u);  // K* samples, then the refinement
  double best = 1e300;
  for (const SearchRecord& r : plan.search) best = std::min(best, r.cost_world);
  // The search's J' of the partition it chose is the reported cost, to the last bit.
  EXPECT_EQ(plan.search[*plan.k_best - 1].cost_world, best);
  EXPECT_EQ(plan.cost_world, best);
  // And it is J' of what the plan reports: its bars and its centroids, measured afresh.
  std::vector<double> bars;
  Eigen::MatrixX2d targets(4, 2);
  for (int k = 0; k < 4; ++k) {
    const double a = plan.bars[k].angle;
    bars.push_back(k == 0 ? a : bars[0] + std::fmod(a - bars[0] + 4 * M_PI, 2 * M_PI));
    targets.row(k) = plan.centroids.row(plan.bars[k].agent);
  }
  SectorQuadrature q(model.mass());
  q.Update(bars);
  EXPECT_NEAR(WorldCost(model, q, targets), plan.cost_world, 1e-12 * plan.cost_world);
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
  const CoverageModel& model = testing::YardMixtureModel();
  const CoveragePlan plan = MustPlan(model, {});
  ASSERT_EQ(plan.bars.size(), 4u);
  const Region& region = model.domain();
  const double tolerance = 1e-6 * BoundingDiagonal(region.outer);
  for (const PlanBar& bar : plan.bars) {
    ASSERT_EQ(bar.pieces.size(), 1u);
    const Eigen::MatrixX2d& line = bar.pieces.front();
    ASSERT_GE(line.rows(), 3);
    EXPECT_LT(DistanceToRing(region.hole, line.row(0).transpose()), tolerance);
    EXPECT_LT(DistanceToRing(region.outer, line.bottomRows(1).transpose()), tolerance);
    for (Eigen::Index k = 0; k < line.rows(); ++k) {
      EXPECT_TRUE(model.paths().Contains(line.row(k).transpose()));
    }
    EXPECT_GE(bar.angle, 0);
    EXPECT_LT(bar.angle, 2 * M_PI);
  }
}

TEST(Planner, AgentsEndAtTheirCentroids) {
  const CoveragePlan plan = MustPlan(testing::YardMixtureModel(), {});
  const double diagonal = BoundingDiagonal(testing::YardMixtureModel().domain().outer);
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT((plan.positions.row(i) - plan.centroids.row(i)).norm(), 1e-3 * diagonal) << i;
  }
}

TEST(Planner, IsDeterministic) {
  const CoveragePlan a = MustPlan(testing::YardMixtureModel(), {});
  const CoveragePlan b = MustPlan(testing::YardMixtureModel(), {});
  EXPECT_EQ(a.workloads, b.workloads);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.cost_world, b.cost_world);
  EXPECT_EQ(a.k_best, b.k_best);
  EXPECT_EQ(a.steps, b.steps);
}

TEST(Planner, SectorialCbfBalancesWithoutCollisions) {
  const CoverageModel& model = testing::YardMixtureModel();
  const CoveragePlan plan = MustPlan(model, With(Strategy::kSectorialCbf));
  EXPECT_EQ(plan.strategy, Strategy::kSectorialCbf);
  EXPECT_LT(plan.imbalance, 1e-12);
  EXPECT_EQ(plan.collisions, 0);
  ExpectInsideRegion(model, plan);
}

TEST(Planner, VoronoiMappedStaysInsideButDoesNotBalance) {
  const CoverageModel& model = testing::YardMixtureModel();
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
  const CoverageModel& model = testing::YardMixtureModel();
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
  const CoverageModel& model = testing::YardMixtureModel();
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
  EXPECT_EQ(message([](PlanOptions& o) { o.max_speed = -1; }).rfind("max_speed: ", 0), 0u);
  EXPECT_EQ(message([](PlanOptions& o) { o.dt = 1e-9; }).rfind("dt: the run would take", 0), 0u);
  EXPECT_EQ(message([](PlanOptions& o) { o.dt = -1; }).rfind("dt: must be 0 (automatic) or a positive number", 0), 0u);
  EXPECT_EQ(ParseStrategy("lloyd").status().message().rfind("strategy: unknown strategy \"lloyd\"", 0), 0u);
  EXPECT_EQ(ParseSearchMode("fast").status().message().rfind("search: unknown search \"fast\"", 0), 0u);
}

TEST(Planner, ANarrowPeakIsBalancedWithBarsInCyclicOrder) {
  // All the work within a few centimetres (covariance 0.004 m^2, no floor): every bar must cut
  // through the peak, in order, and no sector may come out negative, at any step.
  const std::shared_ptr<const CoverageModel> model = testing::MustModel(
      testing::CaseStudyMap(), testing::CaseStudy(),
      R"({"type": "gaussian_mixture", "components": [{"weight": 1, "mean": [30, 30], "covariance": [[0.004, 0], [0, 0.004]]}]})");
  for (SearchMode mode : {SearchMode::kComputed, SearchMode::kLiteral}) {
    PlanOptions o;
    o.search = mode;
    o.dt = 0.5;  // large steps: the implicit ones stay stable
    const CoveragePlan plan = MustPlan(*model, o);
    for (int i = 0; i < 4; ++i) EXPECT_GT(plan.workloads[i], 0) << SearchModeName(mode);
    // In cyclic order: counter-clockwise from the first bar, each after the one before.
    double previous = 0;
    for (size_t i = 1; i < plan.bars.size(); ++i) {
      const double from_first = WrapAngle(plan.bars[i].angle - plan.bars[0].angle);
      EXPECT_GT(from_first, previous) << SearchModeName(mode);
      previous = from_first;
    }
    EXPECT_NEAR(plan.workloads.sum(), plan.total_mass, 1e-12 * plan.total_mass);
    if (mode == SearchMode::kComputed) {
      EXPECT_LT(plan.imbalance, 1e-9);
    }
  }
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

namespace covplan {
namespace {

// Every segment of every path lies in the site, and no path is longer than the speed allows.
void ExpectFollowablePaths(const CoverageModel& model, const CoveragePlan& plan, double max_speed) {
  for (size_t i = 0; i < plan.paths.size(); ++i) {
    const Eigen::MatrixX2d& path = plan.paths[i];
    for (Eigen::Index k = 0; k + 1 < path.rows(); ++k) {
      ASSERT_TRUE(model.paths().Visible(path.row(k).transpose(), path.row(k + 1).transpose()))
          << "agent " << i << " segment " << k << " leaves the site";
    }
    if (max_speed > 0) {
      EXPECT_LE(plan.path_lengths[i], max_speed * plan.steps * plan.dt * (1 + 1e-9)) << i;
    }
  }
}

TEST(Planner, SectorialPathsStayInTheFreeSpaceAtTheSpeedLimit) {
  const std::shared_ptr<const CoverageModel> model =
      testing::MustModel(testing::CaseStudyMap(), testing::CaseStudy(), testing::CaseStudyDensityJson());
  for (Strategy strategy : {Strategy::kSectorial, Strategy::kSectorialCbf}) {
    for (SearchMode mode : {SearchMode::kComputed, SearchMode::kLiteral}) {
      PlanOptions o;
      o.strategy = strategy;
      o.search = mode;
      o.k_star = mode == SearchMode::kLiteral ? 6 : 30;
      o.start = Eigen::MatrixX2d(4, 2);
      *o.start << 5, 5, 10, 5, 15, 5, 20, 5;
      o.max_speed = 1.5;
      const CoveragePlan plan = MustPlan(*model, o);
      SCOPED_TRACE(std::string(StrategyName(strategy)) + " " + SearchModeName(mode));
      EXPECT_EQ(plan.collisions, 0);
      ExpectFollowablePaths(*model, plan, o.max_speed);
      ExpectInsideRegion(*model, plan);
    }
  }
}

TEST(Planner, CollisionsAreCountedOnSegments) {
  // A thin wall in a square: the agent below it is pulled straight through to its cell's centre of
  // mass above, and ends outside the wall. Only the segment shows the collision.
  const Region site =
      testing::MustRegion({{{0, 0}, {10, 0}, {10, 10}, {0, 10}}, {{1, 4.9}, {9, 4.9}, {9, 5.1}, {1, 5.1}}});
  const std::shared_ptr<const CoverageModel> model = testing::MustModel(
      testing::MustMap(site, 3000), site,
      R"({"type": "gaussian_mixture", "floor": 0.0001, "components": [{"weight": 10, "mean": [5, 8], "covariance": [[0.5, 0], [0, 0.5]]}]})");
  PlanOptions o;
  o.strategy = Strategy::kVoronoi;
  o.agents = 1;
  o.start = Eigen::MatrixX2d(1, 2);
  *o.start << 5, 3;
  o.max_speed = 0;
  o.dt = 1;  // one long step per time unit
  const CoveragePlan plan = MustPlan(*model, o);
  EXPECT_TRUE(model->paths().Contains(plan.positions.row(0).transpose()));
  EXPECT_GT(plan.positions(0, 1), 5.1);
  EXPECT_EQ(plan.collisions, 1);
}

TEST(Planner, TheSearchAgreesWithOneTenTimesLonger) {
  const std::shared_ptr<const CoverageModel> model =
      testing::MustModel(testing::CaseStudyMap(), testing::CaseStudy(), testing::CaseStudyDensityJson());
  for (int n : {4, 16}) {
    PlanOptions o;
    o.agents = n;
    const CoveragePlan quick = MustPlan(*model, o);
    o.k_star = 300;
    const CoveragePlan thorough = MustPlan(*model, o);
    EXPECT_LE(quick.cost_world, thorough.cost_world * (1 + 1e-6)) << "N = " << n;
    EXPECT_LT(quick.imbalance, 1e-12);
  }
}

TEST(Planner, OneAgentEndsAtTheGlobalMinimumOfItsCost) {
  // The paper's placement: the minimum in the annulus (world placement: world_target_test.cc).
  const std::shared_ptr<const CoverageModel> model =
      testing::MustModel(testing::CaseStudyMap(), testing::CaseStudy(), testing::CaseStudyDensityJson());
  PlanOptions o;
  o.agents = 1;
  o.k_star = 8;
  o.placement = Placement::kAnnulus;
  const CoveragePlan plan = MustPlan(*model, o);
  ASSERT_EQ(plan.bars.size(), 1u);
  EXPECT_NEAR(plan.workloads[0], plan.total_mass, 1e-12 * plan.total_mass);
  const double diagonal = model->diagonal();
  EXPECT_LT((plan.positions.row(0) - plan.centroids.row(0)).norm(), 1e-3 * diagonal);
  // Against every point of a polar grid over the annulus: none has a lower cost.
  SectorQuadrature q(model->mass());
  q.Update({plan.bars[0].angle});
  const Eigen::Vector2d target = model->map().ToAnnulus(plan.centroids).value().row(0).transpose();
  const double best = EvaluateSectorCost(q, 0, target, SectorMetric::kLength, false).value;
  const double r0 = model->map().inner_radius();
  for (int a = 0; a < 180; ++a) {
    for (int r = 0; r <= 10; ++r) {
      const double radius = r0 + (1 - r0) * r / 10, angle = 2 * M_PI * a / 180;
      const Eigen::Vector2d p(radius * std::cos(angle), radius * std::sin(angle));
      EXPECT_GE(EvaluateSectorCost(q, 0, p, SectorMetric::kLength, false).value, best * (1 - 1e-9)) << a << " " << r;
    }
  }
}

TEST(Planner, WorkloadsAreTheWorldMassBetweenThePlansBars) {
  const std::string json = testing::CaseStudyDensityJson();
  const std::shared_ptr<const CoverageModel> model =
      testing::MustModel(testing::CaseStudyMap(), testing::CaseStudy(), json);
  const Density density = testing::MustDensity(json);
  for (int n : {3, 8}) {
    PlanOptions o;
    o.agents = n;
    o.k_star = 6;
    const CoveragePlan plan = MustPlan(*model, o);
    for (int k = 0; k < n; ++k) {
      const PlanBar& bar = plan.bars[k];
      const PlanBar& next = plan.bars[(k + 1) % n];
      const double world = testing::IntegrateOverPolygon(
          density, testing::SectorPolygon(testing::CaseStudy(), bar.pieces.front(), next.pieces.front()), 0.25);
      EXPECT_NEAR(world, plan.workloads[bar.agent], 1e-5 * plan.workloads[bar.agent])
          << "N = " << n << ", sector " << k;
    }
  }
}

// Each sector's workload against the density integrated independently over the piece of the site
// between its two reported bar polylines (testing::SectorPolygon, 0.25 m cells), to 1e-5.
void ExpectWorkloadsOfThePiecesBetweenTheBars(const Region& site, const Density& density, const CoveragePlan& plan) {
  const int n = static_cast<int>(plan.bars.size());
  for (int k = 0; k < n; ++k) {
    const PlanBar& bar = plan.bars[k];
    const PlanBar& next = plan.bars[(k + 1) % n];
    const double world = testing::IntegrateOverPolygon(
        density, testing::SectorPolygon(site, bar.pieces.front(), next.pieces.front()), 0.25);
    EXPECT_NEAR(world, plan.workloads[bar.agent], 1e-5 * plan.workloads[bar.agent]) << "sector " << k;
  }
}

// Sites with a driveway or a courtyard of depth / width 2 to 10: planned, balanced, the work of
// the narrow part shared, every path in the site.
TEST(Planner, SitesWithNarrowPartsArePlannedAndBalanced) {
  const std::string json = R"({"type": "gaussian_mixture", "floor": 0.05, "components": [
      {"weight": 200, "mean": [50, -15], "covariance": [[4, 0], [0, 4]]},
      {"weight": 400, "mean": [20, 50], "covariance": [[60, 0], [0, 40]]}]})";
  const std::string courtyard_json = R"({"type": "gaussian_mixture", "floor": 0.05, "components": [
      {"weight": 200, "mean": [50, 20], "covariance": [[2, 0], [0, 6]]},
      {"weight": 400, "mean": [80, 30], "covariance": [[60, 0], [0, 40]]}]})";
  const Density driveway_density = testing::MustDensity(json), courtyard_density = testing::MustDensity(courtyard_json);
  for (int ratio : {2, 4, 6, 8, 10}) {
    for (bool driveway : {true, false}) {
      const Region site =
          driveway ? testing::DrivewaySite(6, ratio, 0.4, {300, 200}) : testing::CourtyardSite(4, ratio);
      const std::shared_ptr<const CoverageModel> model =
          testing::MustModel(testing::MustMap(site, 12000), site, driveway ? json : courtyard_json);
      SCOPED_TRACE((driveway ? "driveway " : "courtyard ") + std::to_string(ratio));
      EXPECT_EQ(model->map().stats().distortion.flipped, 0);
      PlanOptions o;
      o.agents = 5;
      o.k_star = 12;
      const CoveragePlan plan = MustPlan(*model, o);
      EXPECT_LT(plan.imbalance, 1e-6);
      EXPECT_EQ(plan.collisions, 0);
      ExpectFollowablePaths(*model, plan, o.max_speed);
      ExpectInsideRegion(*model, plan);
      const Density& density = driveway ? driveway_density : courtyard_density;
      ExpectWorkloadsOfThePiecesBetweenTheBars(site, density, plan);
    }
  }
}

// Open sites (no obstacle: a virtual one at the point farthest from the fence) and sites whose
// obstacles merge into one (a keep-out zone over a building, a building over the fence), planned
// as the users' sites are: balanced in the world, the pieces between the reported bars checked by
// an independent integration, paths in the site.
TEST(Planner, OpenSitesAndMergedObstaclesArePlannedBalancedInTheWorld) {
  const std::string json = R"({"type": "gaussian_mixture", "floor": 0.05, "components": [
      {"weight": 300, "mean": [30, 12], "covariance": [[20, 0], [0, 10]]}]})";
  const Density density = testing::MustDensity(json);
  struct Case {
    std::string name;
    std::vector<testing::Points> rings;
  };
  const std::vector<Case> cases = {
      {"open yard", {{{0, 0}, {60, 0}, {60, 40}, {0, 40}}}},
      {"open L-shaped yard, turned and far from the origin",
       {{{500000, 5000000},
         {500050, 5000010},
         {500046, 5000030},
         {500026, 5000026},
         {500018, 5000066},
         {499998, 5000062}}}},
      {"a building with a keep-out zone over it and a shed over the fence",
       {{{0, 0}, {60, 0}, {60, 40}, {0, 40}},
        {{20, 15}, {35, 15}, {35, 25}, {20, 25}},
        {{30, 20}, {40, 20}, {40, 28}, {30, 28}},
        {{55, 30}, {65, 30}, {65, 35}, {55, 35}}}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const Region site = testing::MustRegion(c.rings);
    EXPECT_LE(ObstacleCount(site), 1);
    EXPECT_TRUE(site.other_holes.empty());
    const std::shared_ptr<const CoverageModel> model = testing::MustModel(testing::MustMap(site, 8000), site, json);
    EXPECT_EQ(model->map().stats().distortion.flipped, 0);
    for (int agents : {4, 16}) {
      SCOPED_TRACE(agents);
      PlanOptions o;
      o.agents = agents;
      o.k_star = 8;
      const CoveragePlan plan = MustPlan(*model, o);
      EXPECT_LT(plan.imbalance, 1e-6);
      EXPECT_EQ(plan.collisions, 0);
      ExpectFollowablePaths(*model, plan, o.max_speed);
      ExpectInsideRegion(*model, plan);
      if (agents > 4) continue;  // one fleet size is enough for the integration's grid
      ExpectWorkloadsOfThePiecesBetweenTheBars(site, density, plan);
    }
  }
}

}  // namespace
}  // namespace covplan
