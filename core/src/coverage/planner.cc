#include "covplan/coverage/planner.h"

#include <chrono>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "coverage/plan_setup.h"
#include "coverage/strategy_plans.h"

namespace covplan {

const char* StrategyName(Strategy strategy) {
  switch (strategy) {
    case Strategy::kSectorial:
      return "sectorial";
    case Strategy::kSectorialCbf:
      return "sectorial-cbf";
    case Strategy::kVoronoiMapped:
      return "voronoi-mapped";
    case Strategy::kVoronoi:
      return "voronoi";
  }
  return "?";
}

absl::StatusOr<Strategy> ParseStrategy(std::string_view name) {
  for (Strategy s : {Strategy::kSectorial, Strategy::kSectorialCbf, Strategy::kVoronoiMapped, Strategy::kVoronoi}) {
    if (name == StrategyName(s)) return s;
  }
  return FieldError("strategy", absl::StrCat("unknown strategy \"", std::string(name),
                                             "\" (expected sectorial, sectorial-cbf, voronoi-mapped or voronoi)"));
}

const char* SearchModeName(SearchMode mode) { return mode == SearchMode::kComputed ? "computed" : "literal"; }

absl::StatusOr<SearchMode> ParseSearchMode(std::string_view name) {
  for (SearchMode m : {SearchMode::kComputed, SearchMode::kLiteral}) {
    if (name == SearchModeName(m)) return m;
  }
  return FieldError("search",
                    absl::StrCat("unknown search \"", std::string(name), "\" (expected computed or literal)"));
}

const char* PlacementName(Placement placement) { return placement == Placement::kWorld ? "world" : "annulus"; }

absl::StatusOr<Placement> ParsePlacement(std::string_view name) {
  for (Placement p : {Placement::kWorld, Placement::kAnnulus}) {
    if (name == PlacementName(p)) return p;
  }
  return FieldError("placement",
                    absl::StrCat("unknown placement \"", std::string(name), "\" (expected world or annulus)"));
}

absl::StatusOr<double> ResolveTimeStep(const PlanOptions& o) {
  const double dt = o.dt > 0 ? o.dt : kDefaultDt;
  const double run = std::max(o.max_time, o.k_star * o.t_eps);
  if (run / dt > 2e7) {
    return FieldError(
        "dt", absl::StrCat("the run would take ", run / dt, " steps (limit 2e7); raise dt or lower k_star x t_eps"));
  }
  return dt;
}

absl::StatusOr<CoveragePlan> PlanCoverage(const CoverageModel& model, const PlanOptions& options) {
  const auto begin = std::chrono::steady_clock::now();
  if (absl::Status s = ValidatePlanOptions(options); !s.ok()) return s;
  absl::StatusOr<double> dt = ResolveTimeStep(options);
  if (!dt.ok()) return dt.status();
  PlanOptions resolved = options;
  resolved.dt = *dt;
  // World placement needs the computed search's held bars and the length metric's sectors.
  if (options.search != SearchMode::kComputed || options.strategy != Strategy::kSectorial) {
    resolved.placement = Placement::kAnnulus;
  }
  if (resolved.placement == Placement::kWorld && options.agents > 1) {
    // Discs of the least distance that could not all lie in the site make every target crowded,
    // and each crowded one scans its sector's neighbourhood on every partition measured: refuse.
    const double d = 2 * options.robot_radius + options.separation;
    const double discs = options.agents * M_PI * 0.25 * d * d, area = RegionArea(model.domain());
    if (discs > area) {
      return FieldError("separation", absl::StrCat(options.agents, " agents ", d, " m apart need about ", discs,
                                                   " m^2, more than the site's ", area, " m^2"));
    }
  }
  absl::StatusOr<PlanStart> start = StartPositions(model.map(), resolved);
  if (!start.ok()) return start.status();
  CoveragePlan plan;
  plan.strategy = options.strategy;
  plan.search_mode = options.search;
  plan.placement = resolved.placement;
  plan.agents = options.agents;
  plan.total_mass = model.mass().total();
  plan.mass_error = model.mass().error_bound();
  plan.dt = resolved.dt;
  const bool sectorial = options.strategy == Strategy::kSectorial || options.strategy == Strategy::kSectorialCbf;
  absl::Status status =
      sectorial ? PlanSectorial(model, resolved, *start, plan) : PlanVoronoi(model, resolved, *start, plan);
  if (!status.ok()) return status;
  plan.balanced = plan.imbalance <= options.imbalance_tolerance;
  plan.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  return plan;
}

}  // namespace covplan
