#include "plan_command.h"

#include <algorithm>
#include <cstdio>
#include <memory>
#include <optional>

#include "absl/strings/str_cat.h"
#include "cli.h"
#include "covplan/api/convert.h"
#include "covplan/api/input_coordinates.h"
#include "covplan/geometry/free_space.h"
#include "covplan/mesh/mesh_io.h"
#include "progress.h"
#include "region_input.h"

namespace covplan {
namespace {

// The same status with "prefix" before its message (the file the problem is in).
absl::Status Prefixed(const absl::Status& status, const std::string& prefix) {
  return absl::Status(status.code(), prefix + std::string(status.message()));
}

// Option errors name PlanOptions fields ("k_star: must be ..."); on the command line those are
// flags ("--k-star: must be ..."), and a bad start position is in the --start file.
absl::Status AsFlagError(const absl::Status& status, const PlanArgs& args) {
  if (status.code() != absl::StatusCode::kInvalidArgument) return status;
  const std::string message(status.message());
  std::string field = message.substr(0, message.find(':'));
  if (field.rfind("start", 0) == 0) {
    return absl::InvalidArgumentError(args.start.empty() ? message : args.start + ": " + message);
  }
  const std::string rest = message.substr(field.size());
  std::replace(field.begin(), field.end(), '_', '-');
  return absl::InvalidArgumentError("--" + field + rest);
}

}  // namespace

void PrintPlanSummary(std::ostream& out, const PlanArgs& args, const CoveragePlan& plan) {
  char line[512];
  std::snprintf(line, sizeof line, "plan        %s, %d agents, strategy %s, placement %s\n", args.region.c_str(),
                plan.agents, StrategyName(plan.strategy), PlacementName(plan.placement));
  out << line;
  std::snprintf(line, sizeof line, "workload    total %.6g, imbalance %.3g%s\n", plan.total_mass, plan.imbalance,
                plan.balanced ? "" : " (NOT balanced to the tolerance)");
  out << line;
  std::snprintf(line, sizeof line, "cost        world %.6g m^2 (mean squared path distance)", plan.cost_world);
  out << line;
  if (plan.cost_mapped) {
    std::snprintf(line, sizeof line, ", annulus %.6g", *plan.cost_mapped);
    out << line;
  }
  out << "\n";
  if (plan.k_best) {
    std::snprintf(line, sizeof line, "search      %s: best of %zu partitions measured, record %d\n",
                  SearchModeName(plan.search_mode), plan.search.size(), *plan.k_best);
    out << line;
  }
  if (plan.converged_at) {
    std::snprintf(line, sizeof line,
                  "converged   at t = %.4g (dt %.3g, %d steps in all), farthest agent %.3g m from its target\n",
                  *plan.converged_at, plan.dt, plan.steps, plan.max_target_distance);
  } else {
    std::snprintf(line, sizeof line,
                  "converged   no (dt %.3g, %d steps in all): farthest agent %.3g m from its target\n", plan.dt,
                  plan.steps, plan.max_target_distance);
  }
  out << line;
  for (int i = 0; i < plan.agents; ++i) {
    std::snprintf(line, sizeof line, "agent %-4d  at (%.3f, %.3f)  target (%.3f, %.3f)  workload %.6g  path %.3f m\n",
                  i, plan.positions(i, 0), plan.positions(i, 1), plan.centroids(i, 0), plan.centroids(i, 1),
                  plan.workloads[i], plan.path_lengths[i]);
    out << line;
  }
  std::snprintf(line, sizeof line, "collisions  %d\ntime        %.3f s\n", plan.collisions, plan.seconds);
  out << line;
}

void WarnIfMissed(std::ostream& err, const CoveragePlan& plan) {
  if (!plan.balanced)
    err << "covplan: warning: not balanced: imbalance " << plan.imbalance << " is above the tolerance\n";
  if (!plan.converged_at) {
    err << "covplan: warning: not converged: an agent is " << plan.max_target_distance
        << " m from its target when the run ended (--max-time, --arrival-tolerance)\n";
  }
  if (plan.crowded_targets > 0) {
    err << "covplan: warning: " << plan.crowded_targets << " targets could not be kept apart (--separation)\n";
  }
  if (plan.close_approaches > 0) {
    err << "covplan: warning: agents came within " << plan.closest_approach << " m of each other ("
        << plan.close_approaches << " steps closer than --robot-radius x 2 + --separation)\n";
  }
}

absl::StatusOr<Eigen::MatrixX2d> ParseStartJson(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return absl::InvalidArgumentError("start: is not valid JSON");
  if (!j.is_array()) return absl::InvalidArgumentError("start: must be an array of [x, y] positions");
  Eigen::MatrixX2d out(j.size(), 2);
  for (size_t i = 0; i < j.size(); ++i) {
    const nlohmann::json& p = j[i];
    if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number()) {
      return absl::InvalidArgumentError(absl::StrCat("start[", i, "]: must be [x, y] with two numbers"));
    }
    out.row(i) << p[0].get<double>(), p[1].get<double>();
  }
  return out;
}

