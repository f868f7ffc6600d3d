// Where plans send agents, judged in the site: every target against a brute-force search over
// its own sector written here without the planner (the sector cut from the site by the reported
// bar polylines, the density on a grid of the test's own, shortest paths in the free space), on
// the sites the issue brought and on a generated corpus of driveways and courtyards.
#include "covplan/coverage/world_target.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "covplan/coverage/fleet_start.h"
#include "covplan/coverage/live_coverage.h"
#include "covplan/coverage/planner.h"
#include "covplan/coverage/setpoint_tracker.h"
#include "covplan/geometry/free_space.h"
#include "covplan/geometry/polygon_paths.h"
#include "testing/maps.h"
#include "testing/regions.h"
#include "testing/world_integration.h"

namespace covplan {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The issue's 80 x 50 m yard around a 25 x 15 m building, with two Gaussians and a floor.
Region IssueYard() {
  return testing::MustRegion({{{0, 0}, {80, 0}, {80, 50}, {0, 50}}, {{20, 15}, {20, 30}, {45, 30}, {45, 15}}});
}
const char* kIssueYardDensity = R"({"type": "gaussian_mixture", "floor": 0.05, "components": [
  {"weight": 400, "mean": [65, 40], "covariance": [[30, 0], [0, 20]]},
  {"weight": 200, "mean": [10, 8], "covariance": [[15, 0], [0, 15]]}]})";

// The issue's yard with a 4 m wide, 40 m long driveway leaving the top of the fence.
Region IssueDriveway() {
  return testing::MustRegion({{{0, 0}, {100, 0}, {100, 60}, {52, 60}, {52, 100}, {48, 100}, {48, 60}, {0, 60}},
                              {{30, 20}, {30, 40}, {70, 40}, {70, 20}}});
}
std::string PeakJson(const Eigen::Vector2d& at, double weight, double variance, double floor) {
  char text[512];
  std::snprintf(text, sizeof text,
                R"({"type": "gaussian_mixture", "floor": %.17g, "components": [
                   {"weight": %.17g, "mean": [%.17g, %.17g], "covariance": [[%.17g, 0], [0, %.17g]]}]})",
                floor, weight, at.x(), at.y(), variance, variance);
  return text;
}

bool InPolygon(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  bool in = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      in = !in;
    }
  }
  return in;
}

// One sector of a plan as the test sees it: grid cells of side h whose centres lie in the site
// and between the sector's two reported bars, each with the density there times h^2.
struct TestSector {
  std::vector<Eigen::Vector2d> points;
  std::vector<double> masses;
  std::vector<PolygonPaths::Query> queries;
  double mass = 0;
};

TestSector CutSector(const Region& site, const PolygonPaths& paths, const Density& density, const CoveragePlan& plan,
                     int sector, double h) {
  const int n = static_cast<int>(plan.bars.size());
  std::vector<Eigen::Vector2d> polygon;
  if (n > 1) {
    polygon =
        testing::SectorPolygon(site, plan.bars[sector].pieces.front(), plan.bars[(sector + 1) % n].pieces.front());
  }
  TestSector out;
  auto inside = [&](const Eigen::Vector2d& p) { return paths.Contains(p) && (n == 1 || InPolygon(polygon, p)); };
  const Eigen::Vector2d lo = site.outer.colwise().minCoeff(), hi = site.outer.colwise().maxCoeff();
  // A cell the sector's boundary crosses (its corners and centre disagree) is integrated on a
  // kSub x kSub grid and stands as one point at the centre of its part inside: a bar running
  // through a peak (lengthwise up a driveway) otherwise moves whole columns of cells, and a
  // tenth of the sector's mass with them, from one sector to the next.
  constexpr int kSub = 8;
  for (double x = lo.x() + h / 2; x < hi.x(); x += h) {
    for (double y = lo.y() + h / 2; y < hi.y(); y += h) {
      const Eigen::Vector2d p(x, y);
      const bool in = inside(p);
      bool cut = false;
      for (const Eigen::Vector2d& d :
           {Eigen::Vector2d(-1, -1), Eigen::Vector2d(1, -1), Eigen::Vector2d(-1, 1), Eigen::Vector2d(1, 1)}) {
        cut = cut || inside(p + 0.5 * h * d) != in;
      }
      Eigen::Vector2d at = p;
      double m = 0;
      if (!cut) {
        if (!in) continue;
        m = density.Evaluate(p) * h * h;
      } else {
        Eigen::Vector2d moment = Eigen::Vector2d::Zero();
        for (int a = 0; a < kSub; ++a) {
          for (int b = 0; b < kSub; ++b) {
            const Eigen::Vector2d q = p + h * Eigen::Vector2d((a + 0.5) / kSub - 0.5, (b + 0.5) / kSub - 0.5);
            if (!inside(q)) continue;
            const double dm = density.Evaluate(q) * h * h / (kSub * kSub);
            m += dm;
            moment += dm * q;
          }
        }
        if (!(m > 0)) continue;
        at = moment / m;
        if (!paths.Contains(at)) at = paths.Project(at);
      }
      out.points.push_back(at);
      out.masses.push_back(m);
      out.queries.push_back(paths.MakeQuery(at));
      out.mass += m;
    }
  }
  return out;
}

