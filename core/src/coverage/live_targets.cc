#include "covplan/coverage/live_targets.h"

#include "covplan/coverage/sector_quadrature.h"
#include "covplan/coverage/world_target.h"

namespace covplan {

LiveTargets ComputeLiveTargets(const LiveTargetRequest& request, const std::atomic<bool>* cancel) {
  LiveTargets out;
  out.generation = request.generation;
  out.ids = request.ids;
  out.bars = request.bars;
  out.multistart = request.multistart;
  const int n = static_cast<int>(request.bars.size());
  if (!request.model || n == 0 || static_cast<int>(request.starts.size()) != n ||
      static_cast<int>(request.multistart.size()) != n || static_cast<int>(request.ids.size()) != n) {
    return out;  // not complete: nothing to adopt
  }
  const CoverageModel& model = *request.model;
  SectorQuadrature q(model.mass());
  q.Update(request.bars);
  out.points.resize(n, 2);
  std::vector<double> values(n);
  for (int i = 0; i < n; ++i) {
    if (cancel && cancel->load(std::memory_order_relaxed)) return out;
    WorldTargetOptions how;
    how.multistart = request.multistart[i] != 0;
    const WorldTarget t = MinimiseSectorWorldCost(model, q, i, request.starts[i], how);
    out.points.row(i) = t.point.transpose();
    values[i] = t.value;
    out.evaluations += t.evaluations;
  }
  if (request.separation > 0) {
    int crowded = 0;
    SeparateTargets(model, q, request.separation, out.points, values, &crowded);
  }
  out.complete = true;
  return out;
}

}  // namespace covplan
