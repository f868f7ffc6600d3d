#include "covplan/mesh/mesh_io.h"

#include <gtest/gtest.h>

#include "testing/regions.h"

namespace covplan {
namespace {

std::string ErrorOf(const absl::StatusOr<TriMesh>& mesh) {
  EXPECT_FALSE(mesh.ok());
  return std::string(mesh.status().message());
}

TEST(Off, RoundTripsExactly) {
  const TriMesh mesh = testing::StructuredAnnulus(3.0, 1.0, 3, 11);
  absl::StatusOr<TriMesh> back = ParseOff(FormatOff(mesh, "a comment\nover two lines"));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->V, mesh.V);
  EXPECT_EQ(back->F, mesh.F);
}

TEST(Off, RejectsBadInput) {
  EXPECT_NE(ErrorOf(ParseOff("PLY\n")).find("must start with 'OFF'"), std::string::npos);
  EXPECT_NE(ErrorOf(ParseOff("OFF\n3 1 0\n0 0 0\n1 0 0\n")).find("ends early"), std::string::npos);
  EXPECT_NE(ErrorOf(ParseOff("OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n")).find("only triangles"),
            std::string::npos);
  EXPECT_NE(ErrorOf(ParseOff("OFF\n3 1 0\n0 0 1\n1 0 0\n1 1 0\n3 0 1 2\n")).find("line 3: z is not 0"),
            std::string::npos);
  EXPECT_NE(ErrorOf(ParseOff("OFF\n3 1 0\n0 0 0\n1 0 0\n1 1 0\n3 0 1 7\n")).find("face index 7 is outside"),
            std::string::npos);
}

TEST(Obj, ParsesSlashesAndNegativeIndices) {
  absl::StatusOr<TriMesh> mesh = ParseObj("# c\nv 0 0 0\nv 1 0\nv 1 1 0\nvt 0 0\nf 1/1 2//3 -1\n");
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  EXPECT_EQ(mesh->V.rows(), 3);
  EXPECT_EQ(mesh->F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_NE(ErrorOf(ParseObj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")).find("only triangles"),
            std::string::npos);
  EXPECT_NE(ErrorOf(ParseObj("v 0 0 0\nf 1 2 3\n")).find("refers to no vertex"), std::string::npos);
}

}  // namespace
}  // namespace covplan
