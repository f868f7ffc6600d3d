// Internal to covplan::coverage: the paper's Algorithm 2 as written. For k = 1..K*, the bar
// nearest 2 pi (k - 1) / K* is held there (the whole configuration turned with it, so each
// rotation starts near a balanced partition) and the dynamics run for T_eps; J' is measured on
// the one quadrature with the agents where they are, and the rotation with the lowest J' is kept,
// balanced or not (the computed search is the one that checks).
//
//   absl::StatusOr<double> angle = LiteralSearch(model, options, params, initial, records, steps);
#ifndef COVPLAN_COVERAGE_LITERAL_SEARCH_H_
#define COVPLAN_COVERAGE_LITERAL_SEARCH_H_

#include <vector>

#include "absl/status/statusor.h"
#include "covplan/coverage/coverage_model.h"
#include "covplan/coverage/fleet_start.h"
#include "covplan/coverage/planner.h"
#include "covplan/coverage/sector_dynamics.h"

namespace covplan {

// Returns the angle the chosen rotation held its bar at; appends one record per rotation and
// counts the steps taken in `steps`.
absl::StatusOr<double> LiteralSearch(const CoverageModel& model, const PlanOptions& options, const SectorParams& params,
                                     const SectorStart& initial, std::vector<SearchRecord>& records, int& steps);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_LITERAL_SEARCH_H_
