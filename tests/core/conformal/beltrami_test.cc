#include "covplan/conformal/beltrami.h"

#include <complex>

#include <gtest/gtest.h>

#include "testing/regions.h"

namespace covplan {
namespace {

// Applies w = a z + b conj(z) to every vertex.
Eigen::MatrixX2d Affine(const Eigen::MatrixX2d& V, std::complex<double> a, std::complex<double> b) {
  Eigen::MatrixX2d W(V.rows(), 2);
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    const std::complex<double> z(V(i, 0), V(i, 1));
    const std::complex<double> w = a * z + b * std::conj(z);
    W.row(i) << w.real(), w.imag();
  }
  return W;
}

TEST(Beltrami, RecoversTheCoefficientOfAnAffineMap) {
  const TriMesh mesh = testing::StructuredAnnulus(2.0, 1.0, 3, 12);
  const std::complex<double> a(1.5, 0.5), b(0.3, -0.2);
  const Eigen::VectorXcd mu = BeltramiCoefficients(mesh.V, Affine(mesh.V, a, b), mesh.F);
  for (Eigen::Index f = 0; f < mu.size(); ++f) EXPECT_LT(std::abs(mu[f] - b / a), 1e-12);
  const DistortionStats s = SummarizeDistortion(mesh.V, Affine(mesh.V, a, b), mesh.F);
  EXPECT_NEAR(s.mean, std::abs(b / a), 1e-12);
  EXPECT_EQ(s.flipped, 0);
}

TEST(Beltrami, SimilaritiesAreConformalAndReflectionsFlip) {
  const TriMesh mesh = testing::StructuredAnnulus(2.0, 1.0, 3, 12);
  const DistortionStats rot = SummarizeDistortion(mesh.V, Affine(mesh.V, {0.3, 2.0}, 0), mesh.F);
  EXPECT_LT(rot.max, 1e-12);
  const DistortionStats mirror = SummarizeDistortion(mesh.V, Affine(mesh.V, 0, 1.0), mesh.F);
  EXPECT_EQ(mirror.flipped, mesh.F.rows());
  EXPECT_TRUE(std::isinf(mirror.max));
}

}  // namespace
}  // namespace covplan