double TestCost(const PolygonPaths& paths, const TestSector& s, const Eigen::Vector2d& p) {
  const PolygonPaths::Field field = paths.FieldFrom(p);
  double cost = 0;
  for (size_t k = 0; k < s.points.size(); ++k) {
    const double d = field.To(s.queries[k]);
    cost += s.masses[k] * d * d;
  }
  return cost;
}

struct BruteForce {
  Eigen::Vector2d point = Eigen::Vector2d::Zero();
  double cost = kInf;
};

// The best point of the sector's own cells at `coarse` spacing, then of a 0.25 m grid about the
// best three of those.
BruteForce SearchSector(const PolygonPaths& paths, const TestSector& s, double coarse) {
  std::vector<std::pair<double, Eigen::Vector2d>> ranked;
  // One cell per block of `coarse` metres the sector touches (a strip thinner than a block keeps
  // its cells there).
  std::set<std::pair<long, long>> blocks;
  for (const Eigen::Vector2d& p : s.points) {
    if (!blocks.insert({std::lround(std::floor(p.x() / coarse)), std::lround(std::floor(p.y() / coarse))}).second)
      continue;
    ranked.push_back({TestCost(paths, s, p), p});
  }
  std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  BruteForce best;
  auto in_sector = [&](const Eigen::Vector2d& p) {
    // Within half a cell of one of the sector's cell centres, and in the site.
    if (!paths.Contains(p)) return false;
    return std::any_of(s.points.begin(), s.points.end(),
                       [&](const Eigen::Vector2d& c) { return (c - p).cwiseAbs().maxCoeff() <= 0.25; });
  };
  for (size_t r = 0; r < std::min<size_t>(3, ranked.size()); ++r) {
    if (ranked[r].first < best.cost) best = {ranked[r].second, ranked[r].first};
    for (double dx = -coarse; dx <= coarse + 1e-9; dx += 0.25) {
      for (double dy = -coarse; dy <= coarse + 1e-9; dy += 0.25) {
        const Eigen::Vector2d p = ranked[r].second + Eigen::Vector2d(dx, dy);
        if (!in_sector(p)) continue;
        const double c = TestCost(paths, s, p);
        if (c < best.cost) best = {p, c};
      }
    }
  }
  return best;
}

struct Checked {
  double worst_ratio = 0;  // largest test cost of a target over the brute force's best
  // The far-end work's owner (the sector with the most mass within 2 m of `far_end`): its target
  // and that target's distance from its brute-force best, metres.
  double owner_distance = 0;
  Eigen::Vector2d owner_target = Eigen::Vector2d::Zero();
};

