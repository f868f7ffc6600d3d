#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include "coverage/computed_search.h"
#include "coverage/literal_search.h"
#include "coverage/path_recorder.h"
#include "coverage/plan_setup.h"
#include "coverage/strategy_plans.h"
#include "coverage/world_approach.h"
#include "covplan/coverage/coverage_cost.h"
#include "covplan/coverage/fleet_start.h"
#include "covplan/coverage/length_metric.h"
#include "covplan/coverage/sector_dynamics.h"

namespace covplan {
namespace {

constexpr double kTwoPi = 2 * M_PI;

}  // namespace

absl::Status PlanSectorial(const CoverageModel& model, const PlanOptions& o, const PlanStart& start,
                           CoveragePlan& plan) {
  const AnnulusMap& map = model.map();
  const int n = o.agents;
  const double r0 = map.inner_radius();
  SectorParams params;
  params.k_psi = o.k_psi;
  params.k_p = o.k_p;
  params.barrier_rate = o.barrier_rate;
  params.metric = o.strategy == Strategy::kSectorialCbf ? SectorMetric::kEuclideanBarrier : SectorMetric::kLength;
  params.law = BarLaw::kPaper;
  const SectorStart initial = SortAgents(start.annulus);

  // The partition: computed (bars held from the start) or the paper's search (bars pinned, moving).
  std::vector<double> bars = initial.bars;
  std::vector<int> sector_agent = initial.order;  // user index of the agent in charge of each sector
  Eigen::MatrixX2d agents = initial.agents;       // their starts, sector order
  ChosenPartition chosen;
  double pinned_angle = 0;
  const auto search_begin = std::chrono::steady_clock::now();
  if (o.search == SearchMode::kComputed) {
    absl::StatusOr<ChosenPartition> c = ComputedSearch(model, o, params.metric, plan.search);
    if (!c.ok()) return c.status();
    chosen = *std::move(c);
    plan.k_best = chosen.record;
    bars = chosen.bars;
    // Sorted agents take the sectors in turn, offset where the fleet travels least.
    const int offset = CyclicAssignment(initial.agents, chosen.targets, r0);
    for (int k = 0; k < n; ++k) {
      const int i = ((k - offset) % n + n) % n;
      sector_agent[k] = initial.order[i];
      agents.row(k) = initial.agents.row(i);
    }
  } else {
    absl::StatusOr<double> angle = LiteralSearch(model, o, params, initial, plan.search, plan.steps);
    if (!angle.ok()) return angle.status();
    pinned_angle = *angle;
    const auto best =
        std::min_element(plan.search.begin(), plan.search.end(),
                         [](const SearchRecord& a, const SearchRecord& b) { return a.cost_world < b.cost_world; });
    plan.k_best = best->k;
  }
  plan.search_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - search_begin).count();

