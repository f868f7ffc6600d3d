// Sectorial coverage dynamics in the annulus Xi (Feng & Zhai, "Coverage Control"): N partition
// bars psi_1 < ... < psi_N (cyclic) cut Xi into sectors, sector i from psi_i to psi_(i+1), agent i
// in charge of sector i. One explicit Euler step of
//   d psi_i / dt = k_psi (m_i - m_(i-1))             (eq. "partitioning dynamic")
//   d p_i / dt   = u_i = -k_p dJ/dp_i                 (eq. "CONTROLinput")
// with J = sum_i int_(E_i) d(q, p_i)^2 dmu(q). Workloads enter in percent of the total mass, so
// the gains act the same whatever the density's units and the region's size. The metric is the
// annulus length metric, or (the paper's third comparison) the Euclidean one with a control
// barrier function keeping agents off the inner circle. A pinned bar holds still (Algorithm 2).
// The length metric is stiff next to the inner circle: behind the disk d(p, q) has the radial
// curvature r0^2 / (|p|^2 t), t = sqrt(|p|^2 - r0^2) the tangent length, unbounded as p nears the
// circle. So each agent's step is taken as k equal Euler sub-steps, k the least that keeps
// dt / k times the linearised flow's fastest rate at or under 1 (no overshoot); k = 1 away from
// the circle, and with the paper's gains for any N >= 1.
//
//   SectorDynamics dynamics(mass, {});
//   absl::Status ok = dynamics.Reset(bars, agents);
//   for (int s = 0; s < steps; ++s) dynamics.Step(0.05);
#ifndef COVPLAN_COVERAGE_SECTOR_DYNAMICS_H_
#define COVPLAN_COVERAGE_SECTOR_DYNAMICS_H_

#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "covplan/coverage/pushed_mass.h"

namespace covplan {

enum class SectorMetric {
  kLength,            // geodesic distance in Xi around the inner disk
  kEuclideanBarrier,  // Euclidean distance, agents kept off the disk by a barrier function
};

struct SectorParams {
  double k_psi = 0.03;  // bar gain, rad per (time unit x percent of the total workload)
  double k_p = 0.1;     // agent gain
  SectorMetric metric = SectorMetric::kLength;
  double barrier_rate = 1.0;  // alpha of the barrier condition dh/dt >= -alpha h, h = |p|^2 - r0^2
};

// Workload fraction -> the percent units the gains act on.
constexpr double kWorkloadScale = 100.0;

// The centroid of the part of mu in the sector from angle a to angle b (counter-clockwise): the
// minimiser of int d(q, c)^2 dmu over c in Xi, for the length metric; the plain centre of mass
// for kEuclideanBarrier (which may lie in the hole). Annulus coordinates.
Eigen::Vector2d SectorCentroid(const PushedMass& mass, double a, double b, SectorMetric metric);

class SectorDynamics {
 public:
  SectorDynamics(const PushedMass& mass, const SectorParams& params);  // `mass` must outlive this

  // bars    N angles, strictly increasing by at most one turn in all (cyclic order)
  // agents  N x 2 annulus positions, agent i in charge of the sector after bar i
  absl::Status Reset(const std::vector<double>& bars, const Eigen::MatrixX2d& agents);
  // Holds bar `bar` at `angle` (moving it there now); -1 releases.
  void Pin(int bar, double angle);
  // Turns the bars by delta radians, and the agents with them when `agents_too`.
  void Rotate(double delta, bool agents_too);
  void Step(double dt);
  // Puts agent i at annulus position p (clamped into the annulus); the bars stay.
  void MoveAgent(int i, const Eigen::Vector2d& p);

  int size() const { return static_cast<int>(bars_.size()); }
  // Bar angles, increasing, bar 0 in [0, 2 pi); the last sector ends at bars()[0] + 2 pi.
  const std::vector<double>& bars() const { return bars_; }
  const Eigen::MatrixX2d& agents() const { return agents_; }
  int pinned() const { return pinned_; }
  // Workloads of the sectors, real units (sum = total mass).
  Eigen::VectorXd Workloads() const;
  // (max - min) / mean of the workloads.
  double Imbalance() const;
  // V = 1/2 sum (m_i - mean)^2, m in percent of the total.
  double Lyapunov() const;
  // Largest agent speed of the last step, annulus units per time unit.
  double last_speed() const { return last_speed_; }
  // Euler sub-steps agent i took in the last step.
  int substeps(int i) const { return substeps_[i]; }
  // Workload imbalance at the start of the last step (what the step acted on).
  double last_imbalance() const { return last_imbalance_; }
  // The centroid of sector i under the strategy's metric.
  Eigen::Vector2d Centroid(int i) const;
  // J / total mass with the length metric: the mass-weighted mean squared distance to the agent.
  double Cost() const;

 private:
  void Normalise();
  double SectorEnd(int i) const;  // unwrapped angle where sector i ends: the next bar
  const PushedMass& mass_;
  SectorParams params_;
  std::vector<double> bars_;
  Eigen::MatrixX2d agents_;
  int pinned_ = -1;
  double last_speed_ = 0;
  std::vector<int> substeps_;
  double last_imbalance_ = 0;
};

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_SECTOR_DYNAMICS_H_
