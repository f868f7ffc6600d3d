// Sparse Cholesky factorisation of a symmetric positive definite matrix (CHOLMOD, supernodal,
// fill-reducing ordering by nested dissection), kept so that many right-hand sides can be solved
// against one factorisation. The CHOLMOD objects live behind a PIMPL and are freed by RAII.
//
//   absl::StatusOr<SparseCholesky> chol = SparseCholesky::Factorize(A);
//   Eigen::MatrixXd X = chol->Solve(B);
#ifndef COVPLAN_LINALG_SPARSE_CHOLESKY_H_
#define COVPLAN_LINALG_SPARSE_CHOLESKY_H_

#include <memory>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "absl/status/statusor.h"

namespace covplan {

class SparseCholesky {
 public:
  // A  n x n symmetric positive definite; only its lower triangle is read. Fails with
  // FailedPrecondition when A is not positive definite.
  static absl::StatusOr<SparseCholesky> Factorize(const Eigen::SparseMatrix<double>& A);

  SparseCholesky(SparseCholesky&&) noexcept;
  SparseCholesky& operator=(SparseCholesky&&) noexcept;
  ~SparseCholesky();

  // B  n x k right-hand sides; returns the n x k solutions of A X = B. Thread-compatible: use one
  // object from one thread at a time.
  Eigen::MatrixXd Solve(const Eigen::MatrixXd& B) const;

  int rows() const;
  // Non-zeros in the factor, a measure of its memory.
  long factor_nonzeros() const;

 private:
  struct Impl;
  explicit SparseCholesky(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Sets the BLAS thread count for its lifetime and restores the previous count after, when the BLAS
// in use is OpenBLAS (found at run time; a no-op with other BLAS libraries). Callers that run
// factorisations on several threads at once use 1, so that BLAS threads do not oversubscribe the
// cores. The count is process-wide: overlapping scopes should ask for the same value.
class ScopedBlasThreads {
 public:
  explicit ScopedBlasThreads(int threads);
  ~ScopedBlasThreads();
  ScopedBlasThreads(const ScopedBlasThreads&) = delete;
  ScopedBlasThreads& operator=(const ScopedBlasThreads&) = delete;

 private:
  int previous_ = 0;  // 0: nothing to restore
};

}  // namespace covplan

#endif  // COVPLAN_LINALG_SPARSE_CHOLESKY_H_
