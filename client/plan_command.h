// `covplan plan`: a coverage plan for a region, computed locally (no server), printed as a
// summary or as one JSON object (the contract in README.md).
//
//   int code = RunPlan(args, std::cout, std::cerr);
#ifndef COVPLAN_CLIENT_PLAN_COMMAND_H_
#define COVPLAN_CLIENT_PLAN_COMMAND_H_

#include <ostream>
#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/statusor.h"
#include "covplan/coverage/planner.h"

namespace covplan {

struct PlanArgs {
  std::string region;
  std::string density;  // JSON file; empty: uniform
  std::string strategy = "sectorial";
  std::string search = "computed";
  std::string placement = "world";
  std::string start;  // JSON file with [[x, y], ...]; empty: the default depot
  int vertices = 20000;
  double robot_radius = 0;  // metres: plan in the region shrunk by it
  bool json = false;
  bool quiet = false;  // no progress bar
  // --start, --density and the plan's positions in the region's input CRS (longitude/latitude,
  // ...), not local metres.
  bool input_coordinates = false;
  PlanOptions options;
};

// A plan that missed its targets says so on stderr, one line each: not balanced, not settled.
void WarnIfMissed(std::ostream& err, const CoveragePlan& plan);

// Reads `--start`: a JSON array of [x, y] world positions. Errors name "start[i]".
absl::StatusOr<Eigen::MatrixX2d> ParseStartJson(const std::string& text);

// The summary `covplan plan` prints without --json.
void PrintPlanSummary(std::ostream& out, const PlanArgs& args, const CoveragePlan& plan);

// Exit codes as RunCli: 0, 1 (failure), 2 (bad input).
int RunPlan(const PlanArgs& args, std::ostream& out, std::ostream& err);

}  // namespace covplan

#endif  // COVPLAN_CLIENT_PLAN_COMMAND_H_
