#include "covplan/coverage/sector_dynamics.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "covplan/coverage/coverage_cost.h"
#include "covplan/coverage/length_metric.h"

namespace covplan {

SectorDynamics::SectorDynamics(const PushedMass& mass, const SectorParams& params)
    : mass_(mass), params_(params), bars_(mass, params.law, params.k_psi), quadrature_(mass) {}

absl::Status SectorDynamics::Reset(const std::vector<double>& bars, const Eigen::MatrixX2d& agents) {
  if (agents.rows() != static_cast<Eigen::Index>(bars.size())) {
    return absl::InvalidArgumentError("agents: one position per bar");
  }
  if (absl::Status s = bars_.Reset(bars); !s.ok()) return s;
  agents_ = agents;
  for (Eigen::Index i = 0; i < agents_.rows(); ++i) {
    agents_.row(i) = ClampToAnnulus(agents_.row(i).transpose(), mass_.inner_radius()).transpose();
  }
  centroid_hints_.clear();
  targets_.clear();
  quadrature_stale_ = true;
  last_speed_ = 0;
  last_imbalance_ = bars_.Imbalance();
  return absl::OkStatus();
}

void SectorDynamics::Pin(int bar, double angle) {
  bars_.Pin(bar, angle);
  quadrature_stale_ = true;
  targets_.clear();
}

void SectorDynamics::Rotate(double delta, bool agents_too) {
  bars_.Rotate(delta);
  if (agents_too) {
    const Eigen::Matrix2d turn = Eigen::Rotation2Dd(delta).toRotationMatrix();
    agents_ = (agents_ * turn.transpose()).eval();
    for (Eigen::Vector2d& h : centroid_hints_) h = turn * h;
  }
  quadrature_stale_ = true;
  targets_.clear();
}

void SectorDynamics::SetGains(double k_psi, double k_p) {
  params_.k_psi = k_psi;
  params_.k_p = k_p;
  bars_.SetGain(k_psi);
}

void SectorDynamics::MoveAgent(int i, const Eigen::Vector2d& p) {
  agents_.row(i) = ClampToAnnulus(p, mass_.inner_radius()).transpose();
}

const SectorQuadrature& SectorDynamics::quadrature() const {
  if (quadrature_stale_) {
    quadrature_.Update(bars_.bars());
    quadrature_stale_ = false;
  }
  return quadrature_;
}

Eigen::Vector2d SectorDynamics::Centroid(int i) const {
  const SectorQuadrature& q = quadrature();
  if (static_cast<int>(centroid_hints_.size()) != size()) centroid_hints_.assign(size(), Eigen::Vector2d::Zero());
  const Eigen::Vector2d* hint = centroid_hints_[i].isZero() ? nullptr : &centroid_hints_[i];
  const Eigen::Vector2d c = SectorCentroid(q, i, params_.metric, hint);
  centroid_hints_[i] = c;
  return c;
}

double SectorDynamics::Cost() const { return MappedCost(quadrature(), agents_); }

void SectorDynamics::Step(double dt) {
  const int n = size();
  const double r0 = mass_.inner_radius();
  const double gain = params_.k_p * kWorkloadScale / mass_.total();
  const SectorQuadrature& q = quadrature();
  last_imbalance_ = bars_.Imbalance();
  last_speed_ = 0;
  const bool euclidean = params_.metric == SectorMetric::kEuclideanBarrier;
  const bool to_centroid = params_.agents == AgentLaw::kToCentroid && !euclidean;
  if (to_centroid && static_cast<int>(targets_.size()) != n) {
    targets_.resize(n);
    for (int i = 0; i < n; ++i) targets_[i] = Centroid(i);
  }
  for (int i = 0; i < n; ++i) {
    // The sector as it is at the start of the step (the bars move after every agent has).
    const Eigen::Vector2d p = agents_.row(i).transpose();
    std::function<Eigen::Vector2d(double)> along;
    if (to_centroid) {
      // Exponential approach along the geodesic: the fraction 1 - exp(-rate dt) of the way.
      const AnnulusGeodesic g = Geodesic(p, targets_[i], r0);
      const double travel = g.length() * -std::expm1(-kToCentroidRate * params_.k_p * dt);
      along = [g, travel](double f) { return g.At(f * travel); };
    } else {
      const SectorCost c = EvaluateSectorCost(q, i, p, params_.metric);
      Eigen::Vector2d move;
      if (euclidean) {
        Eigen::Vector2d u = -gain * c.gradient;
        // Barrier h = |p|^2 - r0^2 >= 0: the least change of u with 2 p.u >= -alpha h.
        const double h = p.squaredNorm() - r0 * r0;
        const double slack = 2 * p.dot(u) + params_.barrier_rate * h;
        if (slack < 0) u -= slack / (4 * p.squaredNorm()) * 2 * p;
        // The Euclidean cost's Hessian is 2 M I: the implicit step is the explicit one, damped.
        move = dt * u / (1 + 2 * dt * gain * c.mass);
      } else {
        const Eigen::Matrix2d h = PositivePart(c.hessian, 0.0);
        move = -(Eigen::Matrix2d::Identity() + dt * gain * h).ldlt().solve(dt * gain * c.gradient);
      }
      move = TangentToAnnulus(p, move, r0);
      along = [p, move, r0](double f) { return ClampToAnnulus(p + f * move, r0); };
    }
    const double fraction = limiter_ ? std::clamp(limiter_(i, p, along), 0.0, 1.0) : 1.0;
    const Eigen::Vector2d next = along(fraction);
    last_speed_ = std::max(last_speed_, (next - p).norm() / dt);
    agents_.row(i) = next.transpose();
  }
  if (!bars_held_) {
    const std::vector<double> before = bars_.bars();
    bars_.Step(dt);
    if (bars_.bars() != before) {
      quadrature_stale_ = true;
      targets_.clear();
    }
  }
}

}  // namespace covplan
