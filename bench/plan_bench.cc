// Benchmark of the coverage engine on the case study shipped in examples/ (a site like the
// paper's: notched, non-star-shaped fence, serpentine rack block, a three-bump Gaussian-mixture
// density), mapped at 20k vertices. Prints three tables, medians over --repeat runs:
//   1. the paper's comparison as numbers: for each strategy, N = 4 agents from the corner depot
//      (examples/case_study_start.json): final imbalance, costs, time to converge, total path
//      length, collisions, seconds;
//   2. one dynamics step (bars + agents, length metric) for N = 4, 16, 64, 256;
//   3. the whole Algorithm 2 with the paper's parameters (K* = 30, T_eps = 10, k_psi = 0.03,
//      k_p = 0.1, N = 4, dt = 0.05) from the default start, and the one-off model build.
//
//   plan_bench                   # 20000 vertices, 5 repeats
//   plan_bench --vertices 50000 --repeat 3
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "covplan/conformal/annulus_map.h"
#include "covplan/coverage/planner.h"
#include "covplan/coverage/sector_dynamics.h"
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

Eigen::MatrixX2d DepotStart() {
  // examples/case_study_start.json: [[5, 5], [10, 5], [15, 5], [20, 5]]
  Eigen::MatrixX2d start(4, 2);
  start << 5, 5, 10, 5, 15, 5, 20, 5;
  return start;
}

void CaseStudyTable(const covplan::CoverageModel& model, int repeat) {
  std::printf("\nCase study, N = 4 from the corner depot (medians of %d runs)\n", repeat);
  std::printf("%-15s %11s %11s %11s %11s %11s %10s %9s\n", "strategy", "imbalance", "cost_world", "cost_mapped",
              "converged", "path_total", "collisions", "seconds");
  for (covplan::Strategy s : {covplan::Strategy::kSectorial, covplan::Strategy::kSectorialCbf,
                              covplan::Strategy::kVoronoiMapped, covplan::Strategy::kVoronoi}) {
    covplan::PlanOptions o;
    o.strategy = s;
    o.start = DepotStart();
    std::vector<double> seconds;
    covplan::CoveragePlan plan;
    for (int r = 0; r < repeat; ++r) {
      plan = OrDie(covplan::PlanCoverage(model, o), "plan");
      seconds.push_back(plan.seconds);
    }
    char mapped[32] = "-", converged[32] = "no";
    if (plan.cost_mapped) std::snprintf(mapped, sizeof mapped, "%.4f", *plan.cost_mapped);
    if (plan.converged_at) std::snprintf(converged, sizeof converged, "t=%.2f", *plan.converged_at);
    std::printf("%-15s %11.2e %11.2f %11s %11s %11.1f %10d %9.3f\n", covplan::StrategyName(s), plan.imbalance,
                plan.cost_world, mapped, converged, plan.path_lengths.sum(), plan.collisions, Median(seconds));
  }
  std::printf("imbalance (max - min) / mean workload; cost_world J'/mass in m^2 (shortest paths in the site);\n"
              "cost_mapped J/mass in Xi (length metric); converged: time of the final run; path_total metres\n");
}

void StepTable(const covplan::PushedMass& mass, int repeat) {
  std::printf("\nOne dynamics step (bars + agents, length metric), median of %d x 200 steps\n", repeat);
  std::printf("%6s %12s %12s\n", "N", "us/step", "us/agent");
  for (int n : {4, 16, 64, 256}) {
    std::mt19937 rng(n);
    std::uniform_real_distribution<double> jitter(-0.3, 0.3);
    std::vector<double> bars(n);
    Eigen::MatrixX2d agents(n, 2);
    const double r = std::sqrt(mass.inner_radius());
    for (int i = 0; i < n; ++i) {
      bars[i] = 2 * M_PI * (i + 0.5 + jitter(rng)) / n;
      const double mid = 2 * M_PI * (i + 1) / n;
      agents.row(i) << r * std::cos(mid), r * std::sin(mid);
    }
    std::vector<double> per_step;
    for (int rep = 0; rep < repeat; ++rep) {
      covplan::SectorDynamics dynamics(mass, {});
      if (!dynamics.Reset(bars, agents).ok()) std::exit(1);
      for (int s = 0; s < 50; ++s) dynamics.Step(0.01);  // warm up: off the exact start
      const Clock::time_point t = Clock::now();
      for (int s = 0; s < 200; ++s) dynamics.Step(0.01);
      per_step.push_back(Seconds(t) / 200);
    }
    const double us = 1e6 * Median(per_step);
    std::printf("%6d %12.1f %12.2f\n", n, us, us / n);
  }
}

void AlgorithmTable(const std::shared_ptr<const covplan::AnnulusMap>& map, const covplan::Region& region,
                    const covplan::Density& density, int repeat) {
  std::vector<double> build, plan_seconds;
  covplan::CoveragePlan plan;
  for (int r = 0; r < repeat; ++r) {
    const Clock::time_point t = Clock::now();
    const covplan::CoverageModel model = OrDie(covplan::CoverageModel::Create(map, region, density), "model");
    build.push_back(Seconds(t));
    plan = OrDie(covplan::PlanCoverage(model, {}), "plan");
    plan_seconds.push_back(plan.seconds);
  }
  std::printf("\nAlgorithm 2, paper parameters (K* = 30, T_eps = 10, k_psi = 0.03, k_p = 0.1, N = 4, dt = %.2f),"
              " default start, median of %d runs\n", plan.dt, repeat);
  std::printf("%-34s %10.3f s\n", "model build (mass, paths, caches)", Median(build));
  std::printf("%-34s %10.3f s  (%d steps, k* = %d, imbalance %.1e, converged at t = %.2f)\n",
              "search + final run", Median(plan_seconds), plan.steps, plan.k_best.value_or(0), plan.imbalance,
              plan.converged_at.value_or(-1));
}

}  // namespace

int main(int argc, char** argv) {
  int vertices = 20000, repeat = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--vertices")) vertices = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--repeat")) repeat = std::max(1, std::atoi(argv[i + 1]));
  }
  const covplan::Region region = OrDie(covplan::ParseGeoJsonRegion(Example("case_study.geojson")), "region");
  const covplan::Density density = OrDie(
      covplan::Density::Create(OrDie(covplan::ParseDensityJson(Example("case_study_density.json")), "density")),
      "density");
  covplan::MapOptions options;
  options.mesh.target_vertices = vertices;
  auto map = std::make_shared<const covplan::AnnulusMap>(OrDie(covplan::AnnulusMap::Build(region, options), "map"));
  std::printf("examples/case_study.geojson: %d vertices, %d triangles, L* = %.6f, map built in %.3f s\n",
              map->stats().vertices, map->stats().triangles, map->modulus(), map->stats().seconds);
  const covplan::CoverageModel model = OrDie(covplan::CoverageModel::Create(map, region, density), "model");
  CaseStudyTable(model, repeat);
  StepTable(model.mass(), repeat);
  AlgorithmTable(map, region, density, repeat);
  return 0;
}
