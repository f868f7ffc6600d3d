// Plans on sites with several obstacles (the annulus minus slits), judged in the site and without
// the engine: every face the reported bar pieces cut is traced and its density integrated on a
// fine grid (testing::SectorFaces), paths are checked segment by segment against every obstacle,
// and the same site with its obstacles listed in another order must give the same plan.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "covplan/coverage/planner.h"
#include "testing/maps.h"
#include "testing/regions.h"
#include "testing/world_integration.h"

namespace covplan {
namespace {

using testing::BoxPoints;
using testing::Points;

// Work piled near one corner over a floor: the sectors are far from equal in angle.
constexpr char kDensity[] = R"({"type": "gaussian_mixture", "floor": 0.05, "components": [
    {"weight": 400, "mean": [25, 20], "covariance": [[40, 0], [0, 25]]},
    {"weight": 150, "mean": [80, 30], "covariance": [[9, 0], [0, 9]]}]})";

CoveragePlan MustSlitPlan(const CoverageModel& model, const PlanOptions& options) {
  absl::StatusOr<CoveragePlan> plan = PlanCoverage(model, options);
  EXPECT_TRUE(plan.ok()) << plan.status();
  return plan.ok() ? *std::move(plan) : CoveragePlan{};
}

std::vector<std::vector<Eigen::MatrixX2d>> BarsOf(const CoveragePlan& plan) {
  std::vector<std::vector<Eigen::MatrixX2d>> out;
  for (const PlanBar& b : plan.bars) out.push_back(b.pieces);
  return out;
}

// Each sector's workload against the density integrated over the faces of the site its bars'
// pieces bound (cells of `cell` metres), to `relative`; returns how many faces there were.
int ExpectWorkloadsOfTheFaces(const Region& site, const Density& density, const CoveragePlan& plan, double cell,
                              double relative) {
  const int n = static_cast<int>(plan.bars.size());
  std::vector<testing::SectorFace> faces;
  try {
    faces = testing::SectorFaces(site, BarsOf(plan), 1e-6 * BoundingDiagonal(site.outer));
  } catch (const std::exception& e) {
    ADD_FAILURE() << e.what();
    return 0;
  }
  std::vector<double> world(n, 0);
  for (const testing::SectorFace& f : faces) {
    double w = testing::IntegrateOverPolygon(density, f.outline, cell);
    for (const auto& hole : f.holes) w -= testing::IntegrateOverPolygon(density, hole, cell);
    world[f.sector] += w;
  }
  for (int k = 0; k < n; ++k) {
    const double reported = plan.workloads[plan.bars[k].agent];
    EXPECT_NEAR(world[k], reported, relative * reported) << "sector " << k;
  }
  return static_cast<int>(faces.size());
}

// Every bar piece in the site, from a boundary to a boundary: the first from the centre obstacle,
// the last to the fence, the others from and to further obstacles; every path segment, final
// position and target in the free space.
void ExpectInTheSite(const CoverageModel& model, const CoveragePlan& plan) {
  const Region& site = model.domain();
  const double tolerance = 1e-6 * BoundingDiagonal(site.outer);
  auto on_further = [&](const Eigen::Vector2d& p) {
    return std::any_of(site.other_holes.begin(), site.other_holes.end(),
                       [&](const Ring& r) { return DistanceToRing(r, p) < tolerance; });
  };
  for (size_t b = 0; b < plan.bars.size(); ++b) {
    const std::vector<Eigen::MatrixX2d>& pieces = plan.bars[b].pieces;
    ASSERT_FALSE(pieces.empty()) << "bar " << b;
    for (size_t k = 0; k < pieces.size(); ++k) {
      const Eigen::MatrixX2d& piece = pieces[k];
      ASSERT_GE(piece.rows(), 2);
      const Eigen::Vector2d first = piece.row(0).transpose(), last = piece.row(piece.rows() - 1).transpose();
      if (k == 0) {
        EXPECT_LT(DistanceToRing(site.hole, first), tolerance) << "bar " << b;
      } else {
        EXPECT_TRUE(on_further(first)) << "bar " << b << " piece " << k;
      }
      if (k + 1 == pieces.size()) {
        EXPECT_LT(DistanceToRing(site.outer, last), tolerance) << "bar " << b;
      } else {
        EXPECT_TRUE(on_further(last)) << "bar " << b << " piece " << k;
      }
      for (Eigen::Index i = 0; i + 1 < piece.rows(); ++i) {
        ASSERT_TRUE(model.paths().Visible(piece.row(i).transpose(), piece.row(i + 1).transpose()))
            << "bar " << b << " piece " << k << " segment " << i << " leaves the site";
      }
    }
  }
  for (size_t i = 0; i < plan.paths.size(); ++i) {
    const Eigen::MatrixX2d& path = plan.paths[i];
    for (Eigen::Index k = 0; k + 1 < path.rows(); ++k) {
      ASSERT_TRUE(model.paths().Visible(path.row(k).transpose(), path.row(k + 1).transpose()))
          << "agent " << i << " segment " << k << " crosses an obstacle";
    }
  }
  for (Eigen::Index i = 0; i < plan.positions.rows(); ++i) {
    EXPECT_TRUE(model.paths().Contains(plan.positions.row(i).transpose())) << i;
    EXPECT_TRUE(model.paths().Contains(plan.centroids.row(i).transpose())) << i;
  }
}

