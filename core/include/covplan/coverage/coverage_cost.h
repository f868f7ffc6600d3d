// The costs a coverage plan reports, on one quadrature everywhere (search, report and tests):
//   cost_world   J' / M, the mass-weighted mean squared shortest-path distance inside the site
//                from each point to its agent (PAPER-NOTES 4), m^2;
//   cost_mapped  J / M, the same in Xi with the annulus length metric.
// Each node counts with its own spread: exact for a node its agent sees whole, second order for
// one reached round a corner (E[d^2] for d = L + |x - c| expanded about the node's centre).
//
//   double j_world = WorldCost(model, quadrature, agents_world);
#ifndef COVPLAN_COVERAGE_COVERAGE_COST_H_
#define COVPLAN_COVERAGE_COVERAGE_COST_H_

#include <vector>

#include <Eigen/Core>

#include "covplan/coverage/coverage_model.h"
#include "covplan/coverage/sector_quadrature.h"

namespace covplan {

// Sector i's nodes measured from agent i. agents_world  N x 2 metres, sector order.
double WorldCost(const CoverageModel& model, const SectorQuadrature& q, const Eigen::MatrixX2d& agents_world);
// agents_annulus  N x 2 positions in Xi, sector order.
double MappedCost(const SectorQuadrature& q, const Eigen::MatrixX2d& agents_annulus);

// Every quadrature cell j of the model measured from agent owner[j] (the Voronoi baselines).
double WorldCost(const CoverageModel& model, const std::vector<int>& owner, const Eigen::MatrixX2d& agents_world);
double MappedCost(const PushedMass& mass, const std::vector<int>& owner, const Eigen::MatrixX2d& agents_annulus);

// E[d^2] over one node for the distance field of one agent; `query` is the node's own or, for a
// slice, its whole cell's (the corners the cell's centre sees). With `gradient`, also its gradient
// with respect to the field's source (metres): the route's first leg moves with the source.
double NodeSquaredDistance(const PolygonPaths::Field& field, const PolygonPaths::Query& query, const MassNode& node,
                           Eigen::Vector2d* gradient = nullptr);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_COVERAGE_COST_H_
