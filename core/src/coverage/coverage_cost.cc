#include "covplan/coverage/coverage_cost.h"

#include <algorithm>
#include <cmath>

#include "covplan/coverage/length_metric.h"
#include "covplan/coverage/sector_cost.h"
#include "covplan/coverage/world_target.h"

namespace covplan {

double NodeSquaredDistance(const PolygonPaths::Field& field, const PolygonPaths::Query& query, const MassNode& node,
                           Eigen::Vector2d* gradient) {
  // A slice keeps its own centre; its whole cell's query lends it the corners in sight.
  const bool own = (query.point - node.world).squaredNorm() == 0;
  const Eigen::Vector2d point = own ? query.point : node.world;
  const PolygonPaths::Field::Route route = field.RouteTo(point, own ? query.offset : 0.0, query.sights, own);
  const Eigen::Vector2d d = point - route.from;
  const double r = d.norm(), spread = node.covariance.trace();
  const double lead = route.offset + route.before;
  if (!(lead > 0)) {
    if (gradient) *gradient = -2 * d;
    return r * r + spread;
  }
  // d = lead + |x - from|: E|x - from|^2 = r^2 + spread exactly, E|x - from| to second order
  // (bounded by its root mean square where the expansion fails, near the corner itself).
  double mean = r;
  if (r > 0) {
    const Eigen::Vector2d u = d / r;
    mean = std::min(r + 0.5 * (spread - u.dot(node.covariance * u)) / r, std::sqrt(r * r + spread));
  }
  if (gradient) {
    // Only the first leg, source -> route.first, moves with the source.
    const Eigen::Vector2d leg = field.source() - route.first;
    const double norm = leg.norm();
    *gradient = norm > 0 ? Eigen::Vector2d(2 * (lead + mean) * leg / norm) : Eigen::Vector2d::Zero();
  }
  return lead * lead + 2 * lead * mean + r * r + spread;
}

double WorldCost(const CoverageModel& model, const SectorQuadrature& q, const Eigen::MatrixX2d& agents_world) {
  double cost = 0;
  for (int i = 0; i < q.size(); ++i) {
    cost += EvaluateSectorWorldCost(model, q, i, agents_world.row(i).transpose(), false).value;
  }
  return cost / q.mass().total();
}

double MappedCost(const SectorQuadrature& q, const Eigen::MatrixX2d& agents_annulus) {
  double cost = 0;
  for (int i = 0; i < q.size(); ++i) {
    cost += EvaluateSectorCost(q, i, agents_annulus.row(i).transpose(), SectorMetric::kLength, false).value;
  }
  return cost / q.mass().total();
}

double WorldCost(const CoverageModel& model, const std::vector<int>& owner, const Eigen::MatrixX2d& agents_world) {
  const PolygonPaths& paths = model.paths();
  std::vector<PolygonPaths::Field> fields;
  for (Eigen::Index i = 0; i < agents_world.rows(); ++i)
    fields.push_back(paths.FieldFrom(agents_world.row(i).transpose()));
  const std::vector<MassNode>& cells = model.mass().cells();
  double cost = 0;
  for (size_t j = 0; j < cells.size(); ++j) {
    if (!(cells[j].mass > 0)) continue;
    cost += cells[j].mass * NodeSquaredDistance(fields[owner[j]], model.CellQuery(static_cast<int>(j)), cells[j]);
  }
  return cost / model.mass().total();
}

double MappedCost(const PushedMass& mass, const std::vector<int>& owner, const Eigen::MatrixX2d& agents_annulus) {
  const std::vector<MassNode>& cells = mass.cells();
  double cost = 0;
  for (size_t j = 0; j < cells.size(); ++j) {
    const double d = AnnulusDistance(agents_annulus.row(owner[j]).transpose(), cells[j].annulus, mass.inner_radius());
    cost += cells[j].mass * (d * d + cells[j].annulus_spread);
  }
  return cost / mass.total();
}

}  // namespace covplan
