// A live session on a site with several obstacles: a warehouse of 12 rack blocks driven by 12
// agents that follow their world wishes step by step, as a fleet would. No step crosses a rack,
// the workloads balance, and the bars come in pieces round the racks.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "covplan/coverage/fleet_start.h"
#include "covplan/coverage/live_coverage.h"
#include "testing/maps.h"
#include "testing/regions.h"

namespace covplan {
namespace {

// Drives `agents` world-placement agents from the depot, each following its world wish step by
// step as a fleet would, until balanced with every agent within 5 cm of its target (or 600
// steps). No step may cross an obstacle. Then: balanced, every agent at its target, every
// centroid in the free space, and (`cut`) the obstacles cut the bars. Returns the last snapshot.
LiveSnapshot ExpectBalancedLive(const std::shared_ptr<const CoverageModel>& model, int agents, const char* name,
                                bool cut) {
  std::vector<std::string> ids;
  for (int k = 0; k < agents; ++k) ids.push_back("r" + std::to_string(k));
  const Eigen::MatrixX2d start = DepotPositions(model->map().inner_radius(), agents);
  absl::StatusOr<LiveCoverage> live = LiveCoverage::Create(model, {}, ids, start);
  EXPECT_TRUE(live.ok()) << live.status();
  if (!live.ok()) return {};
  EXPECT_TRUE(live->world_placement());
  absl::StatusOr<Eigen::MatrixX2d> world = model->map().ToWorld(start);
  EXPECT_TRUE(world.ok()) << world.status();
  if (!world.ok()) return {};
  std::map<std::string, Eigen::Vector2d> at;
  for (int k = 0; k < agents; ++k) at[ids[k]] = world->row(k).transpose();
  const auto begin = std::chrono::steady_clock::now();
  const double dt = 0.5;
  int steps = 0;
  double travelled = 0;
  for (; steps < 600; ++steps) {
    live->Advance(dt);
    for (const std::string& id : ids) {
      absl::StatusOr<Eigen::Vector2d> next = live->WorldWish(id, at[id], dt);
      EXPECT_TRUE(next.ok()) << next.status();
      if (!next.ok()) return {};
      if (!model->paths().Visible(at[id], *next)) {
        ADD_FAILURE() << id << " at step " << steps << " from (" << at[id].transpose() << ") to (" << next->transpose()
                      << ") crosses an obstacle";
        return {};
      }
      travelled += (*next - at[id]).norm();
      at[id] = *next;
    }
    if (steps % 20 != 0) continue;
    // Balanced and every agent at its target (along its shortest path round the obstacles).
    const LiveSnapshot now = live->Snapshot();
    double farthest = 0;
    for (size_t k = 0; k < now.ids.size(); ++k) {
      farthest = std::max(farthest, model->paths().Distance(at[now.ids[k]], now.centroids_world.row(k).transpose()));
    }
    if (now.imbalance < 1e-6 && farthest < 0.05) break;
  }
  const LiveSnapshot s = live->Snapshot();
  for (size_t k = 0; k < s.ids.size(); ++k) {
    EXPECT_LT(model->paths().Distance(at[s.ids[k]], s.centroids_world.row(k).transpose()), 0.05) << s.ids[k];
  }
  std::printf("%s, %d agents: imbalance %.2e after %d steps, %.0f m driven, %.2f s\n", name, agents, s.imbalance, steps,
              travelled, std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count());
  EXPECT_LT(s.imbalance, 1e-6);
  EXPECT_NEAR(s.workloads.sum(), s.total_mass, 1e-9 * s.total_mass);
  size_t pieces = 0;
  for (double bar : s.bars) {
    const std::vector<Eigen::MatrixX2d> p = model->BarPieces(bar);
    EXPECT_FALSE(p.empty());
    pieces += p.size();
  }
  if (cut) {
    EXPECT_GT(pieces, s.bars.size());
  }
  for (Eigen::Index i = 0; i < s.centroids_world.rows(); ++i)
    EXPECT_TRUE(model->paths().Contains(s.centroids_world.row(i).transpose())) << i;
  return s;
}

TEST(SlitLiveTest, TwelveAgentsInAWarehouseBalanceWithoutCrossingARack) {
  const Region site = testing::Warehouse(12);
  const std::shared_ptr<const CoverageModel> model =
      testing::MustModel(testing::MustMap(site, 12000), site,
                         R"({"type": "gaussian_mixture", "floor": 0.1, "components": [
          {"weight": 300, "mean": [12, 30], "covariance": [[20, 0], [0, 60]]}]})");
  ASSERT_NE(model, nullptr);
  ExpectBalancedLive(model, 12, "warehouse", /*cut=*/true);
}