// A plan for `agents` (K* = 6) on a site with several obstacles, checked in the site: balanced,
// no collision, everything in the free space, every sector's workload the density integrated
// exactly over its faces to 1e-6. `faces`, when given, gets how many faces the bars cut.
CoveragePlan ExpectBalancedInTheSite(const CoverageModel& model, const Density& density, int agents,
                                     int* faces = nullptr) {
  PlanOptions o;
  o.agents = agents;
  o.k_star = 6;
  CoveragePlan plan = MustSlitPlan(model, o);
  EXPECT_EQ(static_cast<int>(plan.bars.size()), agents);
  if (static_cast<int>(plan.bars.size()) != agents) return plan;
  EXPECT_LT(plan.imbalance, 1e-6);
  EXPECT_EQ(plan.collisions, 0);
  ExpectInTheSite(model, plan);
  const int n = ExpectWorkloadsOfTheFaces(model.domain(), density, plan, 0.25, 1e-6);
  if (faces != nullptr) *faces = n;
  return plan;
}

// The corpus of testing::ManyObstacleCorpus with keep-out zones (one over a building, merged with
// it; two apart) and an open yard, each planned for 4, 16 and 64 agents.
std::vector<std::pair<std::string, std::vector<Points>>> PlanCorpus() {
  std::vector<std::pair<std::string, std::vector<Points>>> out;
  out.push_back({"yard with a building and keep-out zones",
                 {BoxPoints(0, 0, 120, 80), BoxPoints(40, 30, 70, 50), BoxPoints(65, 45, 75, 55),
                  BoxPoints(10, 60, 18, 70), BoxPoints(95, 10, 105, 16)}});
  return out;
}

TEST(SlitPlan, ACorpusOfSitesWithSeveralObstaclesIsBalancedInTheSite) {
  const Density density = testing::MustDensity(kDensity);
  std::vector<std::pair<std::string, Region>> sites;
  for (const auto& [name, site] : testing::ManyObstacleCorpus()) sites.emplace_back(name, site);
  for (const auto& [name, rings] : PlanCorpus()) sites.emplace_back(name, testing::MustRegion(rings));
  for (const auto& [name, site] : sites) {
    SCOPED_TRACE(name);
    const auto begin = std::chrono::steady_clock::now();
    const std::shared_ptr<const CoverageModel> model = testing::MustModel(testing::MustMap(site, 8000), site, kDensity);
    ASSERT_NE(model, nullptr);
    for (int agents : {4, 16, 64}) {
      SCOPED_TRACE(agents);
      int faces = 0;
      const CoveragePlan plan = ExpectBalancedInTheSite(*model, density, agents, &faces);
      size_t pieces = 0;
      for (const PlanBar& b : plan.bars) pieces += b.pieces.size();
      std::printf("%s, N = %d: %zu bar pieces, %d faces, imbalance %.2e, %.1f s\n", name.c_str(), agents, pieces, faces,
                  plan.imbalance, std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count());
    }
  }
}

