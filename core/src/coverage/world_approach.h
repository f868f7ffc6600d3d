// Internal to covplan::coverage: a fleet's run to fixed world targets (world placement). Each
// agent follows its shortest path in the site (PolygonPaths), the length still to go shrinking at
// the to-centroid law's rate (kToCentroidRate x k_p per time unit) and never faster than the speed
// limit; a step ends at the path's next corner, so every step is a segment in sight, inside the
// free space. Agents are kept apart: a step that would bring two of them closer than min_distance
// (2 x robot radius + separation), and closer than they were, is not taken by one of them (the
// one with less of its way to go that is not held yet, never one parked on its target; the one
// farther from home is likelier bound deeper into a dead end); that one steps aside instead where it can (the same step
// turned by up to 90 degrees either way, in sight inside the free space, nearer its target and
// clear of the others: round a robot parked in a driveway), and its path is found again from
// there; else it waits a step where it is. One kept waiting kDetourAfter steps may also step
// round the other without getting nearer, its step turned by up to 150 degrees (along the other's
// circle of min_distance when the other stands straight ahead; backwards first where a wall leaves
// no room on the near side), and its count of waits runs on meanwhile. One held with no step
// aside nearer its target trades targets with the one in its way where that lowers the sum of
// their squared lengths to go: the fleet's robots are alike, so the places reached are the same,
// and neither a row of robots parked across a driveway (the parked one goes on to the farther
// target, the held one takes its place) nor a ring of robots that want each other's places stops
// the fleet. target_of() says who went where. So agents never approach each other below the
// distance;
// one kept waiting kPatience steps in a row (two meeting head-on in a passage too narrow to pass)
// goes on regardless (PathRecorder::closest reports how near any two came).
//
//   WorldApproach run(model, start_world, targets_world);
//   double left = run.Step(dt, rate, max_speed);   // metres, the largest still to go
#ifndef COVPLAN_COVERAGE_WORLD_APPROACH_H_
#define COVPLAN_COVERAGE_WORLD_APPROACH_H_

#include <vector>

#include <Eigen/Core>

#include "covplan/coverage/coverage_model.h"

namespace covplan {

class WorldApproach {
 public:
  // start, targets  N x 2 world metres, row for row.
  // min_distance  metres; 0 lets agents pass through each other.
  WorldApproach(const CoverageModel& model, const Eigen::MatrixX2d& start, const Eigen::MatrixX2d& targets,
                double min_distance = 0);

  // Steps an agent waits for another before it goes on regardless.
  static constexpr int kPatience = 200;
  // Steps an agent waits before it may step round the other without getting nearer its target.
  static constexpr int kDetourAfter = 20;

  // One step of dt time units; rate per time unit; max_speed metres per time unit, 0 for none.
  // Returns the largest remaining path length, metres.
  double Step(double dt, double rate, double max_speed);

  const Eigen::MatrixX2d& positions() const { return positions_; }
  // The target (a row of `targets`) agent i goes to now: i unless it traded targets with another.
  int target_of(int i) const { return target_of_[i]; }
  // Trades of targets between a held agent and a parked one.
  long trades() const { return trades_; }
  // Remaining path length of agent i, metres (infinite when its target cannot be reached).
  double Remaining(int i) const;
  double MaxRemaining() const;
  // Agent-steps spent waiting for another agent.
  long waits() const { return waits_; }
  // Steps taken aside round another agent.
  long sidesteps() const { return sidesteps_; }

 private:
  struct Route {
    std::vector<Eigen::Vector2d> points;  // the path's corners, then the target
    size_t next = 0;                      // the point being approached
    double after = 0;                     // length of the path beyond points[next]
    bool reachable = true;
  };
  // Moves agent i by one step of the approach law.
  void Advance(Route& r, int i, double dt, double rate, double max_speed);
  // Agent k, held back where it was, steps `length` metres aside towards its target where that
  // keeps it clear of the others, where they are and where they were (`before`, N x 2); with
  // `detour`, a step that gets it no nearer will do. False when no such step exists.
  bool SideStep(int k, const Eigen::Vector2d& intended, double length, const Eigen::MatrixX2d& before, bool detour);
  // Agent i is on its target, as far as the others can tell: within kParkedFraction x
  // min_distance of it (the approach law only tends to the target).
  bool Parked(int i) const;
  static constexpr double kParkedFraction = 0.25;
  // Two agents trade targets only when that lowers the sum of their squared lengths still to go
  // by this x min_distance^2.
  static constexpr double kTradeGain = 0.01;
  // Agent i's path again from where it stands.
  void Reroute(int i);
  // Agent k, held back by agent j, takes j's target and j takes k's where that lowers the sum of
  // their squared lengths to go (paths in the site) by kTradeGain x min_distance^2; false
  // otherwise.
  bool Trade(int k, int j);
  // Shortest paths from target row t (lazily, for all of them at once).
  const PolygonPaths::Field& FieldOf(int t);

  const PolygonPaths* paths_ = nullptr;
  Eigen::MatrixX2d targets_;
  std::vector<PolygonPaths::Field> to_target_;  // shortest paths from each target row (lazily)
  std::vector<int> target_of_;                  // the target row each agent goes to
  Eigen::MatrixX2d positions_;
  std::vector<Route> routes_;
  double min_distance_ = 0;
  std::vector<int> waiting_;    // steps each agent has waited in a row
  std::vector<char> detoured_;  // this step: went round another without getting nearer
  long waits_ = 0;
  long sidesteps_ = 0;
  long trades_ = 0;
};

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_WORLD_APPROACH_H_
