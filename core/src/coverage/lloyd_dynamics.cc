#include "covplan/coverage/lloyd_dynamics.h"

#include <limits>

#include "covplan/coverage/length_metric.h"
#include "covplan/coverage/sector_dynamics.h"

namespace covplan {

LloydDynamics::LloydDynamics(const MassNodes& nodes, LloydSpace space, double k_p, double r0)
    : nodes_(nodes), space_(space), k_p_(k_p), r0_(r0), total_(nodes.mass.sum()) {}

const Eigen::MatrixX2d& LloydDynamics::Positions() const {
  return space_ == LloydSpace::kWorld ? nodes_.world : nodes_.annulus;
}

void LloydDynamics::Reset(const Eigen::MatrixX2d& agents) {
  agents_ = agents;
  last_speed_ = 0;
}

std::vector<int> LloydDynamics::Assignment() const {
  const Eigen::MatrixX2d& q = Positions();
  std::vector<int> owner(q.rows(), 0);
  for (Eigen::Index j = 0; j < q.rows(); ++j) {
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < agents_.rows(); ++i) {
      const double d = (agents_.row(i) - q.row(j)).squaredNorm();
      if (d < best) best = d, owner[j] = static_cast<int>(i);
    }
  }
  return owner;
}

Eigen::VectorXd LloydDynamics::Workloads() const {
  Eigen::VectorXd m = Eigen::VectorXd::Zero(agents_.rows());
  const std::vector<int> owner = Assignment();
  for (size_t j = 0; j < owner.size(); ++j) m[owner[j]] += nodes_.mass[j];
  return m;
}

Eigen::MatrixX2d LloydDynamics::Centroids() const {
  const Eigen::MatrixX2d& q = Positions();
  const std::vector<int> owner = Assignment();
  Eigen::VectorXd m = Eigen::VectorXd::Zero(agents_.rows());
  Eigen::MatrixX2d moment = Eigen::MatrixX2d::Zero(agents_.rows(), 2);
  for (size_t j = 0; j < owner.size(); ++j) {
    m[owner[j]] += nodes_.mass[j];
    moment.row(owner[j]) += nodes_.mass[j] * q.row(j);
  }
  Eigen::MatrixX2d c = agents_;
  for (Eigen::Index i = 0; i < c.rows(); ++i) {
    if (m[i] > 0) c.row(i) = moment.row(i) / m[i];
  }
  return c;
}

void LloydDynamics::Step(double dt) {
  const Eigen::MatrixX2d& q = Positions();
  const std::vector<int> owner = Assignment();
  const Eigen::Index n = agents_.rows();
  Eigen::VectorXd m = Eigen::VectorXd::Zero(n);
  Eigen::MatrixX2d moment = Eigen::MatrixX2d::Zero(n, 2);
  for (size_t j = 0; j < owner.size(); ++j) {
    m[owner[j]] += nodes_.mass[j];
    moment.row(owner[j]) += nodes_.mass[j] * q.row(j);
  }
  const double scale = kWorkloadScale / total_;
  last_speed_ = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    // -k_p dJ/dp = -2 k_p (M p - first moment), masses in percent of the total.
    const Eigen::Vector2d p = agents_.row(i).transpose();
    Eigen::Vector2d u = -2 * k_p_ * scale * (m[i] * p - moment.row(i).transpose());
    if (space_ == LloydSpace::kAnnulus) u = TangentToAnnulus(p, u, r0_);
    last_speed_ = std::max(last_speed_, u.norm());
    const Eigen::Vector2d next = p + dt * u;
    agents_.row(i) = (space_ == LloydSpace::kAnnulus ? ClampToAnnulus(next, r0_) : next).transpose();
  }
}

}  // namespace covplan
