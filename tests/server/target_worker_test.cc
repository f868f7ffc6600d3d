// TargetWorker: a live session's world target searches on a thread of their own. What comes back
// is what the search gives on the caller's thread; a request waiting is replaced by a newer one;
// Stop cancels the search under way and later offers are dropped.
#include "covplan/server/target_worker.h"

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "covplan/coverage/fleet_start.h"
#include "covplan/coverage/live_coverage.h"
#include "testing/maps.h"

namespace covplan {
namespace {

std::shared_ptr<const CoverageModel> YardModel() {
  absl::StatusOr<CoverageModel> model =
      CoverageModel::Create(testing::YardMap(), testing::MustDensity(testing::YardMixtureJson()));
  EXPECT_TRUE(model.ok()) << model.status();
  return std::make_shared<const CoverageModel>(std::move(*model));
}

LiveCoverage MustLive(std::shared_ptr<const CoverageModel> model, int n) {
  std::vector<std::string> ids;
  for (int i = 0; i < n; ++i) ids.push_back(absl::StrCat("r", i));
  absl::StatusOr<LiveCoverage> live =
      LiveCoverage::Create(model, {}, ids, DepotPositions(model->map().inner_radius(), n));
  EXPECT_TRUE(live.ok()) << live.status();
  return std::move(*live);
}

// Takes the worker's next result, waiting for it (a search runs in milliseconds; the bound only
// turns a lost result into a failure instead of a hang).
std::optional<LiveTargets> TakeWithin(TargetWorker& worker, std::chrono::seconds bound) {
  const auto until = std::chrono::steady_clock::now() + bound;
  while (std::chrono::steady_clock::now() < until) {
    if (std::optional<LiveTargets> t = worker.Take()) return t;
    std::this_thread::yield();
  }
  return std::nullopt;
}

TEST(TargetWorker, GivesWhatTheSearchGivesHereAndTheNewestRequestWins) {
  LiveCoverage live = MustLive(YardModel(), 4);
  live.set_external_targets(true);
  TargetWorker worker("test");
  live.Advance(0.5);
  const LiveTargetRequest first = live.TargetRequest();
  worker.Offer(first);
  std::optional<LiveTargets> found = TakeWithin(worker, std::chrono::seconds(120));
  ASSERT_TRUE(found.has_value());
  const LiveTargets expected = ComputeLiveTargets(first);
  ASSERT_TRUE(found->complete);
  EXPECT_EQ(found->ids, expected.ids);
  EXPECT_EQ(found->points, expected.points);
  EXPECT_EQ(found->generation, first.generation);
  EXPECT_TRUE(live.AdoptTargets(*found));

  // Many offers while the worker is busy: the last one is searched, the ones between may be
  // skipped, and no result is older than one already taken.
  std::vector<LiveTargetRequest> offered;
  for (int k = 0; k < 20; ++k) {
    live.Advance(0.2);
    offered.push_back(live.TargetRequest());
    worker.Offer(offered.back());
  }
  const LiveTargets last = ComputeLiveTargets(offered.back());
  for (;;) {
    std::optional<LiveTargets> t = TakeWithin(worker, std::chrono::seconds(120));
    ASSERT_TRUE(t.has_value()) << "the newest request was never searched";
    if (t->points == last.points && t->ids == last.ids) break;
  }
  EXPECT_LE(worker.searches(), 21);
  EXPECT_GE(worker.searches(), 2);
}

TEST(TargetWorker, StopCancelsTheSearchAndDropsLaterOffers) {
  LiveCoverage live = MustLive(YardModel(), 64);
  live.set_external_targets(true);
  TargetWorker worker("test");
  worker.Offer(live.TargetRequest());  // 64 sectors, each from all its starts: a long search
  worker.Stop();                       // at once: the search stops between two sectors (it takes 100s of ms whole)
  EXPECT_EQ(worker.searches(), 0);
  const int64_t done = worker.searches();
  worker.Offer(live.TargetRequest());
  std::this_thread::yield();
  EXPECT_FALSE(worker.Take().has_value());
  EXPECT_EQ(worker.searches(), done);
  worker.Stop();  // twice is once
}

}  // namespace
}  // namespace covplan