// Every target of the plan against the brute force over its sector.
Checked CheckTargets(const Region& site, const Density& density, const CoveragePlan& plan, double coarse,
                     const Eigen::Vector2d* far_end, const std::string& label) {
  const PolygonPaths paths(site);
  Checked out;
  double owner_mass = 0;
  const int n = static_cast<int>(plan.bars.size());
  for (int k = 0; k < n; ++k) {
    const TestSector s = CutSector(site, paths, density, plan, k, 0.5);
    if (s.mass <= 1e-9 * plan.total_mass) continue;
    const int agent = plan.bars[k].agent;
    const Eigen::Vector2d target = plan.centroids.row(agent).transpose();
    const BruteForce best = SearchSector(paths, s, coarse);
    EXPECT_TRUE(std::isfinite(best.cost) && best.cost > 0) << label << " sector " << k;
    const double ratio = TestCost(paths, s, target) / best.cost;
    EXPECT_LE(ratio, 1 + 1e-3) << label << " sector " << k << ": target (" << target.transpose() << ") costs " << ratio
                               << " x the brute force's best at (" << best.point.transpose() << ")";
    out.worst_ratio = std::max(out.worst_ratio, ratio);
    if (far_end) {
      double near = 0;
      for (size_t j = 0; j < s.points.size(); ++j) {
        if ((s.points[j] - *far_end).norm() <= 2) near += s.masses[j];
      }
      if (std::getenv("COVPLAN_TEST_VERBOSE") && near > 0) {
        std::printf(
            "  sector %d: mass %.4g (%.4g near the far end), target (%.2f, %.2f) cost %.6g, brute force (%.2f, %.2f) "
            "%.6g\n",
            k, s.mass, near, target.x(), target.y(), TestCost(paths, s, target), best.point.x(), best.point.y(),
            best.cost);
      }
      if (near > owner_mass) {
        owner_mass = near;
        out.owner_distance = (target - best.point).norm();
        out.owner_target = target;
      }
    }
  }
  return out;
}

double MinPairDistance(const Eigen::MatrixX2d& p) {
  double best = kInf;
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    for (Eigen::Index j = i + 1; j < p.rows(); ++j) best = std::min(best, (p.row(i) - p.row(j)).norm());
  return best;
}

CoveragePlan MustPlan(const CoverageModel& model, const PlanOptions& options) {
  absl::StatusOr<CoveragePlan> plan = PlanCoverage(model, options);
  EXPECT_TRUE(plan.ok()) << plan.status();
  return plan.ok() ? *std::move(plan) : CoveragePlan{};
}

// Converged means in metres: every final position within the tolerance of its target.
void ExpectHonestConvergence(const CoveragePlan& plan, const PlanOptions& o, const std::string& label) {
  double worst = 0;
  for (int i = 0; i < plan.agents; ++i) worst = std::max(worst, (plan.positions.row(i) - plan.centroids.row(i)).norm());
  if (plan.converged_at) {
    EXPECT_LE(worst, o.arrival_tolerance) << label;
    EXPECT_LE(plan.max_target_distance, o.arrival_tolerance) << label;
    EXPECT_TRUE(plan.balanced) << label;
  } else {
    EXPECT_TRUE(plan.max_target_distance > o.arrival_tolerance || !plan.balanced)
        << label << ": balanced and arrived, yet not converged";
  }
  EXPECT_LE(worst, plan.max_target_distance + 1e-9) << label;
}

