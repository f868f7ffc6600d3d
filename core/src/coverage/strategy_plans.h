// Internal to covplan::coverage: each strategy's plan, from checked options and the fleet's start
// to a CoveragePlan (PlanCoverage dispatches here).
//   PlanSectorial  sectorial and sectorial-cbf: a search (computed or literal) for the partition,
//                  then the fleet's run from its start at most max_speed fast;
//   PlanVoronoi    voronoi-mapped and voronoi: Lloyd descent from the start.
#ifndef COVPLAN_COVERAGE_STRATEGY_PLANS_H_
#define COVPLAN_COVERAGE_STRATEGY_PLANS_H_

#include "absl/status/status.h"
#include "coverage/plan_setup.h"
#include "covplan/coverage/coverage_model.h"
#include "covplan/coverage/planner.h"

namespace covplan {

absl::Status PlanSectorial(const CoverageModel& model, const PlanOptions& options, const PlanStart& start,
                           CoveragePlan& plan);
absl::Status PlanVoronoi(const CoverageModel& model, const PlanOptions& options, const PlanStart& start,
                         CoveragePlan& plan);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_STRATEGY_PLANS_H_
