// Sectorial coverage dynamics in the annulus Xi (Feng & Zhai, "Coverage Control"): N partition
// bars cut Xi into sectors, sector i from bar i to bar i + 1, agent i in charge of sector i. One
// step moves every agent by the control law
//   d p_i / dt = u_i = -k_p dJ/dp_i                 (eq. "CONTROLinput")
// with J = sum_i int_(E_i) d(q, p_i)^2 dmu(q) (SectorCost), workloads in percent of the total so
// that the gains act the same whatever the density's units and the region's size; then the bars
// by their law (BarDynamics). The agents' step is linearly implicit on the positive part of J's
// Hessian, (I + dt k H) dp = -dt k grad J: the radial stiffness next to the inner circle cannot
// make it overshoot at any dt. The metric is the annulus length metric, or (the paper's third
// comparison) the Euclidean one with a control barrier function keeping agents off the inner
// circle. Bars can be pinned (Algorithm 2) or held altogether (a computed partition).
//
//   SectorDynamics dynamics(mass, {});
//   absl::Status ok = dynamics.Reset(bars, agents);
//   for (int s = 0; s < steps; ++s) dynamics.Step(0.05);
#ifndef COVPLAN_COVERAGE_SECTOR_DYNAMICS_H_
#define COVPLAN_COVERAGE_SECTOR_DYNAMICS_H_

#include <functional>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "covplan/coverage/bar_dynamics.h"
#include "covplan/coverage/pushed_mass.h"
#include "covplan/coverage/sector_cost.h"
#include "covplan/coverage/sector_quadrature.h"

namespace covplan {

// How agents move (see the header comment):
enum class AgentLaw {
  kGradient,  // the paper's law, d p_i / dt = -k_p dJ/dp_i, linearly implicit steps
  // Along the geodesic of Xi to the sector's centroid (its global minimiser of J_i), approaching
  // it at the rate 50 k_p per time unit whatever N (the paper's law's rate for a quarter of the
  // mass): exact, so never past the target and never into the disk, at any dt.
  kToCentroid,
};

// Agent i's position before a step and where a fraction of the step would take it -> the
// fraction to take.
using StepLimiter = std::function<double(int, const Eigen::Vector2d&, const std::function<Eigen::Vector2d(double)>&)>;

struct SectorParams {
  double k_psi = 0.03;  // bar gain, rad per (time unit x percent of the total workload)
  double k_p = 0.1;     // agent gain
  SectorMetric metric = SectorMetric::kLength;
  double barrier_rate = 1.0;  // alpha of the barrier condition dh/dt >= -alpha h, h = |p|^2 - r0^2
  BarLaw law = BarLaw::kNormalized;
  AgentLaw agents = AgentLaw::kToCentroid;
};

// Workload fraction -> the percent units the gains act on.
constexpr double kWorkloadScale = 100.0;
// The to-centroid law's approach rate per unit k_p (per time unit): 2 k_p x 100 x 1/4, the paper's
// law's rate for a sector holding a quarter of the mass. The world approach uses it too.
constexpr double kToCentroidRate = 2 * kWorkloadScale / 4;

class SectorDynamics {
 public:
  SectorDynamics(const PushedMass& mass, const SectorParams& params);  // `mass` must outlive this

  // bars    N angles, strictly increasing by less than one turn in all (cyclic order)
  // agents  N x 2 annulus positions, agent i in charge of the sector after bar i
  absl::Status Reset(const std::vector<double>& bars, const Eigen::MatrixX2d& agents);
  // Holds bar `bar` at `angle` (moving it there now); -1 releases.
  void Pin(int bar, double angle);
  // Holds every bar where it is (true) or lets them follow their law again (false).
  void HoldBars(bool hold) { bars_held_ = hold; }
  // Turns the bars by delta radians, and the agents with them when `agents_too`.
  void Rotate(double delta, bool agents_too);
  void SetGains(double k_psi, double k_p);
  // Optional: given agent i's position before a step and the path the control law asks it to
  // take (along(f): where a fraction f of the move ends), returns the fraction to make, in (0, 1]
  // (a speed limit in the world).
  void SetStepLimiter(StepLimiter limiter) { limiter_ = std::move(limiter); }
  void Step(double dt);
  // Puts agent i at annulus position p (clamped into the annulus); the bars stay.
  void MoveAgent(int i, const Eigen::Vector2d& p);

  int size() const { return bars_.size(); }
  // Bar angles, increasing, bar 0 in [0, 2 pi); the last sector ends at bars()[0] + 2 pi.
  const std::vector<double>& bars() const { return bars_.bars(); }
  const Eigen::MatrixX2d& agents() const { return agents_; }
  int pinned() const { return bars_.pinned(); }
  const SectorParams& params() const { return params_; }
  // Workloads of the sectors, real units (sum = total mass).
  Eigen::VectorXd Workloads() const { return bars_.Workloads(); }
  // (max - min) / mean of the workloads.
  double Imbalance() const { return bars_.Imbalance(); }
  // Largest agent speed of the last step, annulus units per time unit.
  double last_speed() const { return last_speed_; }
  // Workload imbalance at the start of the last step (what the step acted on).
  double last_imbalance() const { return last_imbalance_; }
  // The centroid of sector i under the strategy's metric (SectorCentroid).
  Eigen::Vector2d Centroid(int i) const;
  // J / total mass with the length metric: the mass-weighted mean squared distance to the agent.
  double Cost() const;
  // The quadrature of the current bars.
  const SectorQuadrature& quadrature() const;

 private:
  const PushedMass& mass_;
  SectorParams params_;
  BarDynamics bars_;
  mutable SectorQuadrature quadrature_;
  mutable bool quadrature_stale_ = true;
  mutable std::vector<Eigen::Vector2d> centroid_hints_;
  Eigen::MatrixX2d agents_;
  bool bars_held_ = false;
  double last_speed_ = 0;
  double last_imbalance_ = 0;
  StepLimiter limiter_;
  std::vector<Eigen::Vector2d> targets_;  // kToCentroid: the centroids while the bars stand still
};

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_SECTOR_DYNAMICS_H_