TEST(WorldTarget, OneAgentStandsAtTheBruteForceMinimumOfTheYard) {
  const Region site = IssueYard();
  const auto model = testing::MustModel(testing::MustMap(site, 6000), site, kIssueYardDensity);
  const Density density = testing::MustDensity(kIssueYardDensity);
  PlanOptions o;
  o.agents = 1;
  const CoveragePlan world = MustPlan(*model, o);
  o.placement = Placement::kAnnulus;
  const CoveragePlan annulus = MustPlan(*model, o);
  o.placement = Placement::kWorld;
  const Checked c = CheckTargets(site, density, world, 2.0, nullptr, "yard N=1");
  std::printf("yard N=1: world target (%.2f, %.2f) cost_world %.6g, annulus (%.2f, %.2f) %.6g, worst ratio %.6f\n",
              world.centroids(0, 0), world.centroids(0, 1), world.cost_world, annulus.centroids(0, 0),
              annulus.centroids(0, 1), annulus.cost_world, c.worst_ratio);
  // The issue's brute force: 1034.13 at (50.24, 22.73); the paper's placement 1109.47.
  EXPECT_LT(world.cost_world, 0.97 * annulus.cost_world);
  EXPECT_LT((world.centroids.row(0) - Eigen::RowVector2d(50.24, 22.73)).norm(), 1.0);
  EXPECT_EQ(world.placement, Placement::kWorld);
  EXPECT_EQ(annulus.placement, Placement::kAnnulus);
  ExpectHonestConvergence(world, o, "yard N=1");
  EXPECT_TRUE(world.converged_at.has_value());
  EXPECT_EQ(world.collisions, 0);
}

TEST(WorldTarget, TheDrivewaysFarEndWorkIsServedFromInsideIt) {
  const Region site = IssueDriveway();
  const Eigen::Vector2d peak(50, 99);
  const std::string json = PeakJson(peak, 300, 0.5, 0.1);
  const auto model = testing::MustModel(testing::MustMap(site, 6000), site, json);
  const Density density = testing::MustDensity(json);
  PlanOptions o;
  o.agents = 4;
  const CoveragePlan plan = MustPlan(*model, o);
  const Checked c = CheckTargets(site, density, plan, 2.0, &peak, "driveway N=4");
  std::printf("driveway N=4: worst ratio %.6f, owner %.3f m from its brute-force best, cost_world %.6g\n",
              c.worst_ratio, c.owner_distance, plan.cost_world);
  EXPECT_LE(c.owner_distance, 1.0);
  // The owner goes into the driveway (the paper's placement stops at its mouth), and the plan
  // costs less in the world than the paper's.
  EXPECT_GT(c.owner_target.y(), 65.0);
  o.placement = Placement::kAnnulus;
  const CoveragePlan paper = MustPlan(*model, o);
  o.placement = Placement::kWorld;
  std::printf("driveway N=4: owner's target (%.2f, %.2f); cost_world %.6g, the paper's placement %.6g\n",
              c.owner_target.x(), c.owner_target.y(), plan.cost_world, paper.cost_world);
  EXPECT_LT(plan.cost_world, paper.cost_world);
  ExpectHonestConvergence(plan, o, "driveway N=4");
  EXPECT_EQ(plan.collisions, 0);
}

