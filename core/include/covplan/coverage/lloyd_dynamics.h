// The Voronoi baselines of the paper's case study: continuous-time Lloyd descent
//   d p_i / dt = -k_p dJ/dp_i = -2 k_p M_i (p_i - c_i)
// over the Euclidean Voronoi partition of the quadrature cells, M_i and c_i the mass (percent of
// the total) and centre of mass of agent i's cell, in steps that are implicit in the quadratic
// (so never past c_i at any dt). In the annulus (positions kept in Xi) this is Lloyd in the mapped
// space; in the world it is plain Lloyd, which knows nothing of the obstacle and may drive agents
// into it.
//
//   LloydDynamics lloyd(mass.cells(), LloydSpace::kWorld, 0.1, 0.0);
//   lloyd.Reset(start);
//   lloyd.Step(0.05);
#ifndef COVPLAN_COVERAGE_LLOYD_DYNAMICS_H_
#define COVPLAN_COVERAGE_LLOYD_DYNAMICS_H_

#include <functional>
#include <vector>

#include <Eigen/Core>

#include "covplan/coverage/pushed_mass.h"
#include "covplan/coverage/sector_dynamics.h"

namespace covplan {

enum class LloydSpace { kAnnulus, kWorld };

class LloydDynamics {
 public:
  // nodes  must outlive this; r0  inner radius (kAnnulus keeps agents in Xi)
  LloydDynamics(const std::vector<MassNode>& nodes, LloydSpace space, double k_p, double r0);

  void Reset(const Eigen::MatrixX2d& agents);  // N x 2 positions in the dynamics' space
  // Optional: the fraction of agent i's move to make (a world speed limit; see SectorDynamics).
  void SetStepLimiter(StepLimiter limiter) { limiter_ = std::move(limiter); }
  void Step(double dt);

  const Eigen::MatrixX2d& agents() const { return agents_; }
  double last_speed() const { return last_speed_; }
  // Per node, the agent whose cell holds it (nearest agent) at the current positions.
  std::vector<int> Assignment() const;
  Eigen::VectorXd Workloads() const;   // cell masses, real units
  Eigen::MatrixX2d Centroids() const;  // cell centres of mass (an empty cell keeps its agent)

 private:
  const Eigen::Vector2d& Position(const MassNode& n) const {
    return space_ == LloydSpace::kWorld ? n.world : n.annulus;
  }
  const std::vector<MassNode>& nodes_;
  LloydSpace space_;
  double k_p_, r0_, total_ = 0;
  Eigen::MatrixX2d agents_;
  double last_speed_ = 0;
  StepLimiter limiter_;
};

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_LLOYD_DYNAMICS_H_
