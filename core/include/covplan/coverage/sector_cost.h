// The coverage cost of one sector of Xi about a point, and the sector's centroid. The cost is
//   F(p) = integral over the sector of d(q, p)^2 dmu(q)
// with d the annulus length metric (the shortest path around the inner disk; PAPER-NOTES 4) or,
// for the paper's barrier comparison, the Euclidean distance. It comes with its gradient and its
// Hessian, in closed form: behind the disk d is t(r) + r0 |phi - phi_q| + const in polar
// coordinates, t the tangent length, whose radial curvature r0^2 / (r^2 t) is what makes the
// agents' flow stiff next to the inner circle (the control law takes implicit steps with it).
// The centroid is the global minimiser of F over Xi: for a wide sector F can have several local
// minima (the two ways round the disk), so it is sought from several starts.
//
//   SectorCost c = EvaluateSectorCost(quadrature, i, p, SectorMetric::kLength);
//   Eigen::Vector2d centroid = SectorCentroid(quadrature, i, SectorMetric::kLength, nullptr);
#ifndef COVPLAN_COVERAGE_SECTOR_COST_H_
#define COVPLAN_COVERAGE_SECTOR_COST_H_

#include <Eigen/Core>

#include "covplan/coverage/sector_quadrature.h"

namespace covplan {

enum class SectorMetric {
  kLength,            // geodesic distance in Xi around the inner disk
  kEuclideanBarrier,  // Euclidean distance, agents kept off the disk by a barrier function
};

struct SectorCost {
  double mass = 0;   // of the sector, real units
  double value = 0;  // F(p), with each node's own spread: real units x annulus length^2
  Eigen::Vector2d gradient = Eigen::Vector2d::Zero();
  Eigen::Matrix2d hessian = Eigen::Matrix2d::Zero();
};

// F and its derivatives at p (a point of Xi) over sector i of `q`; with_derivatives false leaves
// gradient and Hessian zero (the cheaper pass a line search needs).
SectorCost EvaluateSectorCost(const SectorQuadrature& q, int i, const Eigen::Vector2d& p, SectorMetric metric,
                              bool with_derivatives = true);

// The minimiser of F over Xi for the length metric (starting from `hint` too, when given: the
// sector's previous centroid); the plain centre of mass for kEuclideanBarrier, which may lie in
// the hole. A sector without mass gets the middle of its angular range at the mid radius.
Eigen::Vector2d SectorCentroid(const SectorQuadrature& q, int i, SectorMetric metric, const Eigen::Vector2d* hint);

// The 2 x 2 symmetric matrix with its negative eigenvalues raised to `floor`: a Hessian made
// positive definite for a Newton or implicit step.
Eigen::Matrix2d PositivePart(const Eigen::Matrix2d& h, double floor);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_SECTOR_COST_H_
