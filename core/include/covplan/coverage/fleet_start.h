// Where a fleet starts in Xi and which sector each agent takes: a default depot, agents sorted
// by annulus angle with bars half-way between neighbours (each agent in the sector it stands in),
// and, for a partition computed ahead, the cyclic assignment of sorted agents to sectors that
// travels least.
//
//   Eigen::MatrixX2d depot = DepotPositions(map.inner_radius(), n);
//   SectorStart s = SortAgents(depot);
#ifndef COVPLAN_COVERAGE_FLEET_START_H_
#define COVPLAN_COVERAGE_FLEET_START_H_

#include <vector>

#include <Eigen/Core>

namespace covplan {

// Where agents without a start position begin: n annulus positions in a short row about the angle
// 0 at the geometric mid radius sqrt(inner_radius).
Eigen::MatrixX2d DepotPositions(double inner_radius, int n);

// Agents in order of annulus angle, and bars half-way between neighbours: agent i's sector is
// the one after bar i.
struct SectorStart {
  std::vector<int> order;  // sorted position -> user index
  std::vector<double> bars;
  Eigen::MatrixX2d agents;  // N x 2 annulus positions in sorted order
};
SectorStart SortAgents(const Eigen::MatrixX2d& annulus);

// The offset j that sends agent i (in angle order) to target (i + j) mod N with the least sum of
// squared annulus length-metric distances. agents, targets  N x 2 in Xi, both in angle order.
int CyclicAssignment(const Eigen::MatrixX2d& agents, const Eigen::MatrixX2d& targets, double inner_radius);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_FLEET_START_H_
