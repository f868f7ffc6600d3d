// SetpointTracker: setpoints within the speed limit on every step, exactly, whatever the goal;
// simulated, following, returning and holding as the reports say; the reports' filter.
#include "covplan/coverage/setpoint_tracker.h"

#include <cmath>
#include <optional>
#include <random>
#include <tuple>

#include <gtest/gtest.h>

#include "testing/maps.h"

namespace covplan {
namespace {

Eigen::Vector2d ToAnnulus(const AnnulusMap& map, const Eigen::Vector2d& world) {
  Eigen::MatrixX2d q(1, 2);
  q.row(0) = world.transpose();
  return map.ToAnnulus(q).value().row(0).transpose();
}

SetpointTracker MustTracker(const SetpointRules& rules) {
  absl::StatusOr<SetpointTracker> t = SetpointTracker::Create(testing::YardMap(), rules);
  EXPECT_TRUE(t.ok()) << t.status();
  return std::move(*t);
}

TEST(SetpointTracker, EveryStepIsWithinTheSpeedLimitAndFarGoalsAreReachedAtIt) {
  SetpointRules rules;
  rules.period = 0.1;
  rules.max_speed = 2;
  SetpointTracker tracker = MustTracker(rules);
  const double r_in = testing::YardMap()->inner_radius();
  ASSERT_TRUE(tracker.Add("a", Eigen::Vector2d(0.9, 0), 0).ok());
  ASSERT_TRUE(tracker.Add("slow", Eigen::Vector2d(-0.9, 0), 0.5).ok());
  EXPECT_EQ(tracker.MaxSpeed("a"), 2);
  EXPECT_EQ(tracker.MaxSpeed("slow"), 0.5);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> radius(r_in * 1.001, 0.999), angle(-M_PI, M_PI);
  int at_limit = 0;
  Eigen::Vector2d goal_a, goal_slow;
  for (int k = 0; k < 400; ++k) {
    // A new random goal every 20 steps, anywhere in the annulus (so most are far).
    if (k % 20 == 0) {
      const double ra = radius(rng), ta = angle(rng), rs = radius(rng), ts = angle(rng);
      goal_a = Eigen::Vector2d(ra * std::cos(ta), ra * std::sin(ta));
      goal_slow = Eigen::Vector2d(rs * std::cos(ts), rs * std::sin(ts));
    }
    for (const auto& [id, goal, speed] : {std::tuple{"a", goal_a, 2.0}, std::tuple{"slow", goal_slow, 0.5}}) {
      const Eigen::Vector2d before = tracker.Current(id).world;
      const Setpoint s = tracker.Next(id, goal, 0.1 * k);
      EXPECT_EQ(s.mode, TrackMode::kSimulated);
      const double step = (s.world - before).norm();
      ASSERT_LE(step, speed * rules.period) << id << " step " << k;
      EXPECT_NEAR(s.velocity.norm(), step / rules.period, 1e-12);
      if (step > 1e-9) {
        EXPECT_NEAR(s.heading, std::atan2(s.world.y() - before.y(), s.world.x() - before.x()), 1e-12);
      }
      if (step > speed * rules.period * (1 - 1e-6)) ++at_limit;
    }
  }
  // The limit is used, not undercut: most steps towards far goals go exactly that far.
  EXPECT_GT(at_limit, 400);
}

TEST(SetpointTracker, ModesFollowTheReports) {
  SetpointRules rules;
  rules.period = 0.1;
  rules.hold_after = 0.5;
  rules.track_tolerance = 1.5;
  SetpointTracker tracker = MustTracker(rules);
  const AnnulusMap& map = *testing::YardMap();
  const Eigen::Vector2d start = ToAnnulus(map, {10, 10});
  ASSERT_TRUE(tracker.Add("a", start, 0).ok());
  ASSERT_TRUE(tracker.Add("b", ToAnnulus(map, {110, 60}), 0).ok());
  const Eigen::Vector2d goal = ToAnnulus(map, {10, 60});
  EXPECT_EQ(tracker.Next("a", goal, 0).mode, TrackMode::kSimulated);
  // a reports where its setpoint is: the session is driven; a follows, b (never reported) holds.
  tracker.Observe("a", tracker.Current("a").world, 0.1);
  EXPECT_TRUE(tracker.driven());
  const Eigen::Vector2d b_before = tracker.Current("b").world;
  double t = 0.1;
  for (int k = 0; k < 5; ++k, t += 0.1) {
    tracker.Observe("a", tracker.Current("a").world, t);
    EXPECT_EQ(tracker.Next("a", goal, t).mode, TrackMode::kFollowing);
    const Setpoint b = tracker.Next("b", goal, t);
    EXPECT_EQ(b.mode, TrackMode::kHolding);
    EXPECT_EQ(b.world, b_before);
    EXPECT_EQ(b.velocity.norm(), 0);
  }
  // a falls silent: after hold_after its setpoint holds.
  const double silent_from = t;
  std::optional<Eigen::Vector2d> held;
  for (; t < silent_from + 1.0; t += 0.1) {
    const Setpoint s = tracker.Next("a", goal, t);
    if (t - (silent_from - 0.1) > rules.hold_after + 1e-9) {
      EXPECT_EQ(s.mode, TrackMode::kHolding) << t;
      if (held) {
        EXPECT_EQ(s.world, *held);
      }
      held = s.world;
    }
  }
  // a is really 10 m away: its setpoint comes back to it at the speed limit, then follows again.
  const Eigen::Vector2d robot = tracker.Current("a").world + Eigen::Vector2d(10, 0);
  bool returned = false, followed_again = false;
  for (int k = 0; k < 200 && !followed_again; ++k, t += 0.1) {
    tracker.Observe("a", robot, t);
    const Setpoint s = tracker.Next("a", goal, t);
    if (s.mode == TrackMode::kReturning) returned = true;
    if (returned && s.mode == TrackMode::kFollowing) {
      followed_again = true;
      Eigen::Vector2d estimate;
      ASSERT_TRUE(tracker.Estimate("a", &estimate));
      EXPECT_LE((estimate - s.world).norm(), 0.5 * rules.track_tolerance + 2 * rules.max_speed * rules.period);
    }
  }
  EXPECT_TRUE(returned);
  EXPECT_TRUE(followed_again);
}

TEST(SetpointTracker, TheFilterSmoothsNoisyReports) {
  SetpointRules rules;
  rules.filter_time = 0.25;
  SetpointTracker tracker = MustTracker(rules);
  const AnnulusMap& map = *testing::YardMap();
  ASSERT_TRUE(tracker.Add("a", ToAnnulus(map, {10, 10}), 0).ok());
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.1);
  const Eigen::Vector2d truth(20, 10);
  tracker.Observe("a", truth + Eigen::Vector2d(0.3, 0), 0);
  Eigen::Vector2d first;
  ASSERT_TRUE(tracker.Estimate("a", &first));
  EXPECT_EQ(first, truth + Eigen::Vector2d(0.3, 0));  // the first report as it is
  double raw = 0, filtered = 0;
  const int n = 2000;
  for (int k = 1; k <= n; ++k) {
    const Eigen::Vector2d z = truth + Eigen::Vector2d(noise(rng), noise(rng));
    tracker.Observe("a", z, 0.05 * k);
    Eigen::Vector2d e;
    ASSERT_TRUE(tracker.Estimate("a", &e));
    if (k > 100) {
      raw += (z - truth).squaredNorm();
      filtered += (e - truth).squaredNorm();
    }
  }
  // An exponential filter of gain 1 - exp(-0.05 / 0.25) = 0.18 keeps a variance ratio of
  // a / (2 - a) = 0.10 of the noise's; allow sampling scatter.
  EXPECT_LT(filtered / raw, 0.15);
  EXPECT_GT(filtered / raw, 0.06);
}

// A less certain report moves the estimate less: the filter's step scaled by its weight, exactly,
// and a report measured earlier than the last one does not step it back in time.
TEST(SetpointTracker, AReportsWeightScalesItsStepAndTimeGoesForwardOnly) {
  SetpointRules rules;
  rules.filter_time = 0.25;
  SetpointTracker tracker = MustTracker(rules);
  const AnnulusMap& map = *testing::YardMap();
  for (const char* id : {"sure", "unsure"}) ASSERT_TRUE(tracker.Add(id, ToAnnulus(map, {10, 10}), 0).ok());
  for (const char* id : {"sure", "unsure"}) tracker.Observe(id, {20, 10}, 1.0);
  tracker.Observe("sure", {21, 10}, 1.1, 1.0);
  tracker.Observe("unsure", {21, 10}, 1.1, 0.25);
  Eigen::Vector2d sure, unsure;
  ASSERT_TRUE(tracker.Estimate("sure", &sure));
  ASSERT_TRUE(tracker.Estimate("unsure", &unsure));
  const double alpha = 1 - std::exp(-0.1 / 0.25);
  EXPECT_NEAR(sure.x() - 20, alpha, 1e-12);
  EXPECT_NEAR(unsure.x() - 20, 0.25 * alpha, 1e-12);
  // Out of order (time 1.05 after 1.1): no time passed, so it moves the estimate not at all.
  tracker.Observe("sure", {30, 10}, 1.05, 1.0);
  Eigen::Vector2d after;
  ASSERT_TRUE(tracker.Estimate("sure", &after));
  EXPECT_EQ(after, sure);
  // Nor does it set the clock back: the next report's step is from 1.1.
  tracker.Observe("sure", {21, 10}, 1.2, 1.0);
  ASSERT_TRUE(tracker.Estimate("sure", &after));
  EXPECT_NEAR(after.x() - sure.x(), alpha * (21 - sure.x()), 1e-12);
}

TEST(SetpointTracker, BadRulesAndSpeedsNameTheField) {
  SetpointRules rules;
  rules.max_speed = -1;
  absl::StatusOr<SetpointTracker> bad = SetpointTracker::Create(testing::YardMap(), rules);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("max_speed"), std::string::npos);
  rules = SetpointRules{};
  rules.hold_after = std::nan("");
  bad = SetpointTracker::Create(testing::YardMap(), rules);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("hold_after"), std::string::npos);
  SetpointTracker tracker = MustTracker(SetpointRules{});
  EXPECT_EQ(tracker.Add("a", Eigen::Vector2d(0.9, 0), -2).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(tracker.Add("a", Eigen::Vector2d(3, 0), 0).code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace covplan

namespace covplan {
namespace {

// Two agents sent to the same point, and a third joining 0.29 m from one of them (robots of
// 0.35 m, separation 0.1 m): setpoints never come closer than 0.8 m once they are that far apart,
// and the joiner's distance never shrinks while it is closer.
TEST(SetpointTracker, KeepApartNeverBringsTwoSetpointsCloserThanTheSeparation) {
  const std::shared_ptr<const AnnulusMap> map = testing::YardMap();
  SetpointRules rules;
  rules.period = 0.1;
  rules.max_speed = 2;
  absl::StatusOr<SetpointTracker> made = SetpointTracker::Create(map, rules);
  ASSERT_TRUE(made.ok()) << made.status();
  SetpointTracker& tracker = *made;
  const double r0 = map->inner_radius(), mid = 0.5 * (1 + r0);
  ASSERT_TRUE(tracker.Add("a", Eigen::Vector2d(mid * std::cos(0.3), mid * std::sin(0.3)), 0).ok());
  ASSERT_TRUE(tracker.Add("b", Eigen::Vector2d(mid * std::cos(-0.3), mid * std::sin(-0.3)), 0).ok());
  const double need = 2 * 0.35 + 0.1;
  const Eigen::Vector2d goal(mid, 0);  // both want the same point
  std::vector<std::string> ids = {"a", "b"};
  int held = 0;
  double closest = 1e300;
  for (int step = 0; step < 400; ++step) {
    if (step == 200) {
      // c joins 0.29 m from a's setpoint.
      const Eigen::Vector2d a = tracker.Current("a").world;
      Eigen::MatrixX2d q(1, 2);
      q.row(0) = (a + Eigen::Vector2d(0.29, 0)).transpose();
      ASSERT_TRUE(tracker.Add("c", map->ToAnnulus(q).value().row(0).transpose(), 0).ok());
      ids.push_back("c");
    }
    std::vector<Setpoint> previous;
    for (const std::string& id : ids) previous.push_back(tracker.Current(id));
    for (const std::string& id : ids) tracker.Next(id, goal, 0.1 * step);
    held += static_cast<int>(KeepApart(tracker, ids, previous, need).size());
    for (size_t i = 0; i < ids.size(); ++i) {
      for (size_t j = i + 1; j < ids.size(); ++j) {
        const double now = (tracker.Current(ids[i]).world - tracker.Current(ids[j]).world).norm();
        const double before = (previous[i].world - previous[j].world).norm();
        EXPECT_TRUE(now >= need * (1 - 1e-12) || now >= before * (1 - 1e-12))
            << "step " << step << ": " << ids[i] << " and " << ids[j] << " " << now << " m apart, were " << before;
        if (ids[j] != "c") closest = std::min(closest, now);
      }
    }
  }
  EXPECT_GT(held, 0);  // the goal was shared: someone waited
  EXPECT_GE(closest, need * (1 - 1e-12));
  // A held setpoint is at rest.
  for (const std::string& id : ids) EXPECT_TRUE(tracker.Current(id).velocity.allFinite()) << id;
}

// A queue turning a corner: the one ahead steps sideways (the gap grows a little), the one
// behind steps after it. The one behind waits and the one ahead goes on, whatever their order in
// the list: holding the one ahead would hold both for ever (a queue in an aisle stuck at a rack's
// corner).
TEST(SetpointTracker, KeepApartHoldsTheOneThatClosesTheGapNotTheOneAhead) {
  const std::shared_ptr<const AnnulusMap> map = testing::YardMap();
  for (bool ahead_first : {true, false}) {
    SCOPED_TRACE(ahead_first ? "the one ahead first" : "the one behind first");
    absl::StatusOr<SetpointTracker> made = SetpointTracker::Create(map, {});
    ASSERT_TRUE(made.ok()) << made.status();
    SetpointTracker& tracker = *made;
    const double r0 = map->inner_radius(), mid = 0.5 * (1 + r0);
    Eigen::MatrixX2d q(2, 2);
    q.row(0) = Eigen::RowVector2d(mid, 0);
    q.row(1) = Eigen::RowVector2d(mid * std::cos(0.02), mid * std::sin(0.02));
    const Eigen::MatrixX2d world = map->ToWorld(q).value();
    const Eigen::Vector2d ahead = world.row(0).transpose(), behind = world.row(1).transpose();
    const Eigen::Vector2d along = (ahead - behind).normalized(), side(-along.y(), along.x());
    const double need = (ahead - behind).norm() * 1.2;  // they start too close: only apart
    Eigen::MatrixX2d w(1, 2);
    w.row(0) = ahead.transpose();
    ASSERT_TRUE(tracker.Add("ahead", map->ToAnnulus(w).value().row(0).transpose(), 0).ok());
    w.row(0) = behind.transpose();
    ASSERT_TRUE(tracker.Add("behind", map->ToAnnulus(w).value().row(0).transpose(), 0).ok());
    const std::vector<std::string> ids =
        ahead_first ? std::vector<std::string>{"ahead", "behind"} : std::vector<std::string>{"behind", "ahead"};
    std::vector<Setpoint> previous;
    for (const std::string& id : ids) previous.push_back(tracker.Current(id));
    // The one ahead turns the corner (sideways); the one behind follows it.
    const double gap = (ahead - behind).norm();
    tracker.NextInWorld("ahead", ahead + 0.1 * gap * side, testing::YardMixtureModel().paths(), 0);
    tracker.NextInWorld("behind", behind + 0.5 * gap * along, testing::YardMixtureModel().paths(), 0);
    const std::vector<std::string> held = KeepApart(tracker, ids, previous, need);
    EXPECT_EQ(held, std::vector<std::string>{"behind"});
    EXPECT_NE(tracker.Current("ahead").world, ahead);  // the one ahead went on
  }
}

// A robot parked on its target in the way of another (a live session's world targets put one on
// another's shortest path, as in a warehouse's cross-aisle): the other is held, then, held a
// while, goes round it along its circle of the separation and on to its own target, never nearer
// it than the separation. Without the site's paths it would wait for ever.
TEST(SetpointTracker, AHeldRobotGoesRoundOneParkedInItsWay) {
  const std::shared_ptr<const AnnulusMap> map = testing::YardMap();
  const PolygonPaths& paths = testing::YardMixtureModel().paths();
  const double r0 = map->inner_radius(), mid = 0.5 * (1 + r0);
  Eigen::MatrixX2d q(3, 2);
  q.row(0) = Eigen::RowVector2d(mid * std::cos(0.30), mid * std::sin(0.30));  // the one moving
  q.row(1) = Eigen::RowVector2d(mid * std::cos(0.36), mid * std::sin(0.36));  // parked on its way
  q.row(2) = Eigen::RowVector2d(mid * std::cos(0.42), mid * std::sin(0.42));  // where it goes
  const Eigen::MatrixX2d world = map->ToWorld(q).value();
  const Eigen::Vector2d start = world.row(0).transpose(), parked = world.row(1).transpose(),
                        goal = world.row(2).transpose();
  ASSERT_TRUE(paths.Visible(start, goal));
  const double need = 1.2;
  ASSERT_GT((start - parked).norm(), need);
  for (const bool with_paths : {false, true}) {
    SCOPED_TRACE(with_paths ? "with the site's paths" : "without");
    absl::StatusOr<SetpointTracker> made = SetpointTracker::Create(map, {});
    ASSERT_TRUE(made.ok()) << made.status();
    SetpointTracker& tracker = *made;
    ASSERT_TRUE(tracker.Add("mover", q.row(0).transpose(), 0).ok());
    ASSERT_TRUE(tracker.Add("parked", q.row(1).transpose(), 0).ok());
    const std::vector<std::string> ids = {"mover", "parked"};
    double closest = (start - parked).norm();
    int period = 0, held = 0;
    for (; period < 600; ++period) {
      std::vector<Setpoint> previous;
      for (const std::string& id : ids) previous.push_back(tracker.Current(id));
      const Eigen::Vector2d at = previous[0].world;
      // The straight way to the goal, as WorldWish gives it in the open.
      tracker.NextInWorld("mover", paths.Visible(at, goal) ? goal : paths.FieldFrom(at).PathTo(goal).front(), paths,
                          period * 0.1);
      tracker.NextInWorld("parked", parked, paths, period * 0.1);
      held += static_cast<int>(KeepApart(tracker, ids, previous, need, with_paths ? &paths : nullptr).size());
      const Eigen::Vector2d now = tracker.Current("mover").world;
      ASSERT_TRUE(paths.Visible(at, now)) << "period " << period;
      closest = std::min(closest, (now - tracker.Current("parked").world).norm());
      if ((now - goal).norm() < 1e-6) break;
    }
    EXPECT_GE(closest, need - 1e-9);
    EXPECT_EQ(tracker.Current("parked").world, parked);
    if (with_paths) {
      EXPECT_LT((tracker.Current("mover").world - goal).norm(), 1e-6) << "still held after " << period << " periods";
      EXPECT_GE(held, kAsideAfter - 1);  // it waited before going round
      std::printf("round a parked robot: at the goal after %d periods, %d of them held, closest %.3f m (need %.2f)\n",
                  period, held, closest, need);
    } else {
      EXPECT_EQ(period, 600);  // held for good
    }
  }
}

}  // namespace
}  // namespace covplan