// The obstacles listed in another order (and each ring started at another vertex) give the same
// region, map and plan.
TEST(SlitPlan, TheOrderTheObstaclesAreListedInChangesNothing) {
  std::vector<Points> rings = {BoxPoints(0, 0, 120, 80)};
  std::mt19937 rng(2026);
  for (int k = 0; k < 6; ++k) {
    const double x = 8 + 18 * k, y = k % 2 == 0 ? 12 : 40;
    rings.push_back(BoxPoints(x, y, x + 9, y + 16 + 2 * k));
  }
  std::vector<Points> shuffled = rings;
  std::shuffle(shuffled.begin() + 1, shuffled.end(), rng);
  for (size_t k = 1; k < shuffled.size(); ++k) {
    std::rotate(shuffled[k].begin(), shuffled[k].begin() + static_cast<long>(k % 4), shuffled[k].end());
  }
  const Region a = testing::MustRegion(rings), b = testing::MustRegion(shuffled);
  ASSERT_EQ(a.other_holes.size(), 5u);
  const std::shared_ptr<const CoverageModel> ma = testing::MustModel(testing::MustMap(a, 8000), a, kDensity);
  const std::shared_ptr<const CoverageModel> mb = testing::MustModel(testing::MustMap(b, 8000), b, kDensity);
  for (int agents : {4, 16}) {
    PlanOptions o;
    o.agents = agents;
    o.k_star = 3;
    const CoveragePlan pa = MustSlitPlan(*ma, o), pb = MustSlitPlan(*mb, o);
    ASSERT_EQ(pa.bars.size(), pb.bars.size());
    for (size_t k = 0; k < pa.bars.size(); ++k) {
      EXPECT_EQ(pa.bars[k].angle, pb.bars[k].angle) << k;
      ASSERT_EQ(pa.bars[k].pieces.size(), pb.bars[k].pieces.size()) << k;
      for (size_t j = 0; j < pa.bars[k].pieces.size(); ++j) EXPECT_EQ(pa.bars[k].pieces[j], pb.bars[k].pieces[j]);
    }
    EXPECT_EQ(pa.centroids, pb.centroids);
    EXPECT_EQ(pa.workloads, pb.workloads);
    EXPECT_EQ(pa.cost_world, pb.cost_world);
  }
}

// A centre named by a point (ChooseCentre): the small building, not the largest, goes to the inner
// circle, and an open yard is pivoted about the named point; both plans are balanced in the site.
TEST(SlitPlan, ANamedCentreGoesToTheInnerCircleAndThePlanIsBalancedInTheSite) {
  const Density density = testing::MustDensity(kDensity);
  Region yard = testing::MustRegion(
      {BoxPoints(0, 0, 120, 80), BoxPoints(40, 30, 70, 50), BoxPoints(90, 10, 100, 20), BoxPoints(15, 55, 25, 62)});
  ASSERT_TRUE(ChooseCentre(yard, {95, 15}).ok());
  Region open = testing::MustRegion({BoxPoints(0, 0, 100, 60)});
  ASSERT_TRUE(ChooseCentre(open, {80, 15}).ok());
  const Ring named_building = testing::MustRegion({BoxPoints(0, 0, 120, 80), BoxPoints(90, 10, 100, 20)}).hole;
  const Ring pivoted = VirtualObstacle(open.outer, {80, 15});
  for (const Region* site : {&yard, &open}) {
    SCOPED_TRACE(site == &yard ? "yard" : "open yard");
    const Ring& expected = site == &yard ? named_building : pivoted;
    const std::shared_ptr<const AnnulusMap> map = testing::MustMap(*site, 8000);
    ASSERT_NE(map, nullptr);
    // Every vertex of the inner circle lies on the named obstacle (for the open yard, on the
    // virtual one about the pivot).
    const TriMesh mesh = map->WorldMesh();
    const double tolerance = 1e-6 * BoundingDiagonal(site->outer);
    int inner = 0;
    for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
      if (map->BoundaryLabels()[v] != kInner) continue;
      ++inner;
      EXPECT_LT(DistanceToRing(expected, mesh.V.row(v).transpose()), tolerance) << v;
    }
    EXPECT_GE(inner, 16);
    EXPECT_EQ(map->slits().size(), site->other_holes.size());
    const std::shared_ptr<const CoverageModel> model = testing::MustModel(map, *site, kDensity);
    ASSERT_NE(model, nullptr);
    ExpectBalancedInTheSite(*model, density, 8);
  }
}

