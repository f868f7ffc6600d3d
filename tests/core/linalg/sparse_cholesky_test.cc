#include "covplan/linalg/sparse_cholesky.h"

#include <gtest/gtest.h>

namespace covplan {
namespace {

Eigen::SparseMatrix<double> PathLaplacian(int n) {
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) {
    t.emplace_back(i, i, 2.0);
    if (i + 1 < n) {
      t.emplace_back(i, i + 1, -1.0);
      t.emplace_back(i + 1, i, -1.0);
    }
  }
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  return A;
}

TEST(SparseCholesky, SolvesSeveralRightHandSides) {
  const int n = 200;
  const Eigen::SparseMatrix<double> A = PathLaplacian(n);
  absl::StatusOr<SparseCholesky> chol = SparseCholesky::Factorize(A);
  ASSERT_TRUE(chol.ok()) << chol.status();
  Eigen::MatrixXd X(n, 2);
  for (int i = 0; i < n; ++i) X.row(i) << std::sin(0.1 * i), i * 0.5;
  const Eigen::MatrixXd B = A * X;
  EXPECT_LT((chol->Solve(B) - X).norm(), 1e-9 * X.norm());
  EXPECT_EQ(chol->rows(), n);
  EXPECT_GT(chol->factor_nonzeros(), n - 1);
}

TEST(SparseCholesky, ReportsIndefiniteMatrix) {
  Eigen::SparseMatrix<double> A = PathLaplacian(5);
  A.coeffRef(2, 2) = -3.0;
  EXPECT_EQ(SparseCholesky::Factorize(A).status().code(), absl::StatusCode::kFailedPrecondition);
}

TEST(SparseCholesky, HandlesEmptySystem) {
  absl::StatusOr<SparseCholesky> chol = SparseCholesky::Factorize(Eigen::SparseMatrix<double>(0, 0));
  ASSERT_TRUE(chol.ok());
  EXPECT_EQ(chol->Solve(Eigen::MatrixXd(0, 3)).cols(), 3);
}

}  // namespace
}  // namespace covplan
