// Benchmark of the coverage engine on the case study shipped in examples/ (a site like the
// paper's: notched, non-star-shaped fence, serpentine rack block, a three-bump Gaussian-mixture
// density), mapped at 20k vertices. Prints four tables, medians over --repeat runs:
//   1. the paper's comparison as numbers: each strategy (the sectorial ones with the computed and
//      the literal search), N = 4 agents from the corner depot (examples/case_study_start.json):
//      final imbalance, costs, time to converge, total path length, collisions, seconds;
//   2. the computed-balance search against the paper's literal one, and against itself ten times
//      longer (K* = 300), for N = 4, 16, 64, 256 from the default depot: the search's seconds,
//      final imbalance, cost_world;
//   3. live dynamics (the normalised bar law, agents to their centroids): one step, and the time
//      back under imbalance 1e-3 from the depot, after a loss, a rejoin and a density change, for
//      N = 4, 16, 64, 256;
//   4. the one-off model build (mass elements, push-forward, shortest-path tables);
//   5. sites with several obstacles (examples/warehouse.geojson, 12 rack blocks, and
//      examples/campus.geojson, 7 obstacles), a two-bump density: the map, the model, and plans of
//      N = 4, 16, 64 (computed search, world placement): seconds, imbalance, cost, bar pieces.
//
//   plan_bench                   # 20000 vertices, 5 repeats
//   plan_bench --vertices 50000 --repeat 3
//   plan_bench --only obstacles --repeat 3   # table 5 alone
//   plan_bench --only live --repeat 2        # table 3 alone
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "covplan/conformal/annulus_map.h"
#include "covplan/coverage/coverage_model.h"
#include "covplan/coverage/fleet_start.h"
#include "covplan/coverage/live_coverage.h"
#include "covplan/coverage/live_targets.h"
#include "covplan/coverage/planner.h"
#include "covplan/density/density.h"
#include "covplan/geometry/geojson.h"
#include "covplan/mesh/mesh_io.h"

