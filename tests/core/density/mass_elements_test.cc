#include "covplan/density/mass_elements.h"

#include <cmath>

#include <gtest/gtest.h>

#include "covplan/mesh/mesher.h"
#include "testing/maps.h"
#include "testing/regions.h"

namespace covplan {
namespace {

TriMesh SquareMesh(int vertices) {
  const Region square = testing::SquareFrame(0.5);
  return *MeshRegion(square, {.target_vertices = vertices});
}

TEST(MassElements, AQuadraticDensityIsExactOverAnyCutPiece) {
  // A raster that is bilinear in one cell is not quadratic; a uniform density is: every piece of
  // every element integrates to its area exactly.
  const TriMesh mesh = SquareMesh(400);
  const MassElements elements = *MassElements::Build(testing::MustDensity(R"({"type": "uniform"})"), mesh);
  EXPECT_EQ(static_cast<Eigen::Index>(elements.elements().size()), mesh.F.rows());
  EXPECT_NEAR(elements.total(), 4 - 1, 1e-12);
  EXPECT_EQ(elements.error_bound(), 0);
  const MassElement& e = elements.elements()[7];
  const Eigen::Vector2d piece[4] = {{0, 0}, {0.6, 0}, {0.3, 0.5}, {0, 0.4}};
  const double ref_area = 0.5 * std::abs((piece[1] - piece[0]).x() * (piece[2] - piece[0]).y() -
                                         (piece[1] - piece[0]).y() * (piece[2] - piece[0]).x()) +
                          0.5 * std::abs((piece[2] - piece[0]).x() * (piece[3] - piece[0]).y() -
                                         (piece[2] - piece[0]).y() * (piece[3] - piece[0]).x());
  EXPECT_NEAR(e.IntegrateMass(piece, 4), 2 * ref_area * e.area, 1e-15);
  const PieceMoments m = e.Integrate(piece, 4);
  EXPECT_NEAR(m.mass, 2 * ref_area * e.area, 1e-15);
}

TEST(MassElements, ANarrowPeakIsRefinedWhereItIs) {
  // A Gaussian of 2 cm standard deviation (12 of them from any edge) on triangles of about 20 cm:
  // the 7-point rule alone misses its mass; the refinement recovers it to the tolerance, and only
  // near the peak.
  const TriMesh mesh = SquareMesh(800);
  const Density peak = testing::MustDensity(
      R"({"type": "gaussian_mixture", "components": [{"weight": 1, "mean": [0.75, 0.1], "covariance": [[0.0004, 0], [0, 0.0004]]}]})");
  const double plain = peak.TriangleMasses(mesh)->sum();
  MassElementOptions options;
  options.tolerance = 1e-12;
  const MassElements elements = *MassElements::Build(peak, mesh, options);
  EXPECT_GT(std::abs(plain - 1), 1e-6);
  EXPECT_NEAR(elements.total(), 1, 1e-9);
  EXPECT_LT(elements.error_bound(), 1e-6);
  EXPECT_GT(static_cast<Eigen::Index>(elements.elements().size()), mesh.F.rows());
  // Far from the peak nothing was split.
  int far_split = 0;
  for (const MassElement& e : elements.elements()) {
    const Eigen::Vector2d a = mesh.V.row(mesh.F(e.face, 0));
    if ((a - Eigen::Vector2d(0.75, 0.1)).norm() > 0.8 && (e.corners.row(1) - e.corners.row(0)).norm() < 0.99)
      ++far_split;
  }
  EXPECT_EQ(far_split, 0);
  const Eigen::VectorXd faces = elements.FaceMasses(static_cast<int>(mesh.F.rows()));
  EXPECT_NEAR(faces.sum(), elements.total(), 1e-14);
}

TEST(MassElements, RefusesAnInfiniteOrZeroMass) {
  const TriMesh mesh = SquareMesh(200);
  absl::StatusOr<MassElements> huge = MassElements::Build(
      testing::MustDensity(
          R"({"type": "gaussian_mixture", "floor": 1e308, "components": [{"weight": 1, "mean": [0, 0], "covariance": [[1, 0], [0, 1]]}]})"),
      mesh);
  ASSERT_FALSE(huge.ok());
  EXPECT_EQ(huge.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(huge.status().message().rfind("density: ", 0), 0u) << huge.status();
}

}  // namespace
}  // namespace covplan