// Deep bays on sites with several obstacles: a driveway 6 m wide and 50 m deep in the fence, a
// courtyard 4 m wide and 40 m deep in the centre building (the map would crowd both to about
// exp(-pi D / W): 4e-12 and 2e-14 of the site's scale) are cut off as narrow parts and swept, as on sites
// of one obstacle, with the slits of the other buildings mapped as before. Work piled at the
// bays' ends: the plans are balanced in the site, their bars go into the bays, and a bay of a
// further obstacle is refused with the remedy, which then maps.
TEST(SlitPlan, DeepBaysOfTheFenceAndOfTheCentreObstacleAreCutOffAndBalancedInTheSite) {
  constexpr char kBays[] = R"({"type": "gaussian_mixture", "floor": 0.02, "components": [
      {"weight": 1500, "mean": [56, 40], "covariance": [[1, 0], [0, 30]]},
      {"weight": 1500, "mean": [70, 125], "covariance": [[2, 0], [0, 20]]},
      {"weight": 300, "mean": [20, 60], "covariance": [[30, 0], [0, 30]]}]})";
  const Density density = testing::MustDensity(kBays);
  const Region site = testing::BaysSite();
  const std::shared_ptr<const AnnulusMap> map = testing::MustMap(site, 10000);
  ASSERT_NE(map, nullptr);
  ASSERT_EQ(map->slits().size(), 3u);
  ASSERT_EQ(map->narrow_parts().size(), 2u);
  int fence_parts = 0, centre_parts = 0;
  for (const NarrowPart& part : map->narrow_parts()) {
    (part.ring == kOuter ? fence_parts : centre_parts)++;
    EXPECT_NEAR(part.location.x(), part.ring == kOuter ? 70 : 56, 1.5);
    EXPECT_NEAR(part.width, part.ring == kOuter ? 6 : 4, 0.6);
    EXPECT_GT(part.depth, 4 * part.width);
  }
  EXPECT_EQ(fence_parts, 1);
  EXPECT_EQ(centre_parts, 1);
  EXPECT_EQ(map->stats().distortion.flipped, 0);
  // Points deep in either bay go to their mouth's arc, on the fence's circle and the inner one.
  Eigen::MatrixX2d deep(2, 2);
  deep << 70, 135, 56, 57;
  const absl::StatusOr<Eigen::MatrixX2d> image = map->ToAnnulus(deep);
  ASSERT_TRUE(image.ok()) << image.status();
  EXPECT_NEAR(image->row(0).norm(), 1, 1e-12);
  EXPECT_NEAR(image->row(1).norm(), map->inner_radius(), 1e-12);

  const std::shared_ptr<const CoverageModel> model = testing::MustModel(map, site, kBays);
  ASSERT_NE(model, nullptr);
  for (int agents : {4, 16}) {
    SCOPED_TRACE(agents);
    const CoveragePlan plan = ExpectBalancedInTheSite(*model, density, agents);
    // With 16 agents the work in the bays is split between sectors: some bar goes up each bay.
    if (agents == 16) {
      bool up_driveway = false, up_courtyard = false;
      for (const PlanBar& b : plan.bars) {
        for (const Eigen::MatrixX2d& piece : b.pieces) {
          for (Eigen::Index i = 0; i < piece.rows(); ++i) {
            up_driveway |= piece(i, 1) > 110;
            up_courtyard |= piece(i, 0) > 54 && piece(i, 0) < 58 && piece(i, 1) > 40 && piece(i, 1) < 60;
          }
        }
      }
      EXPECT_TRUE(up_driveway);
      EXPECT_TRUE(up_courtyard);
    }
  }

  // The U building beside a larger one, which is the centre by default: its courtyard cannot be
  // swept onto a slit, so the map is refused naming the place and the remedy; named the centre, it maps.
  Region further = testing::MustRegion(
      {BoxPoints(0, 0, 140, 90), testing::UBuildingPoints(), BoxPoints(10, 10, 30, 25), BoxPoints(90, 40, 130, 80)});
  MapOptions options;
  options.mesh.target_vertices = 10000;
  const absl::StatusOr<AnnulusMap> refused = AnnulusMap::Build(further, options);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("bay of an obstacle near (5"), std::string::npos) << refused.status();
  EXPECT_NE(refused.status().message().find("centre"), std::string::npos) << refused.status();
  ASSERT_TRUE(ChooseCentre(further, {56, 65}).ok());
  const std::shared_ptr<const AnnulusMap> named = testing::MustMap(further, 10000);
  ASSERT_NE(named, nullptr);
  ASSERT_EQ(named->narrow_parts().size(), 1u);
  EXPECT_EQ(named->narrow_parts()[0].ring, kInner);
  const std::shared_ptr<const CoverageModel> named_model = testing::MustModel(named, further, kBays);
  ASSERT_NE(named_model, nullptr);
  ExpectBalancedInTheSite(*named_model, density, 8);
}

