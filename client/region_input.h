// Reads what a user names as a region on the command line: a GeoJSON file (or "-" for standard
// input) or a mesh file (.off, .obj), and builds its annulus map.
//
//   absl::StatusOr<AnnulusMap> map = MapRegionInput("yard.geojson", options);
#ifndef COVPLAN_CLIENT_REGION_INPUT_H_
#define COVPLAN_CLIENT_REGION_INPUT_H_

#include <string>

#include "absl/status/statusor.h"
#include "covplan/conformal/annulus_map.h"
#include "covplan/crs/site_frame.h"

namespace covplan {

// A region given as GeoJSON, or a mesh given as it is.
struct RegionInput {
  std::string path;
  bool is_mesh = false;
  Region region;    // when !is_mesh: local metres, canonical rings (as the server stores it)
  FrameSpec frame;  // when !is_mesh: the file's CRS and the local frame
  TriMesh mesh;     // when is_mesh
};

// InvalidArgument (with the path in the message) for unreadable or invalid input; NotFound when
// the file does not exist.
absl::StatusOr<RegionInput> ReadRegionInput(const std::string& path);

absl::StatusOr<AnnulusMap> MapRegionInput(const RegionInput& input, const MapOptions& options);

}  // namespace covplan

#endif  // COVPLAN_CLIENT_REGION_INPUT_H_
