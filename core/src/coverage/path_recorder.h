// Internal to covplan::coverage: the world paths of a fleet's run and what the run may do. Each
// step of an agent in Xi is followed in the world along the exact preimage of its segment (through
// the chart's edge crossings), so every piece of a path lies in a triangle of the mesh, inside the
// site; a step is shortened until that preimage is no longer than max_speed x dt. A step across a
// slit is a walk round its obstacle (CoverageModel::GeodesicPreimage): taken whole in Xi, walked at
// max_speed over as many steps as it needs while the agent holds in Xi. Paths of the
// world baseline are the straight steps. Every recorded segment is checked against the site
// (PolygonPaths::Visible): one that leaves it is a collision, for every strategy. The polylines
// handed out are thinned (Douglas-Peucker at 1e-3 of the site's size) keeping only shortcuts that
// stay in the site.
//
//   PathRecorder paths(model, start_world, max_speed);
//   dynamics.SetStepLimiter(paths.MappedLimiter(dt));
//   paths.AppendMapped();   // after each step
#ifndef COVPLAN_COVERAGE_PATH_RECORDER_H_
#define COVPLAN_COVERAGE_PATH_RECORDER_H_

#include <functional>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "covplan/coverage/coverage_model.h"
#include "covplan/coverage/sector_dynamics.h"

namespace covplan {

class PathRecorder {
 public:
  // start  N x 2 world positions; max_speed  metres per time unit, 0 for none; min_distance
  // metres the agents should keep apart (close_approaches counts the steps that did not)
  PathRecorder(const CoverageModel& model, const Eigen::MatrixX2d& start, double max_speed, double min_distance = 0);

  // For dynamics in Xi: shortens agent i's step to the speed limit (measured along the world
  // preimage of the step's geodesic in Xi) and keeps that preimage for AppendMapped.
  StepLimiter MappedLimiter(double dt);
  // For dynamics in the world: shortens a straight step to the speed limit.
  StepLimiter WorldLimiter(double dt);
  // Records the steps the limiter last accepted (one per agent).
  void AppendMapped();
  // Records straight steps to these world positions (N x 2).
  void AppendWorld(const Eigen::MatrixX2d& world);

  const Eigen::MatrixX2d& world() const { return world_; }  // the agents' current positions
  std::vector<Eigen::MatrixX2d> Finish() const;
  const Eigen::VectorXd& lengths() const { return lengths_; }
  int collisions() const;
  // The smallest distance between two agents at the start or after any recorded step, metres
  // (infinite for one agent).
  double closest() const { return closest_; }
  // Recorded steps after which two agents were closer than min_distance and closer than before.
  int close_approaches() const { return close_approaches_; }

 private:
  void Append(int i, const Eigen::Vector2d& p);
  // The next `allowed` metres of agent i's backlog (all of it without a speed limit), taken off it.
  std::vector<Eigen::Vector2d> TakeFromBacklog(int i, double allowed);
  // After a step from `before` (N x 2) to world_.
  void MeasureClosest(const Eigen::MatrixX2d& before);

  const CoverageModel& model_;
  double max_speed_;
  Eigen::MatrixX2d world_;
  std::vector<std::vector<Eigen::Vector2d>> points_;
  std::vector<std::vector<Eigen::Vector2d>> pending_;  // the accepted steps' preimages
  // Per agent, the rest of a walk round an obstacle (a step across a slit) still to be made.
  std::vector<std::vector<Eigen::Vector2d>> backlog_;
  Eigen::VectorXd lengths_;
  std::vector<char> collided_;
  double min_distance_ = 0;
  double closest_ = std::numeric_limits<double>::infinity();
  int close_approaches_ = 0;
};

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_PATH_RECORDER_H_
