// Reading and writing planar triangle meshes: OFF (with '#' comments) and Wavefront OBJ ('v' and
// 'f' records; texture and normal indices are ignored). The z coordinate must be 0. Writers use 17
// significant digits so that a written mesh reads back to the same doubles.
//
//   absl::StatusOr<TriMesh> mesh = ReadMeshFile("site.off");
#ifndef COVPLAN_MESH_MESH_IO_H_
#define COVPLAN_MESH_MESH_IO_H_

#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "covplan/mesh/tri_mesh.h"

namespace covplan {

absl::StatusOr<TriMesh> ParseOff(std::string_view text);
absl::StatusOr<TriMesh> ParseObj(std::string_view text);

// Chooses the format by extension (.off or .obj, any case).
absl::StatusOr<TriMesh> ReadMeshFile(const std::string& path);

// `comment` lines (may be empty) are written as '#' lines after the OFF header.
std::string FormatOff(const TriMesh& mesh, const std::string& comment = "");
absl::Status WriteFile(const std::string& path, std::string_view contents);
absl::StatusOr<std::string> ReadFile(const std::string& path);

}  // namespace covplan

#endif  // COVPLAN_MESH_MESH_IO_H_
