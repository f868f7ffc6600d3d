// The partition bars of Xi and their dynamics (Feng & Zhai, eq. "partitioning dynamic"), in steps
// that cannot go unstable or leave cyclic order at any step size, with any density. Bar i starts
// sector i, which ends at bar i + 1; m_i is its workload. Two laws:
//   kPaper       d psi_i / dt = k_psi (m_i - m_(i-1)), workloads in percent of the total. Its
//                slowest mode decays at 4 k_psi omega sin^2(pi / N) (omega the angular density):
//                the settling time grows like N^2. Linearly implicit steps on its cyclic
//                tridiagonal Jacobian, halved should a bar ever overtake its neighbour.
//   kNormalized  d c_i / dt = g (m_i - m_(i-1)) for the cumulative mass c_i at bar i, with
//                g = k_psi (100 / 2 pi) sin^2(pi/4) / sin^2(pi/N) (sin^2(pi/2N) with a pinned bar,
//                the same slowest rate): linear in mass coordinates, so every N and every density settles
//                like N = 4 under the paper's law at a uniform density, the slowest mode at rate
//                4 g sin^2(pi/N) = 0.95 per time unit for the paper's k_psi. Backward Euler steps:
//                the matrix is an M-matrix with unit column sums, so the workloads stay positive
//                and sum to the total exactly; the bars follow by the inverse cumulative (one
//                Newton step from where a bar is, kept if it lands within a quarter of its move;
//                the workloads are always the cumulative where the bars are).
// A pinned bar holds still (Algorithm 2).
//
//   BarDynamics bars(mass, BarLaw::kNormalized, 0.03);
//   absl::Status ok = bars.Reset(angles);
//   bars.Step(0.05);
#ifndef COVPLAN_COVERAGE_BAR_DYNAMICS_H_
#define COVPLAN_COVERAGE_BAR_DYNAMICS_H_

#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "covplan/coverage/pushed_mass.h"

namespace covplan {

enum class BarLaw { kPaper, kNormalized };

class BarDynamics {
 public:
  // `mass` must outlive this; k_psi > 0, rad per (time unit x percent of the total workload).
  BarDynamics(const PushedMass& mass, BarLaw law, double k_psi);

  // bars  N >= 1 angles, strictly increasing, less than one turn in all.
  absl::Status Reset(const std::vector<double>& bars);
  // Holds bar `bar` at `angle` (moving it there now, nearest representative); -1 releases.
  void Pin(int bar, double angle);
  // Turns every bar by delta radians.
  void Rotate(double delta);
  void SetGain(double k_psi) { k_psi_ = k_psi; }
  void Step(double dt);

  int size() const { return static_cast<int>(bars_.size()); }
  int pinned() const { return pinned_; }
  BarLaw law() const { return law_; }
  // Increasing, bar 0 in [0, 2 pi); the last sector ends at bars()[0] + 2 pi.
  const std::vector<double>& bars() const { return bars_; }
  // Workloads of the sectors, real units (sum = total mass), from the cumulative masses.
  Eigen::VectorXd Workloads() const;
  // (max - min) / mean of the workloads.
  double Imbalance() const;

 private:
  void Normalise();
  void Refresh(int i);  // cumulative_[i] from bars_[i]
  void StepPaper(double dt, int depth);
  void StepNormalized(double dt);
  const PushedMass& mass_;
  BarLaw law_;
  double k_psi_;
  int pinned_ = -1;
  std::vector<double> bars_;
  std::vector<double> cumulative_;  // mass below each bar, unwrapped with it (+ total per turn)
};

// Solves the cyclic tridiagonal system a_i x_(i-1) + b_i x_i + c_i x_(i+1) = d_i (indices mod N,
// N >= 1), diagonally dominant by rows or by columns. Exposed for its test.
Eigen::VectorXd SolveCyclicTridiagonal(const Eigen::VectorXd& a, const Eigen::VectorXd& b, const Eigen::VectorXd& c,
                                       const Eigen::VectorXd& d);

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_BAR_DYNAMICS_H_