TEST(WorldTarget, ACrowdedDrivewayKeepsRobotsApart) {
  // The issue's 13 agents 1 cm apart: weight 3000 at the far end, 16 robots of 0.35 m; the free
  // driveway is 3.3 m wide, so five parked across it wall off the targets beyond. On several
  // meshes (the targets move by centimetres between them): before robots could trade targets, the
  // graded mesh broke the separation on 6 of 9 meshes from 4000 to 12000 vertices (down to
  // 0.064 m), each time once a robot had waited its patience out behind such a wall or in a ring
  // of robots that wanted each other's places. With the trades, none of 12 from 3000 to 16000.
  absl::StatusOr<Region> site = FreeSpace(IssueDriveway(), 0.35);
  ASSERT_TRUE(site.ok()) << site.status();
  const std::string json = PeakJson({50, 99}, 3000, 0.5, 0.1);
  for (int vertices : {3000, 6000, 10000, 16000}) {
    SCOPED_TRACE(vertices);
    const auto model = testing::MustModel(testing::MustMap(*site, vertices), *site, json);
    PlanOptions o;
    o.agents = 16;
    o.robot_radius = 0.35;
    const CoveragePlan plan = MustPlan(*model, o);
    const double need = 2 * o.robot_radius + o.separation;
    std::printf("crowded driveway N=16, %d vertices: closest targets %.3f m apart (need %.2f), %d moved, %d crowded\n",
                vertices, MinPairDistance(plan.centroids), need, plan.separated_targets, plan.crowded_targets);
    EXPECT_GE(MinPairDistance(plan.centroids), need - 1e-9);
    EXPECT_GT(plan.separated_targets, 0);  // the minimisers were on top of each other
    EXPECT_EQ(plan.crowded_targets, 0);
    const PolygonPaths paths(*site);
    for (int i = 0; i < plan.agents; ++i) EXPECT_TRUE(paths.Contains(plan.centroids.row(i).transpose())) << i;
    std::printf(
        "crowded driveway N=16, %d vertices: closest approach on the way %.3f m, %d steps closer than %.2f m, %d "
        "target trades\n",
        vertices, plan.closest_approach, plan.close_approaches, need, plan.target_trades);
    EXPECT_EQ(plan.close_approaches, 0);
    EXPECT_GE(plan.closest_approach, need - 1e-9);
    EXPECT_GT(plan.target_trades, 0);
    ExpectHonestConvergence(plan, o, "crowded driveway");
    EXPECT_EQ(plan.collisions, 0);
    // After the trades every agent's path still ends where it stands, and every sector (its bar)
    // is in the charge of one agent.
    std::vector<int> charge(plan.agents, 0);
    for (const PlanBar& b : plan.bars) ++charge.at(b.agent);
    for (int i = 0; i < plan.agents; ++i) {
      EXPECT_EQ(charge[i], 1) << i;
      ASSERT_GT(plan.paths[i].rows(), 0);
      EXPECT_LT((plan.paths[i].bottomRows<1>() - plan.positions.row(i)).norm(), 1e-12) << i;
    }
  }
}

