#include "coverage/computed_search.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "absl/strings/str_cat.h"

#include "coverage/parallel_sectors.h"
#include "coverage/plan_setup.h"
#include "covplan/coverage/balanced_partition.h"
#include "covplan/coverage/coverage_cost.h"
#include "covplan/coverage/length_metric.h"
#include "covplan/coverage/sector_quadrature.h"
#include "covplan/coverage/world_target.h"

namespace covplan {

absl::StatusOr<ChosenPartition> MeasurePartition(const CoverageModel& model, const PlanOptions& options, double c0,
                                                 SectorMetric metric, const ChosenPartition* near, Measure measure) {
  const PushedMass& mass = model.mass();
  const double r0 = mass.inner_radius();
  const int agents = options.agents;
  ChosenPartition p;
  p.bars = BalancedBars(mass, c0, agents);
  SectorQuadrature q(mass);
  q.Update(p.bars);
  p.targets.resize(agents, 2);
  ForEachSector(agents, [&](int i) {
    Eigen::Vector2d hint;
    if (near) hint = near->targets.row(i).transpose();
    // A Euclidean centroid may fall in the hole: the target is its nearest point of Xi.
    const Eigen::Vector2d c = ClampToAnnulus(SectorCentroid(q, i, metric, near ? &hint : nullptr), r0);
    p.targets(i, 0) = c.x(), p.targets(i, 1) = c.y();
  });
  absl::StatusOr<Eigen::MatrixX2d> world = EngineToWorld(model.map(), p.targets);
  if (!world.ok()) return world.status();
  p.targets_world = *std::move(world);
  if (options.placement == Placement::kWorld) {
    // The annulus centroid and the neighbour's target start the world descent.
    std::vector<double> values(agents);
    WorldTargetOptions how;
    const bool sample = measure == Measure::kSample;
    how.quadrature = sample ? WorldQuadrature::kCoarse : WorldQuadrature::kFull;
    how.multistart = sample || !near;
    // Near the best member a bar can move far across the site within a hair of c0 (round the end
    // of an obstacle), leaving the neighbour's target outside its sector; a single descent from
    // the annulus centroid alone then lands in another basin (measured on the warehouse for 4
    // agents: every refinement step 30 to 40 % above the member it started from, so the
    // refinement never improved on the sample).
    how.multistart_if_cold = true;
    ForEachSector(agents, [&](int i) {
      std::vector<Eigen::Vector2d> starts = {p.targets_world.row(i).transpose()};
      if (near) starts.push_back(near->targets_world.row(i).transpose());
      const WorldTarget t = MinimiseSectorWorldCost(model, q, i, starts, how);
      p.targets_world(i, 0) = t.point.x(), p.targets_world(i, 1) = t.point.y();
      values[i] = sample ? EvaluateSectorWorldCost(model, q, i, t.point, false).value : t.value;
    });
    p.separated =
        SeparateTargets(model, q, 2 * options.robot_radius + options.separation, p.targets_world, values, &p.crowded);
    absl::StatusOr<Eigen::MatrixX2d> images = model.map().ToAnnulus(p.targets_world);
    if (!images.ok()) return absl::InternalError(absl::StrCat("a target left the site: ", images.status().message()));
    for (int i = 0; i < agents; ++i) p.targets.row(i) = ClampToAnnulus(images->row(i).transpose(), r0).transpose();
    p.cost_world = std::accumulate(values.begin(), values.end(), 0.0) / mass.total();
  } else {
    p.cost_world = WorldCost(model, q, p.targets_world);
  }
  p.cost_mapped = MappedCost(q, p.targets);
  p.workloads.resize(agents);
  for (int i = 0; i < agents; ++i) p.workloads[i] = mass.Sector(p.bars[i], q.SectorEnd(i));
  return p;
}

absl::StatusOr<ChosenPartition> ComputedSearch(const CoverageModel& model, const PlanOptions& o, SectorMetric metric,
                                               std::vector<SearchRecord>& records) {
  const int n = o.agents;
  const double period = model.mass().total() / n;
  const size_t first_record = records.size();
  std::vector<ChosenPartition> measured;
  ChosenPartition best;
  auto measure = [&](double c0, Measure how) -> absl::StatusOr<double> {
    absl::StatusOr<ChosenPartition> p =
        MeasurePartition(model, o, c0, metric, measured.empty() ? nullptr : &measured.back(), how);
    if (!p.ok()) return p.status();
    SearchRecord r;
    r.k = static_cast<int>(records.size() - first_record) + 1;
    r.angle = p->bars[0];
    r.cost_world = p->cost_world;
    r.cost_mapped = p->cost_mapped;
    r.imbalance = (p->workloads.maxCoeff() - p->workloads.minCoeff()) / p->workloads.mean();
    records.push_back(r);
    p->record = r.k;
    const double cost = p->cost_world;
    if (measured.empty() || cost < best.cost_world) {
      best = *p;
    }
    measured.assign(1, *std::move(p));
    return cost;
  };
  const int samples = o.k_star;
  int best_sample = 0;
  double best_sampled = 0;
  for (int k = 0; k < samples; ++k) {
    absl::StatusOr<double> cost = measure(period * k / samples, Measure::kSample);
    if (!cost.ok()) return cost.status();
    if (k == 0 || *cost < best_sampled) best_sampled = *cost, best_sample = k;
    if (o.progress && !o.progress("search", 0.6 * (k + 1) / samples)) return absl::CancelledError("plan cancelled");
  }
  // J'(c0) is piecewise smooth with kinks (where a shortest route switches corner), so it can
  // have several local minima between two samples: a second, finer sampling between the best
  // sample's neighbours, then Brent's minimisation (golden sections and parabolas) between the best
  // point's neighbours there, to a millionth of the family's period.
  const double step = period / samples;
  double centre = period * best_sample / samples, centre_cost = best_sampled;
  if (samples > 1) {
    constexpr int kFine = 10;
    for (int j = 1; j < kFine; ++j) {
      const double c0 = centre - step + 2 * step * j / kFine;
      if (j == kFine / 2) continue;  // the best sample itself
      absl::StatusOr<double> cost = measure(c0, Measure::kSample);
      if (!cost.ok()) return cost.status();
      if (*cost < centre_cost) centre_cost = *cost, best_sample = -1, centre = c0;
    }
    if (o.progress && !o.progress("search", 0.7)) return absl::CancelledError("plan cancelled");
  }
  // The samples' targets were sought on the coarse quadrature: the best one is measured again on
  // the full one (its targets refined from the sampled ones) before the refinement compares.
  {
    measured.assign(1, best);  // its own sampled targets start it
    absl::StatusOr<double> cost = measure(centre, Measure::kRefine);
    if (!cost.ok()) return cost.status();
    centre_cost = std::min(centre_cost, *cost);
  }
  const double fine = 2 * step / 10;
  double a = centre - fine, b = centre + fine;
  double x = centre, w = x, v = x, fx = centre_cost, fw = fx, fv = fx;
  double d = 0, e = 0;
  const double golden = 0.5 * (3 - std::sqrt(5.0));
  for (int it = 0; it < 30 && samples > 1; ++it) {
    const double m = 0.5 * (a + b), tol = 1e-6 * period;
    if (std::abs(x - m) <= 2 * tol - 0.5 * (b - a)) break;
    double u;
    bool parabola = false;
    if (std::abs(e) > tol) {
      const double r = (x - w) * (fx - fv), qq = (x - v) * (fx - fw);
      double p = (x - v) * qq - (x - w) * r, q2 = 2 * (qq - r);
      if (q2 > 0) p = -p;
      q2 = std::abs(q2);
      if (std::abs(p) < std::abs(0.5 * q2 * e) && p > q2 * (a - x) && p < q2 * (b - x)) {
        e = d;
        d = p / q2;
        parabola = true;
      }
    }
    if (!parabola) {
      e = (x < m ? b : a) - x;
      d = golden * e;
    }
    u = x + (std::abs(d) >= tol ? d : (d > 0 ? tol : -tol));
    absl::StatusOr<double> fu = measure(u, Measure::kRefine);
    if (!fu.ok()) return fu.status();
    if (*fu <= fx) {
      (u < x ? b : a) = x;
      v = w, fv = fw, w = x, fw = fx, x = u, fx = *fu;
    } else {
      (u < x ? a : b) = u;
      if (*fu <= fw || w == x) {
        v = w, fv = fw, w = u, fw = *fu;
      } else if (*fu <= fv || v == x || v == w) {
        v = u, fv = *fu;
      }
    }
    if (o.progress && !o.progress("search", 0.7 + 0.2 * (it + 1) / 30)) return absl::CancelledError("plan cancelled");
  }
  return best;
}

}  // namespace covplan
