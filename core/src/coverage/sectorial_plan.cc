#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include "coverage/computed_search.h"
#include "coverage/literal_search.h"
#include "coverage/path_recorder.h"
#include "coverage/strategy_plans.h"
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
    const auto best = std::min_element(plan.search.begin(), plan.search.end(),
                                       [](const SearchRecord& a, const SearchRecord& b) { return a.cost_world < b.cost_world; });
    plan.k_best = best->k;
  }
  plan.search_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - search_begin).count();

  // The fleet's run from its real start.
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
  Eigen::MatrixX2d start_world(n, 2);
  for (int k = 0; k < n; ++k) start_world.row(k) = start.world.row(sector_agent[k]);
  PathRecorder recorder(model, start_world, o.max_speed);
  dynamics.SetStepLimiter(recorder.MappedLimiter(o.dt));
  const double max_time = o.max_time > 0 ? o.max_time : o.k_star * o.t_eps;
  const long max_steps = std::max(1L, std::lround(max_time / o.dt));
  for (long s = 1; s <= max_steps; ++s) {
    dynamics.Step(o.dt);
    ++plan.steps;
    recorder.AppendMapped();
    if (o.progress && s % 200 == 0 && !o.progress("final run", 0.9 + 0.1 * s / max_steps)) return absl::CancelledError("plan cancelled");
    if (dynamics.last_imbalance() <= o.imbalance_tolerance && dynamics.last_speed() <= o.speed_tolerance) {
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
  const Eigen::VectorXd workloads = dynamics.Workloads();
  plan.workloads.resize(n);
  plan.centroids.resize(n, 2);
  plan.positions.resize(n, 2);
  for (int k = 0; k < n; ++k) {
    plan.workloads[sector_agent[k]] = workloads[k];
    plan.centroids.row(sector_agent[k]) = chosen.targets_world.row(k);
    plan.positions.row(sector_agent[k]) = recorder.world().row(k);
  }
  plan.imbalance = dynamics.Imbalance();
  for (int k = 0; k < n; ++k) {
    PlanBar b;
    b.angle = WrapAngle(dynamics.bars()[k]);
    b.agent = sector_agent[k];
    b.polyline = model.BarPolyline(b.angle);
    plan.bars.push_back(std::move(b));
  }
  const std::vector<Eigen::MatrixX2d> paths = recorder.Finish();
  plan.paths.resize(n);
  plan.path_lengths.resize(n);
  for (int k = 0; k < n; ++k) {
    plan.paths[sector_agent[k]] = paths[k];
    plan.path_lengths[sector_agent[k]] = recorder.lengths()[k];
  }
  plan.collisions = recorder.collisions();
  plan.cost_world = chosen.cost_world;
  plan.cost_mapped = chosen.cost_mapped;
  return absl::OkStatus();
}

}  // namespace covplan