// The computed search's refinement (Brent's method between the best sample's neighbours) on the
// warehouse for 4 agents, where a bar moves far across the site within a hair of c0: a step's
// warm start left outside its sector must not send its descent into another basin. The median
// step of the refinement is within 1 % of the member it refines (every step was 30 to 40 % above
// it when a cold warm start gave a single descent: 687 and 644 m^2 against 491 and 453), and the
// plan is at least as good as that member.
TEST(SlitPlan, TheComputedSearchsRefinementStaysInTheBestMembersBasin) {
  constexpr char kPiled[] = R"({"type": "gaussian_mixture", "floor": 0.05, "components": [
      {"weight": 400, "mean": [20, 20], "covariance": [[40, 0], [0, 25]]},
      {"weight": 150, "mean": [55, 30], "covariance": [[9, 0], [0, 9]]}]})";
  const Region site = testing::Warehouse(12);
  for (int vertices : {20000, 40000}) {
    SCOPED_TRACE(vertices);
    const std::shared_ptr<const CoverageModel> model =
        testing::MustModel(testing::MustMap(site, vertices), site, kPiled);
    ASSERT_NE(model, nullptr);
    PlanOptions o;
    o.agents = 4;
    const CoveragePlan plan = MustSlitPlan(*model, o);
    // K* samples, 8 finer ones about the best, the best measured again on the full quadrature,
    // then the refinement's steps.
    const size_t remeasured = static_cast<size_t>(o.k_star) + 8;
    ASSERT_GT(plan.search.size(), remeasured + 3);
    const double centre = plan.search[remeasured].cost_world;
    std::vector<double> steps;
    for (size_t k = remeasured + 1; k < plan.search.size(); ++k) steps.push_back(plan.search[k].cost_world);
    std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
    EXPECT_LT(steps[steps.size() / 2], 1.01 * centre);
    EXPECT_LE(plan.cost_world, centre);
  }
}

