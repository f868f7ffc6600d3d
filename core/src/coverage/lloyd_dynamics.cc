#include "covplan/coverage/lloyd_dynamics.h"

#include <algorithm>
#include <limits>

#include "covplan/coverage/length_metric.h"
#include "covplan/coverage/sector_dynamics.h"

namespace covplan {

LloydDynamics::LloydDynamics(const std::vector<MassNode>& nodes, LloydSpace space, double k_p, double r0)
    : nodes_(nodes), space_(space), k_p_(k_p), r0_(r0) {
  for (const MassNode& n : nodes_) total_ += n.mass;
}

void LloydDynamics::Reset(const Eigen::MatrixX2d& agents) {
  agents_ = agents;
  last_speed_ = 0;
}

std::vector<int> LloydDynamics::Assignment() const {
  std::vector<int> owner(nodes_.size(), 0);
  for (size_t j = 0; j < nodes_.size(); ++j) {
    const Eigen::Vector2d& q = Position(nodes_[j]);
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < agents_.rows(); ++i) {
      const double d = (agents_.row(i).transpose() - q).squaredNorm();
      if (d < best) best = d, owner[j] = static_cast<int>(i);
    }
  }
  return owner;
}

Eigen::VectorXd LloydDynamics::Workloads() const {
  Eigen::VectorXd m = Eigen::VectorXd::Zero(agents_.rows());
  const std::vector<int> owner = Assignment();
  for (size_t j = 0; j < owner.size(); ++j) m[owner[j]] += nodes_[j].mass;
  return m;
}

Eigen::MatrixX2d LloydDynamics::Centroids() const {
  const std::vector<int> owner = Assignment();
  Eigen::VectorXd m = Eigen::VectorXd::Zero(agents_.rows());
  Eigen::MatrixX2d moment = Eigen::MatrixX2d::Zero(agents_.rows(), 2);
  for (size_t j = 0; j < owner.size(); ++j) {
    m[owner[j]] += nodes_[j].mass;
    moment.row(owner[j]) += nodes_[j].mass * Position(nodes_[j]).transpose();
  }
  Eigen::MatrixX2d c = agents_;
  for (Eigen::Index i = 0; i < c.rows(); ++i) {
    if (m[i] > 0) c.row(i) = moment.row(i) / m[i];
  }
  return c;
}

void LloydDynamics::Step(double dt) {
  const std::vector<int> owner = Assignment();
  const Eigen::Index n = agents_.rows();
  Eigen::VectorXd m = Eigen::VectorXd::Zero(n);
  Eigen::MatrixX2d moment = Eigen::MatrixX2d::Zero(n, 2);
  for (size_t j = 0; j < owner.size(); ++j) {
    m[owner[j]] += nodes_[j].mass;
    moment.row(owner[j]) += nodes_[j].mass * Position(nodes_[j]).transpose();
  }
  const double scale = kWorkloadScale / total_;
  last_speed_ = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    // -k_p dJ/dp = -2 k_p (M p - first moment), masses in percent of the total; J's Hessian is
    // 2 k_p M, which the implicit step divides out.
    const Eigen::Vector2d p = agents_.row(i).transpose();
    const double k = 2 * k_p_ * scale;
    Eigen::Vector2d move = -dt * k * (m[i] * p - moment.row(i).transpose()) / (1 + dt * k * m[i]);
    if (space_ == LloydSpace::kAnnulus) move = TangentToAnnulus(p, move, r0_);
    const bool annulus = space_ == LloydSpace::kAnnulus;
    const double r0 = r0_;
    const std::function<Eigen::Vector2d(double)> along = [&](double f) -> Eigen::Vector2d {
      const Eigen::Vector2d x = p + f * move;
      return annulus ? ClampToAnnulus(x, r0) : x;
    };
    const double fraction = limiter_ ? std::clamp(limiter_(static_cast<int>(i), p, along), 0.0, 1.0) : 1.0;
    const Eigen::Vector2d next = along(fraction);
    last_speed_ = std::max(last_speed_, (next - p).norm() / dt);
    agents_.row(i) = next.transpose();
  }
}

}  // namespace covplan
