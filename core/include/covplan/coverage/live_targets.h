// A live session's world targets computed away from the thread that steps its dynamics. Finding
// each sector's minimiser in the site (MinimiseSectorWorldCost) costs shortest paths over every
// quadrature node, far more than a step of the dynamics; a server's frame loop must not wait for
// it. LiveCoverage::TargetRequest copies what a search needs (the model, the bars, each sector's
// starts and whether to search it from all of them); ComputeLiveTargets runs it on any thread;
// LiveCoverage::AdoptTargets takes the result back, a few frames later, per agent id. A request
// is a value: nothing in it refers to the LiveCoverage it came from.
//
//   LiveTargetRequest request = live.TargetRequest();          // the loop, under its lock
//   LiveTargets found = ComputeLiveTargets(request, &cancel);  // a worker thread
//   live.AdoptTargets(found);                                  // the loop, a later frame
#ifndef COVPLAN_COVERAGE_LIVE_TARGETS_H_
#define COVPLAN_COVERAGE_LIVE_TARGETS_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "covplan/coverage/coverage_model.h"

namespace covplan {

struct LiveTargetRequest {
  std::shared_ptr<const CoverageModel> model;  // kept alive by the request
  // Of the LiveCoverage's model and parameters when the request was taken: targets computed for
  // another (a density changed meanwhile) are not adopted. Unique within the process.
  int64_t generation = 0;
  std::vector<std::string> ids;  // N agent ids, sector order
  std::vector<double> bars;      // N annulus angles, increasing: sector i from bars[i]
  // Per sector: world points to start from (metres, the warm start first), and whether to search
  // from every start of the sector's own (its heaviest cells, a grid) or descend from the best.
  std::vector<std::vector<Eigen::Vector2d>> starts;
  std::vector<char> multistart;
  double separation = 0;  // metres between targets of different agents; 0: not kept apart
};

struct LiveTargets {
  int64_t generation = 0;        // the request's
  std::vector<std::string> ids;  // the request's, sector order
  std::vector<double> bars;      // the request's: the partition searched
  std::vector<char> multistart;  // the request's: the sectors searched from all their starts
  Eigen::MatrixX2d points;       // N x 2 world metres, row i ids[i]'s target
  bool complete = false;         // false: cancelled before every sector was searched (points unset)
  int evaluations = 0;           // of the sector costs, for benchmarks
};

// The targets of `request`: each sector's minimiser of its world cost, then kept `separation`
// apart (SeparateTargets). `cancel`, when given and set, stops the search between two sectors.
LiveTargets ComputeLiveTargets(const LiveTargetRequest& request, const std::atomic<bool>* cancel = nullptr);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_LIVE_TARGETS_H_