// The strategies that move agents in Xi cross slits there; in the site each such step is a walk
// round the obstacle, at the speed limit: every path stays in the free space, and the sectorial
// ones are still balanced.
TEST(SlitPlan, StrategiesThatMoveAgentsInTheAnnulusGoRoundTheObstaclesInTheSite) {
  const Region site = testing::Warehouse(4);
  const std::shared_ptr<const CoverageModel> model = testing::MustModel(testing::MustMap(site, 6000), site, kDensity);
  struct Case {
    Strategy strategy;
    SearchMode search;
    Placement placement;
    std::string named;
  };
  // A step straight across each slit, at its middle: in the site a walk round the rack, as short
  // as the site's shortest path between its two ends (an independent visibility graph).
  const AnnulusMap& map = model->map();
  for (const Slit& slit : map.slits()) {
    const double angle = 0.5 * (slit.angle_from + slit.angle_to);
    const Eigen::Vector2d u(std::cos(angle), std::sin(angle));
    const Eigen::Vector2d a = (slit.radius - 0.01 * (1 - slit.radius)) * u,
                          b = (slit.radius + 0.01 * (1 - slit.radius)) * u;
    bool crossed = false;
    const std::vector<Eigen::Vector2d> walk = model->GeodesicPreimage(a, b, &crossed);
    EXPECT_TRUE(crossed) << slit.obstacle;
    absl::StatusOr<Eigen::MatrixX2d> ends =
        map.ToWorld((Eigen::MatrixX2d(2, 2) << a.transpose(), b.transpose()).finished());
    ASSERT_TRUE(ends.ok()) << ends.status();
    Eigen::Vector2d last = ends->row(0).transpose();
    double length = 0;
    for (const Eigen::Vector2d& p : walk) {
      EXPECT_TRUE(model->paths().Visible(last, p)) << slit.obstacle;
      length += (p - last).norm();
      last = p;
    }
    EXPECT_LT((last - ends->row(1).transpose()).norm(), 1e-9);
    const double shortest = model->paths().Distance(ends->row(0).transpose(), ends->row(1).transpose());
    EXPECT_GT(shortest, 2.4);  // round a rack 2.4 m deep at least
    EXPECT_LE(length, shortest * 1.05 + 0.5) << slit.obstacle;
    EXPECT_GE(length, shortest * (1 - 1e-9)) << slit.obstacle;
    std::printf("slit %d: walk %.3f m, shortest %.3f m\n", slit.obstacle, length, shortest);
  }
  // Starts on one side of the racks, so that reaching the sectors means crossing slits.
  Eigen::MatrixX2d start(6, 2);
  for (int i = 0; i < 6; ++i) start.row(i) << 1.5, 4 + 2.0 * i;
  for (const Case& c : {Case{Strategy::kSectorialCbf, SearchMode::kComputed, Placement::kWorld, "sectorial-cbf"},
                        Case{Strategy::kVoronoiMapped, SearchMode::kComputed, Placement::kWorld, "voronoi-mapped"},
                        Case{Strategy::kSectorial, SearchMode::kLiteral, Placement::kWorld, "search literal"},
                        Case{Strategy::kSectorial, SearchMode::kComputed, Placement::kAnnulus, "placement annulus"},
                        Case{Strategy::kVoronoi, SearchMode::kComputed, Placement::kWorld, "voronoi"}}) {
    SCOPED_TRACE(c.named);
    PlanOptions o;
    o.agents = 6;
    o.strategy = c.strategy;
    o.search = c.search;
    o.placement = c.placement;
    o.k_star = 4;
    o.max_speed = 2;
    o.start = start;
    const CoveragePlan plan = MustSlitPlan(*model, o);
    ASSERT_EQ(plan.positions.rows(), 6);
    if (c.strategy == Strategy::kVoronoi) {
      EXPECT_GE(plan.collisions, 0);  // the world baseline knows nothing of the obstacles
      continue;
    }
    EXPECT_EQ(plan.collisions, 0);
    ExpectInTheSite(*model, plan);
    // The speed limit holds along the recorded paths (steps of dt at most 2 m/s; thinning only
    // drops points, so a path is no longer than its steps).
    for (Eigen::Index i = 0; i < plan.path_lengths.size(); ++i) {
      EXPECT_LE(plan.path_lengths[i], 2 * plan.steps * plan.dt * (1 + 1e-9)) << i;
    }
    if (c.strategy != Strategy::kVoronoiMapped) {
      EXPECT_TRUE(plan.imbalance < 1e-3) << plan.imbalance;
    }
    std::printf("%s: %d steps, collisions %d, imbalance %.2e, cost_world %.3f, longest path %.1f m\n", c.named.c_str(),
                plan.steps, plan.collisions, plan.imbalance, plan.cost_world, plan.path_lengths.maxCoeff());
  }
}

}  // namespace
}  // namespace covplan
