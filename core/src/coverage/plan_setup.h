// Internal to covplan::coverage: what every strategy's plan starts from: its options checked
// field by field, and the fleet's start in the world and in Xi.
//
//   if (absl::Status s = ValidatePlanOptions(options); !s.ok()) return s;
//   absl::StatusOr<PlanStart> start = StartPositions(map, options);
#ifndef COVPLAN_COVERAGE_PLAN_SETUP_H_
#define COVPLAN_COVERAGE_PLAN_SETUP_H_

#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "covplan/conformal/annulus_map.h"
#include "covplan/coverage/coverage_model.h"
#include "covplan/coverage/planner.h"

namespace covplan {

// InvalidArgument "field: problem".
absl::Status FieldError(const std::string& field, absl::string_view problem);

// Every option in range; InvalidArgument naming the field ("agents", "k_star", "start[2]", ...).
absl::Status ValidatePlanOptions(const PlanOptions& options);

// N x 2 each, in the user's agent order.
struct PlanStart {
  Eigen::MatrixX2d world, annulus;
};
// options.start mapped into Xi (InvalidArgument "start[i]: ... is outside the region"), or the
// depot mapped to the world.
absl::StatusOr<PlanStart> StartPositions(const AnnulusMap& map, const PlanOptions& options);

// tau^-1 of points the engine keeps in Xi: a failure is the engine's, so INTERNAL.
absl::StatusOr<Eigen::MatrixX2d> EngineToWorld(const AnnulusMap& map, const Eigen::MatrixX2d& annulus);

// The largest shortest-path distance in the site from positions.row(k) to targets.row(k), metres
// (N x 2 each): how far a fleet still is from arriving, judged in the site.
double FarthestFromTargets(const CoverageModel& model, const Eigen::MatrixX2d& positions,
                           const Eigen::MatrixX2d& targets);

// Rows from sorted (sector) order back to the user's agent order: out.row(order[i]) = sorted.row(i).
Eigen::MatrixX2d ToUserOrder(const Eigen::MatrixX2d& sorted, const std::vector<int>& order);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_PLAN_SETUP_H_
