// LimitStep on random walks of wanted points in a site with an obstacle: every step within the
// speed, acceleration and turn-rate limits (checked from the positions, as a controller downstream
// would), every position in the free space, a reversal taken as a turn and not a jump, and a
// setpoint that reaches its goal at rest. PolygonPaths::FreeDistance against a brute-force march.
#include <cmath>
#include <cstdio>
#include <random>

#include <Eigen/Core>

#include <gtest/gtest.h>

#include "covplan/coverage/kinematic_limits.h"
#include "covplan/geometry/polygon_paths.h"
#include "testing/regions.h"

namespace covplan {
namespace {

using testing::MustRegion;
using testing::Points;

// A 40 m x 30 m yard with a 10 m x 6 m building in it.
Region Site() {
  const Points outer = {{0, 0}, {40, 0}, {40, 30}, {0, 30}};
  const Points building = {{15, 12}, {15, 18}, {25, 18}, {25, 12}};
  return MustRegion({outer, building});
}

TEST(KinematicLimits, FreeDistanceIsTheFirstWallOnTheRay) {
  const PolygonPaths paths(Site());
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> x(0, 40), y(0, 30), angle(-M_PI, M_PI);
  int tried = 0;
  while (tried < 300) {
    const Eigen::Vector2d p(x(rng), y(rng));
    if (!paths.Contains(p)) continue;
    ++tried;
    const double a = angle(rng);
    const Eigen::Vector2d u(std::cos(a), std::sin(a));
    const double d = paths.FreeDistance(p, u, 100);
    // Brute force: the first of 1 mm steps that leaves the domain.
    double march = 0;
    while (march < 100 && paths.Contains(p + (march + 1e-3) * u)) march += 1e-3;
    EXPECT_NEAR(d, march, 2e-3) << p.transpose() << " towards " << a;
  }
  // On the fence, facing out: nothing; facing in: across the yard.
  EXPECT_EQ(paths.FreeDistance({0, 5}, {-1, 0}, 100), 0);
  EXPECT_NEAR(paths.FreeDistance({0, 5}, {1, 0}, 100), 40, 1e-9);
  EXPECT_NEAR(paths.FreeDistance({0, 15}, {1, 0}, 100), 15, 1e-9);
  EXPECT_NEAR(paths.FreeDistance({0, 15}, {1, 0}, 4), 4, 1e-12);
}

struct Worst {
  double speed = 0, acceleration = 0, turn = 0;
};

// Drives a setpoint for `steps` periods through `wanted(k)` (a goal each step) and checks every
// step against the limits and the free space; returns the largest ratios to the limits.
template <typename Wanted>
Worst Drive(const PolygonPaths& paths, const KinematicLimits& limits, double dt, KinematicState s, int steps,
            Wanted wanted) {
  Worst worst;
  for (int k = 0; k < steps; ++k) {
    const Eigen::Vector2d goal = wanted(k, s);
    // The setpoint logic's own step: towards the goal, at most max_speed x dt.
    const Eigen::Vector2d to = goal - s.position;
    const Eigen::Vector2d step = to.norm() <= limits.max_speed * dt ? to : (limits.max_speed * dt / to.norm()) * to;
    const KinematicState next = LimitStep(s, s.position + step, goal, limits, dt, &paths);
    const Eigen::Vector2d v = (next.position - s.position) / dt;
    worst.speed = std::max(worst.speed, v.norm() / limits.max_speed);
    worst.acceleration = std::max(worst.acceleration, (v - s.velocity).norm() / dt / limits.max_acceleration);
    worst.turn =
        std::max(worst.turn, std::abs(std::remainder(next.heading - s.heading, 2 * M_PI)) / dt / limits.max_turn_rate);
    EXPECT_TRUE(paths.Contains(next.position)) << "step " << k << ": " << next.position.transpose();
    EXPECT_TRUE(paths.Visible(s.position, next.position)) << "step " << k;
    EXPECT_LT((next.velocity - v).norm(), 1e-9);
    s = next;
  }
  return worst;
}

TEST(KinematicLimits, RandomGoalsKeepEveryLimitAndTheFreeSpace) {
  const PolygonPaths paths(Site());
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> x(0, 40), y(0, 30), u01(0, 1);
  Worst all;
  for (int run = 0; run < 40; ++run) {
    KinematicLimits limits;
    limits.max_speed = 0.5 + 2 * u01(rng);
    limits.max_acceleration = 0.2 + 2 * u01(rng);
    limits.max_turn_rate = 0.3 + 3 * u01(rng);
    const double dt = run % 2 ? 0.1 : 0.05;
    KinematicState s;
    do {
      s.position = {x(rng), y(rng)};
    } while (!paths.Contains(s.position));
    s.heading = 2 * M_PI * u01(rng);
    Eigen::Vector2d goal = s.position;
    // A new goal every 2 s, anywhere in the site (in sight or not: the wanted point may lie across
    // the building, and the step towards it must still stay out of it).
    const Worst w = Drive(paths, limits, dt, s, 600, [&](int k, const KinematicState&) {
      if (k % static_cast<int>(2 / dt) == 0) {
        do {
          goal = {x(rng), y(rng)};
        } while (!paths.Contains(goal));
      }
      return goal;
    });
    all.speed = std::max(all.speed, w.speed);
    all.acceleration = std::max(all.acceleration, w.acceleration);
    all.turn = std::max(all.turn, w.turn);
  }
  std::printf("40 random runs of 600 steps: largest speed %.9f, acceleration %.9f, turn rate %.9f of the limits\n",
              all.speed, all.acceleration, all.turn);
  EXPECT_LE(all.speed, 1 + 1e-9);
  EXPECT_LE(all.acceleration, 1 + 1e-6);
  EXPECT_LE(all.turn, 1 + 1e-9);
}

TEST(KinematicLimits, AReversalIsATurnAndTheGoalIsReachedAtRest) {
  const PolygonPaths paths(Site());
  KinematicLimits limits;
  limits.max_speed = 1;
  limits.max_acceleration = 0.5;
  limits.max_turn_rate = 1;
  const double dt = 0.1;
  // At full speed eastwards, then the goal behind: it slows and turns, never jumps.
  KinematicState s;
  s.position = {5, 5};
  s.velocity = {1, 0};
  s.heading = 0;
  const Worst w = Drive(paths, limits, dt, s, 300, [](int, const KinematicState&) { return Eigen::Vector2d(3, 5); });
  EXPECT_LE(w.acceleration, 1 + 1e-6);
  EXPECT_LE(w.turn, 1 + 1e-9);
  KinematicState end = s;
  for (int k = 0; k < 300; ++k) {
    const Eigen::Vector2d goal(3, 5);
    const Eigen::Vector2d to = goal - end.position;
    const Eigen::Vector2d step = to.norm() <= dt ? to : (dt / to.norm()) * to;
    end = LimitStep(end, end.position + step, goal, limits, dt, &paths);
  }
  EXPECT_LT((end.position - Eigen::Vector2d(3, 5)).norm(), 0.05);
  EXPECT_LT(end.velocity.norm(), 1e-6);
  // Without any limit but the speed, the step is the wanted one.
  KinematicLimits none;
  none.max_speed = 1;
  const KinematicState free_step = LimitStep(s, {5.05, 5.05}, {9, 9}, none, dt, &paths);
  EXPECT_LT((free_step.position - Eigen::Vector2d(5.05, 5.05)).norm(), 1e-9);
}

// A speed limit lowered under a setpoint moving faster holds from the next step, past the
// acceleration limit: a cap, not a wish; from there the acceleration limit holds again.
TEST(KinematicLimits, ALoweredSpeedLimitHoldsAtOnce) {
  const PolygonPaths paths(Site());
  KinematicLimits limits;
  limits.max_speed = 0.3;
  limits.max_acceleration = 0.5;
  limits.max_turn_rate = 1;
  const double dt = 0.1;
  KinematicState s;
  s.position = {5, 5};
  s.velocity = {2, 0};
  s.heading = 0;
  KinematicState next = LimitStep(s, {7, 5}, {20, 5}, limits, dt, &paths);
  EXPECT_LE(next.velocity.norm(), 0.3 * (1 + 1e-9));
  EXPECT_GT(next.velocity.norm(), 0.29);
  for (int k = 0; k < 20; ++k) {
    const KinematicState after = LimitStep(next, next.position + Eigen::Vector2d(0.2, 0), {20, 5}, limits, dt, &paths);
    EXPECT_LE(after.velocity.norm(), 0.3 * (1 + 1e-9)) << k;
    EXPECT_LE((after.velocity - next.velocity).norm(), 0.5 * dt * (1 + 1e-6)) << k;
    next = after;
  }
}

}  // namespace
}  // namespace covplan
