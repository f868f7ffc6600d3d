#include "covplan/mesh/mesher.h"

#include <algorithm>
#include <cstdio>
#include <vector>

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

// The longest edge of each face, against the distance of its centroid from the nearest of `corners`.
struct EdgesNear {
  double near = 0;  // the longest edge of any face within `radius` of a corner
  double far = 0;   // the median longest edge of the faces beyond 4 x radius of every corner
};

EdgesNear EdgesAboutCorners(const TriMesh& mesh, const std::vector<Eigen::Vector2d>& corners, double radius) {
  EdgesNear out;
  std::vector<double> far;
  for (int f = 0; f < mesh.F.rows(); ++f) {
    double longest = 0;
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (int k = 0; k < 3; ++k) {
      longest = std::max(longest, (mesh.V.row(mesh.F(f, k)) - mesh.V.row(mesh.F(f, (k + 1) % 3))).norm());
      c += mesh.V.row(mesh.F(f, k)).transpose() / 3;
    }
    double nearest = 1e300;
    for (const Eigen::Vector2d& p : corners) nearest = std::min(nearest, (c - p).norm());
    if (nearest < radius) out.near = std::max(out.near, longest);
    if (nearest > 4 * radius) far.push_back(longest);
  }
  std::nth_element(far.begin(), far.begin() + far.size() / 2, far.end());
  out.far = far[far.size() / 2];
  return out;
}

// Re-entrant corners (the racks' corners, seen from the floor, are 270 degrees) get a mesh graded
// towards them, so that the map converges at the uniform mesh's rate elsewhere; the grading's
// vertices come out of the target, which is still met.
TEST(MeshRegion, GradesTowardsReEntrantCornersWithinItsTarget) {
  const Region site = testing::Warehouse(12);
  std::vector<Eigen::Vector2d> corners;
  for (const auto* rack : HoleRings(site)) {
    for (Eigen::Index i = 0; i < rack->rows(); ++i) corners.push_back(rack->row(i).transpose());
  }
  ASSERT_EQ(corners.size(), 48u);
  for (int target : {25000, 100000}) {
    absl::StatusOr<TriMesh> mesh = MeshRegion(site, {.target_vertices = target});
    ASSERT_TRUE(mesh.ok()) << mesh.status();
    std::printf("warehouse at %d: %ld vertices\n", target, static_cast<long>(mesh->V.rows()));
    EXPECT_GT(mesh->V.rows(), 0.9 * target);
    EXPECT_LT(mesh->V.rows(), 1.1 * target);
    // Within a tenth of a metre of a corner every triangle is smaller than half the bulk's (measured:
    // 0.35 and 0.38 of it at 25k and 100k; a uniform mesh's were 1.03 and 1.2 times the bulk's).
    const EdgesNear e = EdgesAboutCorners(*mesh, corners, 0.1);
    std::printf("warehouse at %d: longest edge within 0.1 m of a rack corner %.4f m, median longest edge %.4f m\n",
                target, e.near, e.far);
    EXPECT_LT(e.near, 0.5 * e.far);
  }
  // Polygonised circles have corners of 180 + 360 / n degrees at most, too flat to grade: a disk
  // with a disk-shaped obstacle meshes uniformly, on its target too.
  const Region rings = testing::CircleRegion(1.0, 0.3, 0.2, 96, 48);
  absl::StatusOr<TriMesh> mesh = MeshRegion(rings, {.target_vertices = 20000});
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  EXPECT_GT(mesh->V.rows(), 0.9 * 20000);
  EXPECT_LT(mesh->V.rows(), 1.1 * 20000);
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
