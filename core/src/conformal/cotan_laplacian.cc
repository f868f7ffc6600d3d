#include "covplan/conformal/cotan_laplacian.h"

namespace covplan {

CotanWeights ComputeCotanWeights(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F) {
  CotanWeights w(F.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector2d p[3] = {V.row(F(f, 0)), V.row(F(f, 1)), V.row(F(f, 2))};
    const Eigen::Vector2d e1 = p[1] - p[0], e2 = p[2] - p[0];
    const double twice_area = e1.x() * e2.y() - e1.y() * e2.x();
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector2d a = p[(k + 1) % 3] - p[k], b = p[(k + 2) % 3] - p[k];
      // cot = (a . b) / |a x b|, and |a x b| is twice the area for every corner.
      w(f, k) = 0.5 * a.dot(b) / twice_area;
    }
  }
  return w;
}

Eigen::SparseMatrix<double> StiffnessMatrix(const CotanWeights& w, const Eigen::MatrixX3i& F, int num_vertices) {
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(12 * F.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int i = F(f, (k + 1) % 3), j = F(f, (k + 2) % 3);
      const double c = w(f, k);
      triplets.emplace_back(i, j, -c);
      triplets.emplace_back(j, i, -c);
      triplets.emplace_back(i, i, c);
      triplets.emplace_back(j, j, c);
    }
  }
  Eigen::SparseMatrix<double> K(num_vertices, num_vertices);
  K.setFromTriplets(triplets.begin(), triplets.end());
  return K;
}

double DirichletEnergy(const CotanWeights& w, const Eigen::MatrixX3i& F, const Eigen::VectorXd& u) {
  double energy = 0.0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const double d = u[F(f, (k + 1) % 3)] - u[F(f, (k + 2) % 3)];
      energy += w(f, k) * d * d;
    }
  }
  return energy;
}

Eigen::MatrixXd DirichletRhs(const CotanWeights& w, const Eigen::MatrixX3i& F, const std::vector<int>& interior_index,
                             int n_interior, const Eigen::MatrixXd& g) {
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n_interior, g.cols());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, (k + 1) % 3), b = F(f, (k + 2) % 3);
      const int ia = interior_index[a], ib = interior_index[b];
      // K_ab = -w: an interior row a gains +w g_b for each boundary neighbour b.
      if (ia >= 0 && ib < 0) rhs.row(ia) += w(f, k) * g.row(b);
      if (ib >= 0 && ia < 0) rhs.row(ib) += w(f, k) * g.row(a);
    }
  }
  return rhs;
}

Eigen::SparseMatrix<double> Restrict(const Eigen::SparseMatrix<double>& K, const std::vector<char>& keep,
                                     std::vector<int>& index) {
  index.assign(keep.size(), -1);
  int n = 0;
  for (size_t v = 0; v < keep.size(); ++v) {
    if (keep[v]) index[v] = n++;
  }
  return Collapse(K, index, n);
}

Eigen::SparseMatrix<double> Collapse(const Eigen::SparseMatrix<double>& K, const std::vector<int>& index, int n) {
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(K.nonZeros());
  for (int col = 0; col < K.outerSize(); ++col) {
    if (index[col] < 0) continue;
    for (Eigen::SparseMatrix<double>::InnerIterator it(K, col); it; ++it) {
      if (index[it.row()] >= 0) triplets.emplace_back(index[it.row()], index[col], it.value());
    }
  }
  Eigen::SparseMatrix<double> R(n, n);
  R.setFromTriplets(triplets.begin(), triplets.end());  // duplicates add up
  return R;
}

}  // namespace covplan
