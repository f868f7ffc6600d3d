#include <algorithm>
#include <cmath>
#include <optional>

#include "absl/strings/str_cat.h"
#include "coverage/path_recorder.h"
#include "coverage/plan_setup.h"
#include "coverage/strategy_plans.h"
#include "covplan/coverage/coverage_cost.h"
#include "covplan/coverage/length_metric.h"
#include "covplan/coverage/lloyd_dynamics.h"

namespace covplan {

absl::Status PlanVoronoi(const CoverageModel& model, const PlanOptions& o, const PlanStart& start, CoveragePlan& plan) {
  const AnnulusMap& map = model.map();
  const bool mapped = o.strategy == Strategy::kVoronoiMapped;
  const double r0 = map.inner_radius();
  const std::vector<MassNode>& cells = model.mass().cells();
  LloydDynamics lloyd(cells, mapped ? LloydSpace::kAnnulus : LloydSpace::kWorld, o.k_p, r0);
  lloyd.Reset(mapped ? start.annulus : start.world);
  PathRecorder recorder(model, start.world, o.max_speed, 2 * o.robot_radius + o.separation);
  lloyd.SetStepLimiter(mapped ? recorder.MappedLimiter(o.dt) : recorder.WorldLimiter(o.dt));
  // Speeds in the world are measured in half bounding diagonals, the annulus radius's analogue.
  const double speed_tolerance = mapped ? o.speed_tolerance : o.speed_tolerance * 0.5 * model.diagonal();
  const double max_time = o.max_time > 0 ? o.max_time : o.k_star * o.t_eps;
  const long max_steps = std::max(1L, std::lround(max_time / o.dt));
  // The cells' centroids in the world (a Euclidean centroid in Xi may fall in the hole: its
  // nearest point of Xi).
  auto world_centroids = [&]() -> absl::StatusOr<Eigen::MatrixX2d> {
    if (!mapped) return lloyd.Centroids();
    Eigen::MatrixX2d c = lloyd.Centroids();
    for (Eigen::Index i = 0; i < c.rows(); ++i) c.row(i) = ClampToAnnulus(c.row(i).transpose(), r0).transpose();
    absl::StatusOr<Eigen::MatrixX2d> cw = map.ToWorld(c);
    if (!cw.ok()) return absl::InternalError(absl::StrCat("centroid left the annulus: ", cw.status().message()));
    return cw;
  };
  long last_check = -1000;
  for (long s = 1; s <= max_steps; ++s) {
    lloyd.Step(o.dt);
    ++plan.steps;
    if (mapped) {
      recorder.AppendMapped();
    } else {
      recorder.AppendWorld(lloyd.agents());
    }
    if (o.progress && s % 200 == 0 && !o.progress("lloyd", static_cast<double>(s) / max_steps))
      return absl::CancelledError("plan cancelled");
    // Settled in speed, then measured in metres (every 20 steps while it is not there yet).
    if (lloyd.last_speed() <= speed_tolerance && s - last_check >= 20) {
      last_check = s;
      absl::StatusOr<Eigen::MatrixX2d> targets = world_centroids();
      if (!targets.ok()) return targets.status();
      if (FarthestFromTargets(model, recorder.world(), *targets) <= o.arrival_tolerance) {
        plan.converged_at = s * o.dt;
        break;
      }
    }
  }
  const Eigen::MatrixX2d world = recorder.world();
  plan.workloads = lloyd.Workloads();
  plan.imbalance = (plan.workloads.maxCoeff() - plan.workloads.minCoeff()) / plan.workloads.mean();
  plan.positions = world;
  absl::StatusOr<Eigen::MatrixX2d> centroids = world_centroids();
  if (!centroids.ok()) return centroids.status();
  plan.centroids = *std::move(centroids);
  plan.max_target_distance = FarthestFromTargets(model, recorder.world(), plan.centroids);
  plan.paths = recorder.Finish();
  plan.path_lengths = recorder.lengths();
  plan.collisions = recorder.collisions();
  plan.closest_approach = o.agents > 1 ? recorder.closest() : 0;
  plan.close_approaches = recorder.close_approaches();
  // The costs of the Voronoi cells the agents ended with, on the one quadrature.
  const std::vector<int> owner = lloyd.Assignment();
  plan.cost_world = WorldCost(model, owner, world);
  std::optional<Eigen::MatrixX2d> annulus;
  if (mapped) {
    annulus = lloyd.agents();
  } else if (absl::StatusOr<Eigen::MatrixX2d> a = map.ToAnnulus(world); a.ok()) {
    annulus = *a;  // agents that ended in the obstacle have no image in Xi: no mapped cost then
  }
  if (annulus) plan.cost_mapped = MappedCost(model.mass(), owner, *annulus);
  return absl::OkStatus();
}

}  // namespace covplan