namespace {

using Clock = std::chrono::steady_clock;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double Seconds(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

template <class T>
T OrDie(absl::StatusOr<T> v, const char* what) {
  if (!v.ok()) {
    std::fprintf(stderr, "plan_bench: %s: %s\n", what, std::string(v.status().message()).c_str());
    std::exit(1);
  }
  return std::move(*v);
}

std::string Example(const char* name) {
  return OrDie(covplan::ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/" + name), name);
}

covplan::Density DensityOf(const std::string& json) {
  return OrDie(covplan::Density::Create(OrDie(covplan::ParseDensityJson(json), "density")), "density");
}

Eigen::MatrixX2d DepotStart() {
  // examples/case_study_start.json: [[5, 5], [10, 5], [15, 5], [20, 5]]
  Eigen::MatrixX2d start(4, 2);
  start << 5, 5, 10, 5, 15, 5, 20, 5;
  return start;
}

void CaseStudyTable(const covplan::CoverageModel& model, int repeat) {
  std::printf("\nCase study, N = 4 from the corner depot (medians of %d runs)\n", repeat);
  std::printf("%-24s %11s %11s %11s %11s %11s %10s %9s %9s\n", "strategy", "imbalance", "cost_world", "cost_mapped",
              "converged", "path_total", "collisions", "search_s", "total_s");
  struct Row {
    covplan::Strategy strategy;
    covplan::SearchMode search;
  };
  for (const Row& row : {Row{covplan::Strategy::kSectorial, covplan::SearchMode::kComputed},
                         Row{covplan::Strategy::kSectorial, covplan::SearchMode::kLiteral},
                         Row{covplan::Strategy::kSectorialCbf, covplan::SearchMode::kComputed},
                         Row{covplan::Strategy::kVoronoiMapped, covplan::SearchMode::kComputed},
                         Row{covplan::Strategy::kVoronoi, covplan::SearchMode::kComputed}}) {
    covplan::PlanOptions o;
    o.strategy = row.strategy;
    o.search = row.search;
    o.start = DepotStart();
    std::vector<double> seconds, search;
    covplan::CoveragePlan plan;
    for (int r = 0; r < repeat; ++r) {
      plan = OrDie(covplan::PlanCoverage(model, o), "plan");
      seconds.push_back(plan.seconds);
      search.push_back(plan.search_seconds);
    }
    char mapped[32] = "-", converged[32] = "no", name[64];
    if (plan.cost_mapped) std::snprintf(mapped, sizeof mapped, "%.4f", *plan.cost_mapped);
    if (plan.converged_at) std::snprintf(converged, sizeof converged, "t=%.2f", *plan.converged_at);
    const bool sectorial =
        row.strategy == covplan::Strategy::kSectorial || row.strategy == covplan::Strategy::kSectorialCbf;
    std::snprintf(name, sizeof name, "%s%s%s", covplan::StrategyName(row.strategy), sectorial ? ", " : "",
                  sectorial ? covplan::SearchModeName(row.search) : "");
    std::printf("%-24s %11.2e %11.2f %11s %11s %11.1f %10d %9.3f %9.3f\n", name, plan.imbalance, plan.cost_world,
                mapped, converged, plan.path_lengths.sum(), plan.collisions, Median(search), Median(seconds));
  }
  std::printf(
      "imbalance (max - min) / mean workload; cost_world J'/mass in m^2 (shortest paths in the site, every\n"
      "agent at its target); cost_mapped J/mass in Xi (length metric); converged: time of the fleet's run\n"
      "(agents at most 2 m per time unit); path_total metres\n");
}

void SearchTable(const covplan::CoverageModel& model, int repeat) {
  std::printf(
      "\nThe search: computed balance against the paper's literal Algorithm 2 (K* = 30, T_eps = 10) and\n"
      "against itself ten times longer (K* = 300), default depot, medians of %d runs\n",
      repeat);
  std::printf("%6s | %10s %10s %11s | %10s %10s %11s | %11s\n", "N", "computed s", "imbalance", "cost_world",
              "literal s", "imbalance", "cost_world", "K*=300 cost");
  for (int n : {4, 16, 64, 256}) {
    covplan::PlanOptions o;
    o.agents = n;
    o.max_speed = 0;  // the search is what is timed; the fleet's run is not
    std::vector<double> computed_s, literal_s;
    covplan::CoveragePlan computed, literal, longer;
    for (int r = 0; r < repeat; ++r) {
      computed = OrDie(covplan::PlanCoverage(model, o), "plan");
      computed_s.push_back(computed.search_seconds);
    }
    covplan::PlanOptions lo = o;
    lo.search = covplan::SearchMode::kLiteral;
    const int literal_repeat = n >= 64 ? 1 : repeat;
    for (int r = 0; r < literal_repeat; ++r) {
      literal = OrDie(covplan::PlanCoverage(model, lo), "plan");
      literal_s.push_back(literal.search_seconds);
    }
    covplan::PlanOptions ten = o;
    ten.k_star = 300;
    longer = OrDie(covplan::PlanCoverage(model, ten), "plan");
    std::printf("%6d | %10.3f %10.1e %11.3f | %10.3f %10.1e %11.3f | %11.3f\n", n, Median(computed_s),
                computed.imbalance, computed.cost_world, Median(literal_s), literal.imbalance, literal.cost_world,
                longer.cost_world);
  }
  std::printf(
      "computed s: the search's wall time (K* samples of the balanced family, a finer sampling and Brent's\n"
      "refinement of J'); literal s: K* rotations of the dynamics for T_eps each (one run for N >= 64);\n"
      "imbalance and cost_world of the final partition\n");
}

void LiveTable(const std::shared_ptr<const covplan::CoverageModel>& model,
               const std::shared_ptr<const covplan::CoverageModel>& other, int repeat) {
  std::printf(
      "\nLive dynamics (normalised bar law, world placement), dt = 0.05: one step of the dynamics while\n"
      "the bars move (the first 40 steps from the depot) and once balanced; one\n"
      "frame's work on a session's loop (the step, the targets' request, the snapshot, each agent's\n"
      "wish along its shortest path to the targets last adopted); one search of every sector's world\n"
      "target, on the session's TargetWorker; and time units to imbalance < 1e-3 from the depot, after\n"
      "an agent is lost, after it rejoins at the depot, and after the density changes (medians)\n");
  std::printf("%6s %12s %12s %12s %12s %12s %12s %12s %12s\n", "N", "us/moving", "us/step", "us/frame", "us/search",
              "from depot", "after loss", "rejoin", "density");
  for (int n : {4, 16, 64, 256}) {
    std::vector<double> moving, step, frame, search, depot, loss, rejoin, density;
    for (int r = 0; r < repeat; ++r) {
      std::vector<std::string> ids;
      for (int i = 0; i < n; ++i) ids.push_back("a" + std::to_string(i));
      covplan::LiveCoverage live =
          OrDie(covplan::LiveCoverage::Create(model, {}, ids, covplan::DepotPositions(model->map().inner_radius(), n)),
                "live");
      {
        const Clock::time_point t = Clock::now();
        for (int s = 0; s < 40; ++s) live.Advance(0.05);
        moving.push_back(Seconds(t) / 40);
      }
      auto settle = [&](double t = 0) {
        while (live.Snapshot().imbalance > 1e-3 && t < 500) {
          live.Advance(0.05);
          t += 0.05;
        }
        return t;
      };
      depot.push_back(settle(2));  // 2: the 40 steps above
      const Clock::time_point t = Clock::now();
      for (int s = 0; s < 40; ++s) live.Advance(0.05);
      step.push_back(Seconds(t) / 40);
      // As a session runs it: the loop's part timed, the worker's search timed apart.
      live.set_external_targets(true);
      double loop_s = 0, search_s = 0;
      for (int s = 0; s < 40; ++s) {
        const Clock::time_point f = Clock::now();
        live.Advance(0.05);
        const covplan::LiveTargetRequest request = live.TargetRequest();
        const covplan::LiveSnapshot now = live.Snapshot();
        for (int i = 0; i < n; ++i) {
          if (!live.WorldWish(now.ids[i], now.agents_world.row(i).transpose(), 0.05).ok()) std::exit(1);
        }
        loop_s += Seconds(f);
        const Clock::time_point w = Clock::now();
        const covplan::LiveTargets found = covplan::ComputeLiveTargets(request);
        search_s += Seconds(w);
        if (!live.AdoptTargets(found)) std::exit(1);
      }
      live.set_external_targets(false);
      frame.push_back(loop_s / 40);
      search.push_back(search_s / 40);
      if (!live.Remove(ids[n / 2]).ok()) std::exit(1);
      loss.push_back(settle());
      const Eigen::MatrixX2d depot_row = covplan::DepotPositions(model->map().inner_radius(), 1);
      if (!live.Join(ids[n / 2], depot_row.row(0).transpose()).ok()) std::exit(1);
      rejoin.push_back(settle());
      if (!live.SetModel(other).ok()) std::exit(1);
      density.push_back(settle());
    }
    std::printf("%6d %12.1f %12.1f %12.1f %12.1f %12.2f %12.2f %12.2f %12.2f\n", n, 1e6 * Median(moving),
                1e6 * Median(step), 1e6 * Median(frame), 1e6 * Median(search), Median(depot), Median(loss),
                Median(rejoin), Median(density));
  }
}

void ObstaclesTable(int vertices, int repeat) {
  std::printf(
      "\nSites with several obstacles (the annulus minus slits), %d target vertices, medians of %d runs:\n"
      "map and model builds, then plans (computed search, world placement, K* = 30) from the default depot\n",
      vertices, repeat);
  std::printf("%-20s %8s %7s %8s %5s | %8s %10s %11s %7s\n", "site", "vertices", "map s", "model s", "N", "plan s",
              "imbalance", "cost_world", "pieces");
  const covplan::Density density = DensityOf(R"({"type": "gaussian_mixture", "floor": 0.05, "components": [
      {"weight": 400, "mean": [20, 20], "covariance": [[40, 0], [0, 25]]},
      {"weight": 150, "mean": [55, 30], "covariance": [[9, 0], [0, 9]]}]})");
  for (const char* file : {"warehouse.geojson", "campus.geojson"}) {
    const covplan::Region region = OrDie(covplan::ParseGeoJsonRegion(Example(file)), file);
    covplan::MapOptions options;
    options.mesh.target_vertices = vertices;
    std::vector<double> map_s, model_s;
    std::shared_ptr<const covplan::AnnulusMap> map;
    std::shared_ptr<const covplan::CoverageModel> model;
    for (int r = 0; r < repeat; ++r) {
      Clock::time_point t = Clock::now();
      map = std::make_shared<const covplan::AnnulusMap>(OrDie(covplan::AnnulusMap::Build(region, options), "map"));
      map_s.push_back(Seconds(t));
      t = Clock::now();
      model = std::make_shared<const covplan::CoverageModel>(
          OrDie(covplan::CoverageModel::Create(map, region, density), "model"));
      model_s.push_back(Seconds(t));
    }
    for (int n : {4, 16, 64}) {
      covplan::PlanOptions o;
      o.agents = n;
      std::vector<double> seconds;
      covplan::CoveragePlan plan;
      for (int r = 0; r < repeat; ++r) {
        plan = OrDie(covplan::PlanCoverage(*model, o), "plan");
        seconds.push_back(plan.seconds);
      }
      size_t pieces = 0;
      for (const covplan::PlanBar& b : plan.bars) pieces += b.pieces.size();
      std::printf("%-20s %8d %7.3f %8.3f %5d | %8.3f %10.1e %11.3f %7zu\n", file, map->stats().vertices, Median(map_s),
                  Median(model_s), n, Median(seconds), plan.imbalance, plan.cost_world, pieces);
    }
  }
  std::printf("pieces: the bars' world polylines between boundaries (a bar that meets a rack goes on past it)\n");
}

}  // namespace

