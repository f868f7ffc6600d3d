// Internal to covplan::coverage: a fleet's run to fixed world targets (world placement). Each
// agent follows its shortest path in the site (PolygonPaths), the length still to go shrinking at
// the to-centroid law's rate (kToCentroidRate x k_p per time unit) and never faster than the speed
// limit; a step ends at the path's next corner, so every step is a segment in sight, inside the
// free space.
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
  WorldApproach(const CoverageModel& model, const Eigen::MatrixX2d& start, const Eigen::MatrixX2d& targets);

  // One step of dt time units; rate per time unit; max_speed metres per time unit, 0 for none.
  // Returns the largest remaining path length, metres.
  double Step(double dt, double rate, double max_speed);

  const Eigen::MatrixX2d& positions() const { return positions_; }
  // Remaining path length of agent i, metres (infinite when its target cannot be reached).
  double Remaining(int i) const;
  double MaxRemaining() const;

 private:
  struct Route {
    std::vector<Eigen::Vector2d> points;  // the path's corners, then the target
    size_t next = 0;                      // the point being approached
    double after = 0;                     // length of the path beyond points[next]
    bool reachable = true;
  };
  Eigen::MatrixX2d positions_;
  std::vector<Route> routes_;
};

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_WORLD_APPROACH_H_
