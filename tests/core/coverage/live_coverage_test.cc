// LiveCoverage: a live session's dynamics with agents joining, leaving and reporting, and the
// density replaced while it runs.
#include "covplan/coverage/live_coverage.h"

#include <atomic>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "covplan/coverage/fleet_start.h"

#include "testing/maps.h"
#include "testing/regions.h"

namespace covplan {
namespace {

std::shared_ptr<const CoverageModel> YardModel(const std::string& density_json) {
  absl::StatusOr<CoverageModel> model = CoverageModel::Create(testing::YardMap(), testing::MustDensity(density_json));
  EXPECT_TRUE(model.ok()) << model.status();
  return std::make_shared<const CoverageModel>(std::move(*model));
}

LiveCoverage MustLive(std::shared_ptr<const CoverageModel> model, const std::vector<std::string>& ids) {
  absl::StatusOr<LiveCoverage> live =
      LiveCoverage::Create(model, {}, ids, DepotPositions(model->map().inner_radius(), static_cast<int>(ids.size())));
  EXPECT_TRUE(live.ok()) << live.status();
  return std::move(*live);
}

void Settle(LiveCoverage& live) {
  for (int k = 0; k < 400 && live.Snapshot().imbalance > 1e-6; ++k) live.Advance(1.0);
}

TEST(LiveCoverageTest, WorkloadsEqualiseAndStayEqualAfterLeaveAndJoin) {
  LiveCoverage live = MustLive(YardModel(R"({"type": "uniform"})"), {"a", "b", "c", "d"});
  Settle(live);
  LiveSnapshot s = live.Snapshot();
  EXPECT_LT(s.imbalance, 1e-6);
  EXPECT_NEAR(s.workloads.sum(), s.total_mass, 1e-9 * s.total_mass);

  ASSERT_TRUE(live.Remove("c").ok());
  s = live.Snapshot();
  EXPECT_EQ(s.ids.size(), 3u);
  EXPECT_EQ(std::count(s.ids.begin(), s.ids.end(), "c"), 0);
  EXPECT_GT(s.imbalance, 0.5);  // b's sector took c's: twice the others'
  Settle(live);
  EXPECT_LT(live.Snapshot().imbalance, 1e-6);

  ASSERT_TRUE(live.Join("c", Eigen::Vector2d(0, -0.8)).ok());
  s = live.Snapshot();
  EXPECT_EQ(s.ids.size(), 4u);
  EXPECT_NEAR(s.workloads.sum(), s.total_mass, 1e-9 * s.total_mass);
  for (size_t i = 1; i < s.bars.size(); ++i) EXPECT_GT(s.bars[i], s.bars[i - 1]);
  Settle(live);
  EXPECT_LT(live.Snapshot().imbalance, 1e-6);
}

TEST(LiveCoverageTest, RefusesWhatWouldBreakThePartition) {
  LiveCoverage live = MustLive(YardModel(R"({"type": "uniform"})"), {"a", "b"});
  EXPECT_EQ(live.Join("a", Eigen::Vector2d(0.7, 0)).code(), absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(live.Remove("zz").code(), absl::StatusCode::kNotFound);
  ASSERT_TRUE(live.Remove("a").ok());
  EXPECT_EQ(live.Remove("b").code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(live.SetGains(-1, 0.1).code(), absl::StatusCode::kInvalidArgument);
  // Every step is implicit: large gains are stable at the default step.
  EXPECT_TRUE(live.SetGains(0.03, 100).ok());
  EXPECT_EQ(live.dt(), kDefaultDt);
  absl::StatusOr<LiveCoverage> repeated =
      LiveCoverage::Create(YardModel(R"({"type": "uniform"})"), {}, {"x", "x"}, DepotPositions(0.5, 2));
  EXPECT_EQ(repeated.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(LiveCoverageTest, ReportMovesTheAgentAndTheNewDensityMovesTheBars) {
  LiveCoverage live = MustLive(YardModel(R"({"type": "uniform"})"), {"a", "b", "c"});
  Settle(live);
  const LiveSnapshot before = live.Snapshot();
  ASSERT_TRUE(live.Report("b", Eigen::Vector2d(-0.9, 0.1)).ok());
  const LiveSnapshot reported = live.Snapshot();
  const int b = static_cast<int>(std::find(reported.ids.begin(), reported.ids.end(), "b") - reported.ids.begin());
  EXPECT_NEAR(reported.agents_annulus(b, 0), -0.9, 1e-12);
  EXPECT_EQ(reported.bars, before.bars);

  ASSERT_TRUE(live.SetModel(YardModel(testing::YardMixtureJson())).ok());
  EXPECT_GT(live.Snapshot().imbalance, 0.05);
  Settle(live);
  const LiveSnapshot after = live.Snapshot();
  EXPECT_LT(after.imbalance, 1e-6);
  double moved = 0;
  for (size_t i = 0; i < after.bars.size(); ++i)
    moved = std::max(moved, std::abs(std::remainder(after.bars[i] - before.bars[i], 2 * M_PI)));
  EXPECT_GT(moved, 0.05);
}

// Back under imbalance 1e-3 after a loss, a rejoin or a density change, for 64 agents, within a
// bound that does not grow with the fleet (BarLaw::kNormalized): the README states it.
double TimeToRebalance(LiveCoverage& live) {
  double t = 0;
  while (live.Snapshot(true).imbalance > 1e-3 && t < 200) {
    live.Advance(0.1);
    t += 0.1;
  }
  return t;
}

TEST(LiveCoverageTest, SixtyFourAgentsRebalanceInBoundedTime) {
  std::vector<std::string> ids;
  for (int i = 0; i < 64; ++i) ids.push_back(absl::StrCat("r", i));
  LiveCoverage live = MustLive(YardModel(testing::YardMixtureJson()), ids);
  const double start = TimeToRebalance(live);
  EXPECT_LT(start, 15);
  ASSERT_TRUE(live.Remove("r17").ok());
  EXPECT_GT(live.Snapshot().imbalance, 0.5);
  const double loss = TimeToRebalance(live);
  ASSERT_TRUE(live.Join("r17", Eigen::Vector2d(0.1, -0.8)).ok());
  const double join = TimeToRebalance(live);
  ASSERT_TRUE(live.SetModel(YardModel(R"({"type": "gaussian_mixture", "floor": 0.05, "components": [
      {"weight": 5000, "mean": [110, 10], "covariance": [[40, 0], [0, 40]]}]})"))
                  .ok());
  const double density = TimeToRebalance(live);
  EXPECT_LT(loss, 12);
  EXPECT_LT(join, 12);
  EXPECT_LT(density, 15);
  EXPECT_LT(live.Snapshot().imbalance, 1e-3);
}

// The world targets searched elsewhere (TargetRequest, ComputeLiveTargets, AdoptTargets, as a
// server's worker does) are the ones searched in place, step for step; until a search comes back
// a new agent heads for its sector's annulus centroid in the site; a search of an older density,
// a cancelled one and an agent who left are not adopted.
TEST(LiveCoverageTest, TargetsSearchedElsewhereAreTheTargetsSearchedHere) {
  const std::vector<std::string> ids = {"a", "b", "c"};
  const std::shared_ptr<const CoverageModel> model = YardModel(testing::YardMixtureJson());
  LiveCoverage here = MustLive(model, ids);
  LiveCoverage there = MustLive(model, ids);
  there.set_external_targets(true);
  ASSERT_TRUE(here.world_placement());
  for (int step = 0; step < 12; ++step) {
    here.Advance(0.5);
    there.Advance(0.5);
    ASSERT_TRUE(there.AdoptTargets(ComputeLiveTargets(there.TargetRequest())));
    const LiveSnapshot a = here.Snapshot(), b = there.Snapshot();
    ASSERT_EQ(a.ids, b.ids);
    for (Eigen::Index i = 0; i < a.centroids_world.rows(); ++i) {
      EXPECT_EQ(a.centroids_world.row(i), b.centroids_world.row(i)) << "step " << step << ", agent " << a.ids[i];
    }
  }

  // Settled, the searches stop once every sector was searched from all its starts on these bars,
  // counted by the searches adopted: requests the owner dropped (its worker keeps only the newest)
  // count for nothing, however many.
  Settle(there);
  EXPECT_TRUE(there.TargetsBehind());
  for (int k = 0; k < 6; ++k) {
    there.Advance(1e-9);  // a step too short to move a bar by 1e-9 rad
    (void)there.TargetRequest();
  }
  EXPECT_TRUE(there.TargetsBehind());
  int requests = 0;
  std::vector<int> searched_from_all(ids.size(), 0);
  for (; requests < 10 && there.TargetsBehind(); ++requests) {
    there.Advance(1e-9);
    const LiveTargetRequest request = there.TargetRequest();
    for (size_t i = 0; i < ids.size(); ++i) searched_from_all[i] += request.multistart[i];
    ASSERT_TRUE(there.AdoptTargets(ComputeLiveTargets(request)));
  }
  EXPECT_FALSE(there.TargetsBehind());
  EXPECT_EQ(requests, 3);  // one per sector, each the next not yet searched from all its starts
  EXPECT_EQ(searched_from_all, std::vector<int>(ids.size(), 1));
  there.Advance(5.0);

  // A joining agent, before any search: its sector's annulus centroid, mapped to the site.
  ASSERT_TRUE(there.Join("d", Eigen::Vector2d(0.1, -0.8)).ok());
  const LiveSnapshot joined = there.Snapshot();
  const auto d = std::find(joined.ids.begin(), joined.ids.end(), "d") - joined.ids.begin();
  LiveParams annulus_params;
  annulus_params.placement = Placement::kAnnulus;
  absl::StatusOr<LiveCoverage> annulus = LiveCoverage::Resume(model, annulus_params, there.Snapshot(false));
  ASSERT_TRUE(annulus.ok()) << annulus.status();
  EXPECT_LT((joined.centroids_world.row(d) - annulus->Snapshot().centroids_world.row(d)).norm(), 1e-9);
  absl::StatusOr<Eigen::Vector2d> wish = there.WorldWish("d", joined.agents_world.row(d).transpose(), 0.5);
  ASSERT_TRUE(wish.ok()) << wish.status();
  EXPECT_TRUE(model->paths().Visible(joined.agents_world.row(d).transpose(), *wish));

  // What is not adopted: a search taken before a new density, a cancelled one, one that left.
  const LiveTargetRequest old_density = there.TargetRequest();
  ASSERT_TRUE(there.SetModel(YardModel(R"({"type": "uniform"})")).ok());
  EXPECT_TRUE(there.TargetsBehind());
  const LiveSnapshot before = there.Snapshot();
  EXPECT_FALSE(there.AdoptTargets(ComputeLiveTargets(old_density)));
  EXPECT_EQ(there.Snapshot().centroids_world, before.centroids_world);
  std::atomic<bool> cancel{true};
  const LiveTargets cancelled = ComputeLiveTargets(there.TargetRequest(), &cancel);
  EXPECT_FALSE(cancelled.complete);
  EXPECT_FALSE(there.AdoptTargets(cancelled));
  const LiveTargetRequest with_b = there.TargetRequest();
  ASSERT_TRUE(there.Remove("b").ok());
  ASSERT_TRUE(there.AdoptTargets(ComputeLiveTargets(with_b)));
  const LiveSnapshot after = there.Snapshot();
  EXPECT_EQ(after.ids.size(), 3u);
  EXPECT_EQ(after.centroids_world.rows(), 3);
  // Every target adopted lies in the site; a different density moved them.
  for (Eigen::Index i = 0; i < after.centroids_world.rows(); ++i) {
    EXPECT_TRUE(model->paths().Contains(after.centroids_world.row(i).transpose())) << after.ids[i];
  }
}

}  // namespace
}  // namespace covplan
