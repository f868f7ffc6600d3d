#include "covplan/conformal/beltrami.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <vector>

#include <Eigen/LU>

namespace covplan {
namespace {

struct AffineParts {
  std::complex<double> fz, fzbar;
};

// Wirtinger derivatives of the affine map sending triangle f of V onto triangle f of W.
AffineParts Derivatives(const Eigen::MatrixX2d& V, const Eigen::MatrixX2d& W, const Eigen::MatrixX3i& F,
                        Eigen::Index f) {
  const Eigen::Vector2d p0 = V.row(F(f, 0)), p1 = V.row(F(f, 1)), p2 = V.row(F(f, 2));
  const Eigen::Vector2d q0 = W.row(F(f, 0)), q1 = W.row(F(f, 1)), q2 = W.row(F(f, 2));
  Eigen::Matrix2d E, G;
  E << p1 - p0, p2 - p0;
  G << q1 - q0, q2 - q0;
  const Eigen::Matrix2d J = G * E.inverse();  // [dX/dx dX/dy; dY/dx dY/dy]
  const double a = J(0, 0), b = J(0, 1), c = J(1, 0), d = J(1, 1);
  return {0.5 * std::complex<double>(a + d, c - b), 0.5 * std::complex<double>(a - d, c + b)};
}

}  // namespace

Eigen::VectorXcd BeltramiCoefficients(const Eigen::MatrixX2d& V, const Eigen::MatrixX2d& W, const Eigen::MatrixX3i& F) {
  Eigen::VectorXcd mu(F.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const AffineParts d = Derivatives(V, W, F, f);
    mu[f] = std::abs(d.fz) > 0 ? d.fzbar / d.fz : std::complex<double>(std::numeric_limits<double>::infinity(), 0);
  }
  return mu;
}

DistortionStats SummarizeDistortion(const Eigen::MatrixX2d& V, const Eigen::MatrixX2d& W, const Eigen::MatrixX3i& F) {
  DistortionStats s;
  const Eigen::Index n = F.rows();
  if (n == 0) return s;
  std::vector<double> k(n);
  double sum = 0.0;
  for (Eigen::Index f = 0; f < n; ++f) {
    const AffineParts d = Derivatives(V, W, F, f);
    const double jac = std::norm(d.fz) - std::norm(d.fzbar);
    if (!(jac > 0)) ++s.flipped;
    k[f] = std::abs(d.fz) > 0 ? std::abs(d.fzbar) / std::abs(d.fz) : std::numeric_limits<double>::infinity();
    sum += k[f];
  }
  s.mean = sum / n;
  s.max = *std::max_element(k.begin(), k.end());
  const size_t rank = static_cast<size_t>(std::ceil(0.95 * n)) - 1;
  std::nth_element(k.begin(), k.begin() + rank, k.end());
  s.p95 = k[rank];
  return s;
}

}  // namespace covplan
