// Internal to covplan::coverage: Algorithm 2 with balance computed. The balanced partitions are
// one family, parametrised by the mass c0 below the first bar (period M / N); each member is
// computed exactly (BalancedBars), its agents put at their targets (world placement: the world
// minimisers of their sectors' world cost, moved apart to the separation; annulus placement: the
// sectors' geodesic centroids in Xi), and its J' measured on the one quadrature. K* members evenly spaced in c0 are
// sampled, then J' is minimised between the best one's neighbours (Brent's method). The chosen member is reported as it
// was measured: the plan's cost_world is the search's J' of it.
//
//   absl::StatusOr<ChosenPartition> chosen = ComputedSearch(model, options, metric, records);
#ifndef COVPLAN_COVERAGE_COMPUTED_SEARCH_H_
#define COVPLAN_COVERAGE_COMPUTED_SEARCH_H_

#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "covplan/coverage/coverage_model.h"
#include "covplan/coverage/planner.h"
#include "covplan/coverage/sector_cost.h"

namespace covplan {

struct ChosenPartition {
  std::vector<double> bars;        // increasing, the first in [0, 2 pi)
  Eigen::MatrixX2d targets;        // N x 2 in Xi, sector order: the targets' images (clamped into Xi)
  Eigen::MatrixX2d targets_world;  // N x 2 world metres
  Eigen::VectorXd workloads;       // N, sector order
  double cost_world = 0, cost_mapped = 0;
  int record = 0;                  // 1-based index of its search record
  int separated = 0, crowded = 0;  // SeparateTargets' counts
};

// Appends one record per member measured. InvalidArgument for options the search cannot run.
absl::StatusOr<ChosenPartition> ComputedSearch(const CoverageModel& model, const PlanOptions& options,
                                               SectorMetric metric, std::vector<SearchRecord>& records);

// How a member's world targets are sought: kSample, for the K* samples, on the coarse quadrature
// from many starts (the member's cost then measured on the full one at those targets); kRefine,
// for the refinement between close members, on the full quadrature from `near`'s targets.
enum class Measure { kSample, kRefine };

// The member of the family at c0 with its targets and costs (what the search measures); `near`,
// a neighbouring member already measured, lends its targets as starts.
absl::StatusOr<ChosenPartition> MeasurePartition(const CoverageModel& model, const PlanOptions& options, double c0,
                                                 SectorMetric metric, const ChosenPartition* near,
                                                 Measure measure = Measure::kRefine);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_COMPUTED_SEARCH_H_