// A live session on a site of several obstacles with deep bays cut off as narrow parts (the
// fence's driveway, the centre building's courtyard), work piled in both: balanced, and agents
// go up into both bays.
TEST(SlitLiveTest, AgentsGoUpTheDeepBaysOfASiteWithSeveralObstacles) {
  const Region site = testing::BaysSite();
  const std::shared_ptr<const AnnulusMap> map = testing::MustMap(site, 10000);
  ASSERT_NE(map, nullptr);
  ASSERT_EQ(map->narrow_parts().size(), 2u);
  const std::shared_ptr<const CoverageModel> model =
      testing::MustModel(map, site, R"({"type": "gaussian_mixture", "floor": 0.02, "components": [
          {"weight": 1500, "mean": [56, 40], "covariance": [[1, 0], [0, 30]]},
          {"weight": 1500, "mean": [70, 125], "covariance": [[2, 0], [0, 20]]}]})");
  ASSERT_NE(model, nullptr);
  const LiveSnapshot s = ExpectBalancedLive(model, 8, "yard with bays", /*cut=*/false);
  bool in_driveway = false, in_courtyard = false;
  for (Eigen::Index i = 0; i < s.centroids_world.rows(); ++i) {
    const Eigen::Vector2d c = s.centroids_world.row(i).transpose();
    in_driveway |= c.y() > 100;
    in_courtyard |= c.x() > 54 && c.x() < 58 && c.y() > 25 && c.y() < 60;
  }
  EXPECT_TRUE(in_driveway);
  EXPECT_TRUE(in_courtyard);
}

// The annulus placement (the paper's) and the barrier metric move the dynamics' agents in Xi,
// across slits: the fleet follows each agent's image by the site's shortest path, at a speed
// limit, and reports where it is (which puts the dynamics' agent there). No step crosses a rack,
// and the fleet ends balanced at the images of the annulus centroids.
TEST(SlitLiveTest, TheAnnulusPlacementAndTheBarrierAreFollowedRoundTheRacks) {
  const Region site = testing::Warehouse(6);
  // Several meshes: on some (11k and 14k vertices before the walk was held till arrival) a step
  // of the dynamics along a slit landed on either side of it by turns, and a robot went back and
  // forth round a rack's corner for good.
  for (int vertices : {8000, 11000, 14000}) {
    SCOPED_TRACE(vertices);
    const std::shared_ptr<const CoverageModel> model =
        testing::MustModel(testing::MustMap(site, vertices), site, R"({"type": "uniform"})");
    ASSERT_NE(model, nullptr);
    std::vector<std::string> ids;
    for (int k = 0; k < 6; ++k) ids.push_back("r" + std::to_string(k));
    const Eigen::MatrixX2d start = DepotPositions(model->map().inner_radius(), 6);
    for (const SectorMetric metric : {SectorMetric::kLength, SectorMetric::kEuclideanBarrier}) {
      SCOPED_TRACE(metric == SectorMetric::kLength ? "annulus placement" : "barrier metric");
      LiveParams params;
      params.placement = Placement::kAnnulus;
      params.sector.metric = metric;
      absl::StatusOr<LiveCoverage> live = LiveCoverage::Create(model, params, ids, start);
      ASSERT_TRUE(live.ok()) << live.status();
      EXPECT_FALSE(live->world_placement());
      ASSERT_TRUE(live->follows_in_world());
      absl::StatusOr<Eigen::MatrixX2d> world = model->map().ToWorld(start);
      ASSERT_TRUE(world.ok()) << world.status();
      std::map<std::string, Eigen::Vector2d> at;
      for (int k = 0; k < 6; ++k) at[ids[k]] = world->row(k).transpose();
      const double dt = 0.25, max_step = 1.0;  // 4 m/s
      double farthest = 0;
      int steps = 0;
      LiveSnapshot now;
      int behind_a_rack = 0;  // steps whose agent image a straight move could not reach
      for (; steps < 2000; ++steps) {
        live->Advance(dt);
        const LiveSnapshot images = live->Snapshot(false);
        for (size_t k = 0; k < images.ids.size(); ++k) {
          behind_a_rack += !model->paths().Visible(at[images.ids[k]], images.agents_world.row(k).transpose());
        }
        for (const std::string& id : ids) {
          absl::StatusOr<Eigen::Vector2d> wish = live->WorldWish(id, at[id], dt);
          ASSERT_TRUE(wish.ok()) << wish.status();
          Eigen::Vector2d next = *wish;
          if ((next - at[id]).norm() > max_step) next = at[id] + max_step / (next - at[id]).norm() * (next - at[id]);
          ASSERT_TRUE(model->paths().Visible(at[id], next)) << id << " at step " << steps << " crosses a rack";
          at[id] = next;
          absl::StatusOr<Eigen::MatrixX2d> image = model->map().ToAnnulus(Eigen::RowVector2d(next.transpose()));
          ASSERT_TRUE(image.ok()) << image.status();
          ASSERT_TRUE(live->Report(id, image->row(0).transpose()).ok());
        }
        if (steps % 20 != 0) continue;
        now = live->Snapshot();
        farthest = 0;
        for (size_t k = 0; k < now.ids.size(); ++k) {
          farthest =
              std::max(farthest, model->paths().Distance(at[now.ids[k]], now.centroids_world.row(k).transpose()));
        }
        if (now.imbalance < 1e-6 && farthest < 0.05) break;
      }
      std::printf(
          "6 racks, annulus dynamics followed in the site: imbalance %.2e, farthest %.3f m after %d steps, %d of them "
          "with an agent's image behind a rack\n",
          now.imbalance, farthest, steps, behind_a_rack);
      EXPECT_GT(behind_a_rack, 0);  // the dynamics did step across slits
      EXPECT_LT(now.imbalance, 1e-6);
      EXPECT_LT(farthest, 0.05);
    }
  }
}

}  // namespace
}  // namespace covplan
