#include "region_input.h"

#include <algorithm>
#include <iostream>
#include <iterator>

#include "absl/strings/str_cat.h"
#include "covplan/api/region_record.h"
#include "covplan/geometry/geojson.h"
#include "covplan/mesh/mesh_io.h"

namespace covplan {
namespace {

std::string LowerExtension(const std::string& path) {
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || path.find('/', dot) != std::string::npos) return "";
  std::string ext = path.substr(dot);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

absl::Status WithPath(const std::string& path, const absl::Status& status) {
  return absl::Status(status.code(), absl::StrCat(path, ": ", status.message()));
}

}  // namespace

absl::StatusOr<RegionInput> ReadRegionInput(const std::string& path) {
  RegionInput input;
  input.path = path;
  const std::string ext = LowerExtension(path);
  if (ext == ".off" || ext == ".obj") {
    absl::StatusOr<TriMesh> mesh = ReadMeshFile(path);
    if (!mesh.ok())
      return mesh.status().code() == absl::StatusCode::kInvalidArgument ? WithPath(path, mesh.status()) : mesh.status();
    input.is_mesh = true;
    input.mesh = *std::move(mesh);
    return input;
  }
  absl::StatusOr<std::string> text;
  if (path == "-") {
    text = std::string(std::istreambuf_iterator<char>(std::cin), std::istreambuf_iterator<char>());
  } else {
    text = ReadFile(path);
  }
  if (!text.ok()) return text.status();
  // The server's reading: the CRS decided the same way (longitude/latitude placed in the local
  // metric frame) and the same canonical rings, so a file meshes and plans here as it does there.
  v1::CreateRegionRequest request;
  request.set_geojson(*text);
  absl::StatusOr<RegionRecord> record = RegionFromRequest(request);
  if (!record.ok()) {
    std::string message(record.status().message());
    if (message.rfind("geojson: ", 0) == 0) message.erase(0, 9);
    return WithPath(path == "-" ? "<stdin>" : path, absl::Status(record.status().code(), message));
  }
  input.region = std::move(record->region);
  input.frame = std::move(record->frame);
  return input;
}

absl::StatusOr<AnnulusMap> MapRegionInput(const RegionInput& input, const MapOptions& options) {
  absl::StatusOr<AnnulusMap> map =
      input.is_mesh ? AnnulusMap::Build(input.mesh, options) : AnnulusMap::Build(input.region, options);
  if (!map.ok() && map.status().code() == absl::StatusCode::kInvalidArgument) {
    return WithPath(input.path, map.status());
  }
  return map;
}

}  // namespace covplan
