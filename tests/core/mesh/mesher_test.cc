#include "covplan/mesh/mesher.h"

#include <gtest/gtest.h>

#include "testing/regions.h"

namespace covplan {
namespace {

double MinAngleDegrees(const TriMesh& mesh, int f) {
  double best = 180;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector2d p = mesh.V.row(mesh.F(f, k));
    const Eigen::Vector2d a = Eigen::Vector2d(mesh.V.row(mesh.F(f, (k + 1) % 3))) - p;
    const Eigen::Vector2d b = Eigen::Vector2d(mesh.V.row(mesh.F(f, (k + 2) % 3))) - p;
    best = std::min(best, std::acos(a.normalized().dot(b.normalized())) * 180 / M_PI);
  }
  return best;
}

TEST(MeshRegion, HitsTheTargetAndTheAngleBoundAndKeepsTheHoleEmpty) {
  const Region region = testing::Yard();
  for (int target : {2000, 8000}) {
    absl::StatusOr<TriMesh> mesh = MeshRegion(region, {.target_vertices = target});
    ASSERT_TRUE(mesh.ok()) << mesh.status();
    EXPECT_GT(mesh->V.rows(), 0.75 * target);
    EXPECT_LT(mesh->V.rows(), 1.3 * target);
    double area = 0;
    int below = 0;
    for (int f = 0; f < mesh->F.rows(); ++f) {
      area += 0.5 * TwiceSignedArea(*mesh, f);
      if (MinAngleDegrees(*mesh, f) < 20.0) ++below;
      const Eigen::Vector2d c =
          (mesh->V.row(mesh->F(f, 0)) + mesh->V.row(mesh->F(f, 1)) + mesh->V.row(mesh->F(f, 2))).transpose() / 3;
      EXPECT_FALSE(PointInRing(region.hole, c)) << "face " << f << " inside the obstacle";
    }
    EXPECT_NEAR(area, RegionArea(region), 1e-9 * RegionArea(region));
    // Only triangles at input corners sharper than the bound may fall below it.
    EXPECT_LT(below, 10) << "target " << target;
  }
}

TEST(MeshRegion, RejectsBadOptions) {
  const Region region = testing::SquareFrame(0.5);
  EXPECT_EQ(MeshRegion(region, {.target_vertices = 3}).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(MeshRegion(region, {.target_vertices = 100, .min_angle_degrees = 40}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace covplan

namespace covplan {
namespace {

// Issue 12: a hole 2e-6 m from the fence with target_vertices 100 meshed to 4.6 M vertices in
// 51 s. Now the refinement stops at its bound and names the gap.
TEST(MeshRegion, AGapFarNarrowerThanTheMeshIsRefusedNamingIt) {
  for (double gap : {2e-6, 1e-9}) {
    absl::StatusOr<Region> region =
        MakeRegion({{{0, 0}, {10, 0}, {10, 10}, {0, 10}}, {{2, gap}, {2, 5}, {8, 5}, {8, gap}}});
    ASSERT_TRUE(region.ok()) << region.status();
    absl::StatusOr<TriMesh> mesh = MeshRegion(*region, {.target_vertices = 100});
    ASSERT_FALSE(mesh.ok()) << gap << ": " << mesh->V.rows() << " vertices";
    EXPECT_EQ(mesh.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(mesh.status().message().find("needs more than 20000 vertices; its narrowest gap is"), std::string::npos)
        << mesh.status();
  }
  // A narrow but meshable gap still meshes near its target.
  absl::StatusOr<Region> region =
      MakeRegion({{{0, 0}, {10, 0}, {10, 10}, {0, 10}}, {{2, 0.2}, {2, 5}, {8, 5}, {8, 0.2}}});
  absl::StatusOr<TriMesh> mesh = MeshRegion(*region, {.target_vertices = 3000});
  ASSERT_TRUE(mesh.ok()) << mesh.status();
}

}  // namespace
}  // namespace covplan