int main(int argc, char** argv) {
  int vertices = 20000, repeat = 5;
  bool obstacles_only = false, live_only = false;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--vertices")) vertices = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--repeat")) repeat = std::max(1, std::atoi(argv[i + 1]));
    if (!std::strcmp(argv[i], "--only")) {
      obstacles_only = !std::strcmp(argv[i + 1], "obstacles");
      live_only = !std::strcmp(argv[i + 1], "live");
    }
  }
  if (obstacles_only) {
    ObstaclesTable(vertices, repeat);
    return 0;
  }
  const covplan::Region region = OrDie(covplan::ParseGeoJsonRegion(Example("case_study.geojson")), "region");
  const covplan::Density density = DensityOf(Example("case_study_density.json"));
  covplan::MapOptions options;
  options.mesh.target_vertices = vertices;
  auto map = std::make_shared<const covplan::AnnulusMap>(OrDie(covplan::AnnulusMap::Build(region, options), "map"));
  std::printf("examples/case_study.geojson: %d vertices, %d triangles, L* = %.6f, map built in %.3f s\n",
              map->stats().vertices, map->stats().triangles, map->modulus(), map->stats().seconds);
  std::vector<double> build;
  std::shared_ptr<const covplan::CoverageModel> model;
  for (int r = 0; r < repeat; ++r) {
    const Clock::time_point t = Clock::now();
    model = std::make_shared<const covplan::CoverageModel>(
        OrDie(covplan::CoverageModel::Create(map, region, density), "model"));
    build.push_back(Seconds(t));
  }
  std::printf("coverage model built in %.3f s (median of %d): %zu quadrature cells, mass error bound %.1e\n",
              Median(build), repeat, model->mass().cells().size(), model->mass().error_bound());
  if (!live_only) {
    CaseStudyTable(*model, repeat);
    SearchTable(*model, repeat);
  }
  const auto moved = std::make_shared<const covplan::CoverageModel>(
      OrDie(covplan::CoverageModel::Create(map, region,
                                           DensityOf(R"({"type": "gaussian_mixture", "floor": 0.2, "components": [
          {"weight": 4000, "mean": [85, 15], "covariance": [[60, 0], [0, 60]]}]})")),
            "model"));
  LiveTable(model, moved, std::max(1, repeat / 2));
  if (!live_only) ObstaclesTable(vertices, std::max(1, repeat / 2));
  return 0;
}