int RunPlan(const PlanArgs& args, std::ostream& out, std::ostream& err) {
  PlanOptions options = args.options;
  absl::StatusOr<Strategy> strategy = ParseStrategy(args.strategy);
  if (!strategy.ok()) return Fail(err, AsFlagError(strategy.status(), args));
  options.strategy = *strategy;
  absl::StatusOr<SearchMode> search = ParseSearchMode(args.search);
  if (!search.ok()) return Fail(err, AsFlagError(search.status(), args));
  options.search = *search;
  absl::StatusOr<Placement> placement = ParsePlacement(args.placement);
  if (!placement.ok()) return Fail(err, AsFlagError(placement.status(), args));
  options.placement = *placement;
  options.robot_radius = args.robot_radius;
  DensityModel model = UniformDensity{};
  if (!args.density.empty()) {
    absl::StatusOr<std::string> text = ReadFile(args.density);
    if (!text.ok()) return Fail(err, text.status());
    absl::StatusOr<DensityModel> parsed = ReadDensityJson(*text);
    if (!parsed.ok()) return Fail(err, Prefixed(parsed.status(), args.density + ": "));
    model = *parsed;
  }
  if (!args.start.empty()) {
    absl::StatusOr<std::string> text = ReadFile(args.start);
    if (!text.ok()) return Fail(err, text.status());
    absl::StatusOr<Eigen::MatrixX2d> start = ParseStartJson(*text);
    if (!start.ok()) return Fail(err, Prefixed(start.status(), args.start + ": "));
    options.start = *start;
  }
  absl::StatusOr<RegionInput> input = ReadRegionInput(args.region);
  if (!input.ok()) return Fail(err, input.status());
  std::optional<SiteFrame> site;
  if (args.input_coordinates) {
    if (input->is_mesh) {
      return Fail(err, absl::InvalidArgumentError("--input-coordinates: needs a GeoJSON region, not a mesh"));
    }
    absl::StatusOr<SiteFrame> frame = SiteFrame::Create(input->frame);
    if (!frame.ok()) return Fail(err, Prefixed(frame.status(), args.region + ": "));
    site.emplace(*std::move(frame));
    // The starts and the density to local metres, as the server converts a request's.
    if (!args.start.empty()) {
      v1::CreatePlanRequest starts;
      for (Eigen::Index i = 0; i < options.start->rows(); ++i) {
        *starts.add_start() = ToPoint(options.start->row(i).transpose());
      }
      if (absl::Status s = PointsFromInput(*site, starts.mutable_start(), "start"); !s.ok()) {
        return Fail(err, Prefixed(s, args.start + ": "));
      }
      options.start = FromPoints(starts.start());
    }
    v1::DensitySpec spec = DensityToProto(model);
    if (absl::Status s = DensityFromInput(*site, &spec, "density"); !s.ok()) {
      return Fail(err, Prefixed(s, args.density + ": "));
    }
    absl::StatusOr<DensityModel> metric = DensityFromProto(spec);
    if (!metric.ok()) return Fail(err, Prefixed(metric.status(), args.density + ": "));
    model = *std::move(metric);
  }
  absl::StatusOr<Density> density = Density::Create(model);
  if (!density.ok()) return Fail(err, density.status());
  if (args.robot_radius != 0) {
    if (input->is_mesh) {
      return Fail(err, absl::InvalidArgumentError("--robot-radius: needs a GeoJSON region, not a mesh"));
    }
    absl::StatusOr<Region> free = FreeSpace(input->region, args.robot_radius, "--robot-radius");
    if (!free.ok()) return Fail(err, Prefixed(free.status(), args.region + ": "));
    input->region = *std::move(free);
  }
  MapOptions map_options;
  map_options.mesh.target_vertices = args.vertices;
  absl::StatusOr<AnnulusMap> map = MapRegionInput(*input, map_options);
  if (!map.ok()) return Fail(err, map.status());
  auto shared = std::make_shared<const AnnulusMap>(std::move(*map));
  absl::StatusOr<CoverageModel> coverage =
      input->is_mesh ? CoverageModel::Create(shared, *density) : CoverageModel::Create(shared, input->region, *density);
  if (!coverage.ok()) {
    // A problem of the region names the region's file; one of the density, the density's.
    const bool of_density = coverage.status().message().rfind("density", 0) == 0;
    const std::string& file = of_density ? args.density : args.region;
    return Fail(err, Prefixed(coverage.status(), file.empty() ? "" : file + ": "));
  }
  ProgressBar bar(err, args.quiet);
  options.progress = [&bar](std::string_view stage, double fraction) {
    bar.Update(stage, fraction);
    return true;
  };
  absl::StatusOr<CoveragePlan> plan = PlanCoverage(*coverage, options);
  if (plan.ok()) bar.Update("done", 1);
  bar.Finish();
  if (!plan.ok()) return Fail(err, AsFlagError(plan.status(), args));
  if (args.json) {
    v1::Plan proto = PlanToProto(*plan);
    if (site) {
      if (absl::Status s = PlanToInput(*site, &proto); !s.ok()) return Fail(err, s);
    }
    out << MessageToJson(proto) << "\n";  // the server's JSON, field for field
  } else {
    PrintPlanSummary(out, args, *plan);
  }
  WarnIfMissed(err, *plan);
  return 0;
}

}  // namespace covplan
