#include "coverage/literal_search.h"

#include <algorithm>
#include <cmath>

#include "coverage/plan_setup.h"
#include "covplan/coverage/coverage_cost.h"

namespace covplan {
namespace {

constexpr double kTwoPi = 2 * M_PI;

int ClosestBar(const std::vector<double>& bars, double angle) {
  int best = 0;
  double best_d = 1e300;
  for (size_t i = 0; i < bars.size(); ++i) {
    const double d = std::abs(std::remainder(bars[i] - angle, kTwoPi));
    if (d < best_d) best_d = d, best = static_cast<int>(i);
  }
  return best;
}

}  // namespace

absl::StatusOr<double> LiteralSearch(const CoverageModel& model, const PlanOptions& o, const SectorParams& params,
                                     const SectorStart& initial, std::vector<SearchRecord>& records, int& steps) {
  SectorDynamics dynamics(model.mass(), params);
  if (absl::Status s = dynamics.Reset(initial.bars, initial.agents); !s.ok()) return s;
  const int per_rotation = std::max(1, static_cast<int>(std::lround(o.t_eps / o.dt)));
  const size_t first = records.size();
  for (int k = 1; k <= o.k_star; ++k) {
    const double target = kTwoPi * (k - 1) / o.k_star;
    const int bar = ClosestBar(dynamics.bars(), target);
    dynamics.Rotate(std::remainder(target - dynamics.bars()[bar], kTwoPi), /*agents_too=*/true);
    dynamics.Pin(bar, target);
    for (int s = 0; s < per_rotation; ++s) {
      dynamics.Step(o.dt);
      ++steps;
      // Within a rotation too: a rotation of many agents is seconds of work.
      if (s % 20 == 19 && o.progress &&
          !o.progress("search", 0.9 * (k - 1 + static_cast<double>(s) / per_rotation) / o.k_star)) {
        return absl::CancelledError("plan cancelled");
      }
      if (dynamics.last_imbalance() <= o.imbalance_tolerance && dynamics.last_speed() <= o.speed_tolerance) break;
    }
    absl::StatusOr<Eigen::MatrixX2d> world = EngineToWorld(model.map(), dynamics.agents());
    if (!world.ok()) return world.status();
    SearchRecord record;
    record.k = k;
    record.angle = target;
    record.cost_world = WorldCost(model, dynamics.quadrature(), *world);
    record.cost_mapped = dynamics.Cost();
    record.imbalance = dynamics.Imbalance();
    records.push_back(record);
    if (o.progress && !o.progress("search", 0.9 * k / o.k_star)) return absl::CancelledError("plan cancelled");
  }
  const auto best =
      std::min_element(records.begin() + first, records.end(),
                       [](const SearchRecord& a, const SearchRecord& b) { return a.cost_world < b.cost_world; });
  return best->angle;
}

}  // namespace covplan