  // The fleet's run from its real start.
  Eigen::MatrixX2d start_world(n, 2);
  for (int k = 0; k < n; ++k) start_world.row(k) = start.world.row(sector_agent[k]);
  // The agent of each row of the run (its robot); the same as the sector's unless robots traded
  // targets on the way (world placement).
  const std::vector<int> row_agent = sector_agent;
  const double apart = 2 * o.robot_radius + o.separation;
  PathRecorder recorder(model, start_world, o.max_speed, apart);
  const double max_time = o.max_time > 0 ? o.max_time : o.k_star * o.t_eps;
  const long max_steps = std::max(1L, std::lround(max_time / o.dt));
  const double rate = kToCentroidRate * o.k_p;
  Eigen::VectorXd workloads;
  std::vector<double> final_bars;
  double imbalance = 0;
  if (o.placement == Placement::kWorld) {
    // Bars held at the chosen partition; every agent along its shortest path to its target.
    workloads = chosen.workloads;
    final_bars = chosen.bars;
    imbalance = (workloads.maxCoeff() - workloads.minCoeff()) / workloads.mean();
    WorldApproach run(model, start_world, chosen.targets_world, apart);
    plan.max_target_distance = run.MaxRemaining();
    for (long s = 1; s <= max_steps && plan.max_target_distance > o.arrival_tolerance; ++s) {
      plan.max_target_distance = run.Step(o.dt, rate, o.max_speed);
      ++plan.steps;
      recorder.AppendWorld(run.positions());
      if (o.progress && s % 200 == 0 && !o.progress("final run", 0.9 + 0.1 * s / max_steps))
        return absl::CancelledError("plan cancelled");
      if (imbalance <= o.imbalance_tolerance && plan.max_target_distance <= o.arrival_tolerance)
        plan.converged_at = s * o.dt;
    }
    if (!plan.converged_at && imbalance <= o.imbalance_tolerance && plan.max_target_distance <= o.arrival_tolerance) {
      plan.converged_at = 0;  // every agent started at its target
    }
    // A sector is in the charge of the robot that went to its target.
    for (int k = 0; k < n; ++k) sector_agent[run.target_of(k)] = row_agent[k];
    plan.target_trades = static_cast<int>(run.trades());
  } else {
    SectorDynamics dynamics(model.mass(), params);
    if (absl::Status s = dynamics.Reset(bars, agents); !s.ok()) return s;
    if (o.search == SearchMode::kComputed) {
      dynamics.HoldBars(true);
    } else {
      int bar = 0;
      double best_d = 1e300;
      for (int i = 0; i < n; ++i) {
        const double d = std::abs(std::remainder(dynamics.bars()[i] - pinned_angle, kTwoPi));
        if (d < best_d) best_d = d, bar = i;
      }
      dynamics.Rotate(std::remainder(pinned_angle - dynamics.bars()[bar], kTwoPi), /*agents_too=*/false);
      dynamics.Pin(bar, pinned_angle);
    }
    dynamics.SetStepLimiter(recorder.MappedLimiter(o.dt));
    // The targets in the world: the chosen ones while the bars are held, else the moving centroids.
    auto world_targets = [&]() -> absl::StatusOr<Eigen::MatrixX2d> {
      if (o.search == SearchMode::kComputed) return chosen.targets_world;
      Eigen::MatrixX2d c(n, 2);
      for (int i = 0; i < n; ++i) c.row(i) = ClampToAnnulus(dynamics.Centroid(i), r0).transpose();
      return EngineToWorld(map, c);
    };
    for (long s = 1; s <= max_steps; ++s) {
      dynamics.Step(o.dt);
      ++plan.steps;
      recorder.AppendMapped();
      if (o.progress && s % 200 == 0 && !o.progress("final run", 0.9 + 0.1 * s / max_steps))
        return absl::CancelledError("plan cancelled");
      // Measured in metres every 10 steps once balanced (and whenever the annulus speed is small).
      if (dynamics.last_imbalance() > o.imbalance_tolerance) continue;
      if (s % 10 != 0 && dynamics.last_speed() > o.speed_tolerance) continue;
      absl::StatusOr<Eigen::MatrixX2d> targets = world_targets();
      if (!targets.ok()) return targets.status();
      if (FarthestFromTargets(model, recorder.world(), *targets) <= o.arrival_tolerance) {
        plan.converged_at = s * o.dt;
        break;
      }
    }
    // Where the run left the bars (held: the computed partition) and every sector's target.
    if (o.search == SearchMode::kLiteral) {
      const SectorQuadrature& q = dynamics.quadrature();
      chosen.targets.resize(n, 2);
      for (int i = 0; i < n; ++i) chosen.targets.row(i) = ClampToAnnulus(dynamics.Centroid(i), r0).transpose();
      absl::StatusOr<Eigen::MatrixX2d> world = EngineToWorld(map, chosen.targets);
      if (!world.ok()) return world.status();
      chosen.targets_world = *world;
      chosen.cost_world = WorldCost(model, q, chosen.targets_world);
      chosen.cost_mapped = MappedCost(q, chosen.targets);
    }
    plan.max_target_distance = FarthestFromTargets(model, recorder.world(), chosen.targets_world);
    workloads = dynamics.Workloads();
    imbalance = dynamics.Imbalance();
    final_bars = dynamics.bars();
  }
  plan.workloads.resize(n);
  plan.centroids.resize(n, 2);
  plan.positions.resize(n, 2);
  for (int k = 0; k < n; ++k) {
    plan.workloads[sector_agent[k]] = workloads[k];
    plan.centroids.row(sector_agent[k]) = chosen.targets_world.row(k);
    plan.positions.row(row_agent[k]) = recorder.world().row(k);
  }
  plan.imbalance = imbalance;
  plan.separated_targets = chosen.separated;
  plan.crowded_targets = chosen.crowded;
  for (int k = 0; k < n; ++k) {
    PlanBar b;
    b.angle = WrapAngle(final_bars[k]);
    b.agent = sector_agent[k];
    b.pieces = model.BarPieces(b.angle);
    plan.bars.push_back(std::move(b));
  }
  const std::vector<Eigen::MatrixX2d> paths = recorder.Finish();
  plan.paths.resize(n);
  plan.path_lengths.resize(n);
  for (int k = 0; k < n; ++k) {
    plan.paths[row_agent[k]] = paths[k];
    plan.path_lengths[row_agent[k]] = recorder.lengths()[k];
  }
  plan.collisions = recorder.collisions();
  plan.closest_approach = n > 1 ? recorder.closest() : 0;
  plan.close_approaches = recorder.close_approaches();
  plan.cost_world = chosen.cost_world;
  plan.cost_mapped = chosen.cost_mapped;
  return absl::OkStatus();
}

}  // namespace covplan