// A live session's loop as the server runs it (the dynamics, the world wish, the tracker, the
// setpoints kept apart) on the driveway: the far-end work's owner drives into the driveway, every
// target is the brute force's best of its own sector, every setpoint ends within 1 cm of its
// target, and no two setpoints ever come closer than the separation.
TEST(WorldTarget, ALiveSessionDrivesIntoTheDrivewayToTheBruteForceBest) {
  const Region site = IssueDriveway();
  const Eigen::Vector2d peak(50, 99);
  const std::string json = PeakJson(peak, 300, 0.5, 0.1);
  const std::shared_ptr<const AnnulusMap> map = testing::MustMap(site, 6000);
  const auto model = testing::MustModel(map, site, json);
  const Density density = testing::MustDensity(json);
  const std::vector<std::string> ids = {"a", "b", "c", "d"};
  LiveParams params;
  params.separation = 0.8;
  const Eigen::MatrixX2d depot = DepotPositions(model->map().inner_radius(), 4);
  absl::StatusOr<LiveCoverage> live = LiveCoverage::Create(model, params, ids, depot);
  ASSERT_TRUE(live.ok()) << live.status();
  ASSERT_TRUE(live->world_placement());
  SetpointRules rules;
  rules.period = 0.1;
  rules.max_speed = 2;
  absl::StatusOr<SetpointTracker> tracker = SetpointTracker::Create(map, rules);
  ASSERT_TRUE(tracker.ok()) << tracker.status();
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(tracker->Add(ids[i], depot.row(i).transpose(), 0).ok());
  const PolygonPaths& paths = model->paths();
  double closest = kInf, farthest = kInf;
  int periods = 0;
  for (; periods < 3000; ++periods) {
    live->Advance(rules.period);
    const LiveSnapshot wish = live->Snapshot();  // with the targets, as a frame has them
    std::vector<Setpoint> previous;
    for (const std::string& id : wish.ids) previous.push_back(tracker->Current(id));
    for (size_t i = 0; i < wish.ids.size(); ++i) {
      absl::StatusOr<Eigen::Vector2d> to = live->WorldWish(wish.ids[i], previous[i].world, rules.period);
      ASSERT_TRUE(to.ok()) << to.status();
      ASSERT_TRUE(paths.Visible(previous[i].world, *to)) << wish.ids[i] << " at period " << periods;
      tracker->NextInWorld(wish.ids[i], *to, paths, periods * rules.period);
    }
    KeepApart(*tracker, wish.ids, previous, params.separation, &paths);
    farthest = 0;
    for (size_t i = 0; i < wish.ids.size(); ++i) {
      const Setpoint& s = tracker->Current(wish.ids[i]);
      EXPECT_LE((s.world - previous[i].world).norm(), rules.max_speed * rules.period + 1e-9);
      ASSERT_TRUE(live->Report(wish.ids[i], s.annulus).ok());
      farthest = std::max(farthest, (s.world - wish.centroids_world.row(i).transpose()).norm());
      for (size_t j = 0; j < i; ++j)
        closest = std::min(closest, (s.world - tracker->Current(wish.ids[j]).world).norm());
    }
    if (farthest <= 0.01 && wish.imbalance <= 1e-4) break;
  }
  const LiveSnapshot now = live->Snapshot();
  std::printf(
      "live driveway N=4: %d periods, imbalance %.2e, farthest setpoint %.4f m from its target, closest pair %.3f m\n",
      periods, now.imbalance, farthest, closest);
  EXPECT_LE(now.imbalance, 1e-4);
  EXPECT_LE(farthest, 0.01);
  EXPECT_GE(closest, params.separation - 1e-9);
  // The live targets against the brute force over the sectors between the live bars.
  CoveragePlan as_plan;
  as_plan.agents = 4;
  as_plan.total_mass = now.total_mass;
  as_plan.centroids = now.centroids_world;
  for (int k = 0; k < 4; ++k) {
    PlanBar b;
    b.angle = now.bars[k];
    b.agent = k;
    b.pieces = model->BarPieces(now.bars[k]);
    as_plan.bars.push_back(b);
  }
  const Checked c = CheckTargets(site, density, as_plan, 2.0, &peak, "live driveway N=4");
  std::printf("live driveway N=4: worst ratio %.6f, owner's target (%.2f, %.2f), %.3f m from its brute-force best\n",
              c.worst_ratio, c.owner_target.x(), c.owner_target.y(), c.owner_distance);
  EXPECT_LE(c.owner_distance, 1.0);
  EXPECT_GT(c.owner_target.y(), 65.0);
}

struct CorpusCase {
  std::string name;
  Region site;
  Eigen::Vector2d far_end;
  int agents;
};

// Each generated site with a peak at the far end of its narrow part, planned and checked.
void CheckCorpus(const std::vector<CorpusCase>& cases) {
  for (const CorpusCase& c : cases) {
    const std::string json = PeakJson(c.far_end, 200, 1.0, 0.1);
    const auto model = testing::MustModel(testing::MustMap(c.site, 4000), c.site, json);
    const Density density = testing::MustDensity(json);
    PlanOptions o;
    o.agents = c.agents;
    const CoveragePlan plan = MustPlan(*model, o);
    const std::string label = c.name + " N=" + std::to_string(c.agents);
    const Checked checked = CheckTargets(c.site, density, plan, 2.5, &c.far_end, label);
    std::printf("%s: worst ratio %.6f, far-end owner %.3f m from its brute-force best, converged %s\n", label.c_str(),
                checked.worst_ratio, checked.owner_distance, plan.converged_at ? "yes" : "no");
    EXPECT_LE(checked.owner_distance, 1.0) << label;
    EXPECT_GE(MinPairDistance(plan.centroids), o.separation - 1e-9) << label;
    // Along the way too: no step brought two agents closer than the separation.
    EXPECT_EQ(plan.close_approaches, 0) << label << ": closest " << plan.closest_approach << " m";
    EXPECT_GE(plan.closest_approach, o.separation - 1e-9) << label;
    ExpectHonestConvergence(plan, o, label);
    EXPECT_EQ(plan.collisions, 0) << label;
  }
}

