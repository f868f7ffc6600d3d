// Where an agent is sent in the site: the point of its own sector with the lowest world cost
//   F_i(p) = sum over sector i's quadrature nodes x of m_x E[d(p, x)^2],
// d the shortest path inside the site (PolygonPaths) and the density the real one: the functional
// whose sum over the sectors is cost_world (WorldCost), so a plan whose agents stand at these
// points minimises what it reports. The annulus (the paper's geodesic centroid in Xi, mapped back)
// only starts the search: F_i is minimised in the world by descent from several starts (the
// annulus centroid, the sector's previous target, its heaviest cells and, for a wide sector, the
// best points of a coarse grid), each step the Lloyd step -grad F_i / 2 m_i with backtracking, kept
// in the site and in the sector (a point is in sector i when its annulus image's angle lies between
// the sector's bars; a narrow part's point by its sweep coordinate). Targets of different agents
// closer than a minimum separation are moved apart to the best clear point of their sector nearby.
//
//   SectorWorldCost c = EvaluateSectorWorldCost(model, quadrature, i, p, true);
//   WorldTarget t = MinimiseSectorWorldCost(model, quadrature, i, starts);
#ifndef COVPLAN_COVERAGE_WORLD_TARGET_H_
#define COVPLAN_COVERAGE_WORLD_TARGET_H_

#include <vector>

#include <Eigen/Core>

#include "covplan/coverage/coverage_model.h"
#include "covplan/coverage/sector_quadrature.h"

namespace covplan {

// Which nodes a sector's world cost sums: the quadrature cells and slices (exact, what cost_world
// reports), or one node per whole bin (PushedMass::bin_summaries) and the slices, about 16 times
// fewer: a search's first look.
enum class WorldQuadrature { kFull, kCoarse };

struct SectorWorldCost {
  double mass = 0;                                     // of the sector, real units
  double value = 0;                                    // F_i(p), real units x m^2
  Eigen::Vector2d gradient = Eigen::Vector2d::Zero();  // dF_i/dp, real units x m
};

// F_i and (with_gradient) its gradient at the world point p (metres) over sector i of q.
SectorWorldCost EvaluateSectorWorldCost(const CoverageModel& model, const SectorQuadrature& q, int i,
                                        const Eigen::Vector2d& p, bool with_gradient,
                                        WorldQuadrature quadrature = WorldQuadrature::kFull);

// Whether the world point p (metres) lies in the site and in sector i of q.
bool InSector(const CoverageModel& model, const SectorQuadrature& q, int i, const Eigen::Vector2d& p);

struct WorldTarget {
  Eigen::Vector2d point = Eigen::Vector2d::Zero();  // world metres
  double value = 0;                                 // F_i there
  int evaluations = 0;                              // of F_i spent
};

struct WorldTargetOptions {
  WorldQuadrature quadrature = WorldQuadrature::kFull;
  // Starts of its own too (the sector's heaviest cells, a coarse grid over a wide sector) and
  // descents from the best two; false: one descent from the best of `starts` (a warm start from
  // a neighbouring partition's target).
  bool multistart = true;
  // With multistart false: multistart all the same when none of `starts` after the first lies in
  // the sector (the warm starts were left behind by a bar that moved).
  bool multistart_if_cold = false;
};

// The minimiser of F_i over sector i's part of the site, from `starts` (world metres; those
// outside the sector or the site are passed over) and, with multistart, the sector's heaviest
// cells. A sector without mass keeps its first start.
WorldTarget MinimiseSectorWorldCost(const CoverageModel& model, const SectorQuadrature& q, int i,
                                    const std::vector<Eigen::Vector2d>& starts, const WorldTargetOptions& options = {});

// Targets of different agents at least `min_distance` metres apart: sector by sector (heaviest
// first), a target too close to one already placed moves to the point of lowest F_i among the
// few points nearest it (on a grid of 1/16 of the distance, out to 12 times it) that lie in its
// sector, in the site and clear of every placed target. targets  N x 2 world metres, sector order (moved in place);
// values  F_i at them (updated). Returns how many targets moved; `unresolved` counts those for which no ring point was
// clear (they stay where they were).
int SeparateTargets(const CoverageModel& model, const SectorQuadrature& q, double min_distance,
                    Eigen::MatrixX2d& targets, std::vector<double>& values, int* unresolved);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_WORLD_TARGET_H_
