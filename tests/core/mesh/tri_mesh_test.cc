#include "covplan/mesh/tri_mesh.h"

#include <gtest/gtest.h>

#include "covplan/mesh/mesher.h"
#include "testing/regions.h"

namespace covplan {
namespace {

TriMesh Ring() { return testing::StructuredAnnulus(2.0, 1.0, 2, 8); }

std::string ErrorOf(TriMesh mesh) {
  absl::StatusOr<AnnulusTopology> topo = AnalyzeAnnulus(mesh);
  EXPECT_FALSE(topo.ok());
  EXPECT_EQ(topo.status().code(), absl::StatusCode::kInvalidArgument);
  return std::string(topo.status().message());
}

TriMesh WithFace(TriMesh mesh, const Eigen::RowVector3i& face) {
  mesh.F.conservativeResize(mesh.F.rows() + 1, 3);
  mesh.F.row(mesh.F.rows() - 1) = face;
  return mesh;
}

TEST(AnalyzeAnnulus, FindsTwoLoopsAndLabels) {
  TriMesh mesh = Ring();
  absl::StatusOr<AnnulusTopology> topo = AnalyzeAnnulus(mesh);
  ASSERT_TRUE(topo.ok()) << topo.status();
  EXPECT_EQ(topo->inner_loop.size(), 8u);
  EXPECT_EQ(topo->outer_loop.size(), 8u);
  for (int v : topo->inner_loop) EXPECT_NEAR(mesh.V.row(v).norm(), 1.0, 1e-12);
  for (int v : topo->outer_loop) EXPECT_NEAR(mesh.V.row(v).norm(), 2.0, 1e-12);
  EXPECT_EQ(std::count(topo->boundary_label.begin(), topo->boundary_label.end(), kInterior), 8);
}

TEST(AnalyzeAnnulus, ReorientsClockwiseAndMixedFaces) {
  TriMesh mesh = Ring();
  mesh.F.col(1).swap(mesh.F.col(2));      // all clockwise
  std::swap(mesh.F(3, 1), mesh.F(3, 2));  // and one counter-clockwise again
  ASSERT_TRUE(AnalyzeAnnulus(mesh).ok());
  for (int f = 0; f < mesh.F.rows(); ++f) EXPECT_GT(TwiceSignedArea(mesh, f), 0);
}

TEST(AnalyzeAnnulus, RejectsRepeatedVertexInFace) {
  TriMesh mesh = Ring();
  mesh.F(2, 1) = mesh.F(2, 0);
  EXPECT_NE(ErrorOf(mesh).find("face 2 is degenerate: a repeated vertex"), std::string::npos);
}

TEST(AnalyzeAnnulus, RejectsZeroAreaFace) {
  TriMesh mesh = Ring();
  mesh.V.row(mesh.F(5, 2)) = 0.5 * (mesh.V.row(mesh.F(5, 0)) + mesh.V.row(mesh.F(5, 1)));
  EXPECT_NE(ErrorOf(mesh).find("is degenerate: zero area"), std::string::npos);
}

TEST(AnalyzeAnnulus, RejectsDuplicateFace) {
  const TriMesh mesh = Ring();
  const std::string e = ErrorOf(WithFace(mesh, mesh.F.row(4).reverse()));
  EXPECT_NE(e.find("duplicates face 4"), std::string::npos) << e;
}

TEST(AnalyzeAnnulus, RejectsEdgeWithThreeFaces) {
  TriMesh mesh = Ring();
  mesh.V.conservativeResize(mesh.V.rows() + 1, 2);
  mesh.V.row(mesh.V.rows() - 1) << 5, 5;
  const std::string e = ErrorOf(WithFace(mesh, {mesh.F(0, 0), mesh.F(0, 1), static_cast<int>(mesh.V.rows()) - 1}));
  EXPECT_NE(e.find("shared by 3 faces: the mesh is not a manifold"), std::string::npos) << e;
}

TEST(AnalyzeAnnulus, RejectsWrongNumberOfBoundaryLoops) {
  TriMesh square;
  square.V.resize(4, 2);
  square.V << 0, 0, 1, 0, 1, 1, 0, 1;
  square.F.resize(2, 3);
  square.F << 0, 1, 2, 0, 2, 3;
  const std::string e = ErrorOf(square);
  EXPECT_NE(e.find("mesh has 1 boundary loop: an annulus has 2"), std::string::npos) << e;
}

TEST(AnalyzeAnnulus, RejectsDisconnectedMesh) {
  TriMesh a = Ring(), b = Ring();
  TriMesh both;
  both.V.resize(a.V.rows() * 2, 2);
  both.V << a.V, (b.V.rowwise() + Eigen::RowVector2d(10, 0));
  both.F.resize(a.F.rows() * 2, 3);
  both.F << a.F, (b.F.array() + static_cast<int>(a.V.rows())).matrix();
  EXPECT_NE(ErrorOf(both).find("mesh is not connected"), std::string::npos);
}

TEST(AnalyzeAnnulus, RejectsUnusedVertexAndBadIndex) {
  TriMesh mesh = Ring();
  mesh.V.conservativeResize(mesh.V.rows() + 1, 2);
  mesh.V.row(mesh.V.rows() - 1) << 9, 9;
  EXPECT_NE(ErrorOf(mesh).find("is not used by any face"), std::string::npos);
  TriMesh bad = Ring();
  bad.F(0, 0) = 999;
  EXPECT_NE(ErrorOf(bad).find("refers to vertex 999"), std::string::npos);
}

int TrianglesOnOneLoop(const TriMesh& mesh, const AnnulusTopology& topo) {
  int n = 0;
  for (int f = 0; f < mesh.F.rows(); ++f) {
    const int l = topo.boundary_label[mesh.F(f, 0)];
    n += l != kInterior && topo.boundary_label[mesh.F(f, 1)] == l && topo.boundary_label[mesh.F(f, 2)] == l;
  }
  return n;
}

TEST(SplitBoundaryTriangles, LeavesNoTriangleOnOneLoopAndKeepsArea) {
  // CGAL leaves ears at convex corners of the yard.
  absl::StatusOr<TriMesh> mesh = MeshRegion(testing::Yard(), {.target_vertices = 4000});
  ASSERT_TRUE(mesh.ok());
  absl::StatusOr<AnnulusTopology> topo = AnalyzeAnnulus(*mesh);
  ASSERT_TRUE(topo.ok()) << topo.status();
  const int before = TrianglesOnOneLoop(*mesh, *topo);
  ASSERT_GT(before, 0);
  const double area = RegionArea(testing::Yard());
  EXPECT_EQ(SplitBoundaryTriangles(*mesh, *topo), before);
  EXPECT_EQ(TrianglesOnOneLoop(*mesh, *topo), 0);
  double sum = 0;
  for (int f = 0; f < mesh->F.rows(); ++f) {
    EXPECT_GT(TwiceSignedArea(*mesh, f), 0);
    sum += 0.5 * TwiceSignedArea(*mesh, f);
  }
  EXPECT_NEAR(sum, area, 1e-9 * area);
  EXPECT_TRUE(AnalyzeAnnulus(*mesh).ok());
}

}  // namespace
}  // namespace covplan