TEST(WorldTarget, GeneratedDrivewaysAgreeWithTheBruteForce) {
  std::vector<CorpusCase> cases;
  for (double ratio : {2.0, 4.0, 10.0}) {
    const double width = 4;
    cases.push_back({"driveway " + std::to_string(static_cast<int>(ratio)), testing::DrivewaySite(width, ratio),
                     Eigen::Vector2d(50, -width * ratio + 1), ratio == 10 ? 16 : 4});
  }
  CheckCorpus(cases);
}

TEST(WorldTarget, GeneratedCourtyardsAgreeWithTheBruteForce) {
  std::vector<CorpusCase> cases;
  for (double ratio : {2.0, 6.0}) {
    const double width = 5;
    cases.push_back({"courtyard " + std::to_string(static_cast<int>(ratio)), testing::CourtyardSite(width, ratio),
                     Eigen::Vector2d(50, 15), ratio == 6 ? 16 : 4});
  }
  CheckCorpus(cases);
}

TEST(WorldTarget, ASeparationTheSiteCannotHoldIsRefusedNamingIt) {
  // 64 discs 20 m across cannot fit in the 3,625 m^2 yard: refused at once rather than searched.
  const Region site = IssueYard();
  const auto model = testing::MustModel(testing::MustMap(site, 2000), site, kIssueYardDensity);
  PlanOptions o;
  o.agents = 64;
  o.separation = 20;
  const absl::StatusOr<CoveragePlan> plan = PlanCoverage(*model, o);
  ASSERT_FALSE(plan.ok());
  EXPECT_EQ(plan.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(plan.status().message().rfind("separation:", 0), 0u) << plan.status();
}

TEST(WorldTarget, TheMinimiserDescendsTheCostItReports) {
  // Sector by sector, the world minimiser is no worse than the annulus centroid it starts from,
  // and its gradient there vanishes or points out of the sector.
  const Region site = IssueYard();
  const auto model = testing::MustModel(testing::MustMap(site, 4000), site, kIssueYardDensity);
  PlanOptions o;
  o.agents = 3;
  o.placement = Placement::kAnnulus;
  const CoveragePlan annulus = MustPlan(*model, o);
  SectorQuadrature q(model->mass());
  std::vector<double> bars;
  for (const PlanBar& b : annulus.bars) bars.push_back(b.angle);
  // Bars as the quadrature wants them: increasing from the first, within one turn.
  for (size_t k = 1; k < bars.size(); ++k) {
    while (bars[k] <= bars[k - 1]) bars[k] += 2 * M_PI;
  }
  q.Update(bars);
  for (int k = 0; k < q.size(); ++k) {
    const Eigen::Vector2d start = annulus.centroids.row(annulus.bars[k].agent).transpose();
    const WorldTarget t = MinimiseSectorWorldCost(*model, q, k, {start});
    const SectorWorldCost at_start = EvaluateSectorWorldCost(*model, q, k, start, false);
    const SectorWorldCost at_end = EvaluateSectorWorldCost(*model, q, k, t.point, true);
    EXPECT_LE(t.value, at_start.value * (1 + 1e-12)) << k;
    EXPECT_NEAR(at_end.value, t.value, 1e-9 * t.value) << k;
    EXPECT_TRUE(InSector(*model, q, k, t.point)) << k;
    // A local minimum in the sector: no point along the Lloyd step that stays in it is lower.
    const Eigen::Vector2d step = -at_end.gradient / (2 * at_end.mass);
    for (double s : {1.0, 0.3, 0.1, 0.01, 0.001}) {
      const Eigen::Vector2d p = t.point + s * step;
      if (!InSector(*model, q, k, p)) continue;
      EXPECT_GE(EvaluateSectorWorldCost(*model, q, k, p, false).value, t.value * (1 - 1e-9)) << k << " at " << s;
    }
  }
}

}  // namespace
}  // namespace covplan
