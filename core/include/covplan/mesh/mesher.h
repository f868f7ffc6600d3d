// Quality triangle meshes of a Region by CGAL's constrained Delaunay refinement (Ruppert/Shewchuk
// style, with a seed inside the obstacle so that it stays empty). Criteria: a minimum angle and an
// edge-length bound chosen from the target vertex count.
//
//   absl::StatusOr<TriMesh> mesh = MeshRegion(region, {.target_vertices = 20000});
#ifndef COVPLAN_MESH_MESHER_H_
#define COVPLAN_MESH_MESHER_H_

#include "absl/status/statusor.h"
#include "covplan/geometry/region.h"
#include "covplan/geometry/similarity.h"
#include "covplan/mesh/tri_mesh.h"

namespace covplan {

struct MeshOptions {
  int target_vertices = 20000;  // approximate; the result is within about 10 % for most regions
  // Minimum angle, degrees. 20.7 is the largest bound for which refinement provably terminates.
  double min_angle_degrees = 20.7;
};

// Fails with InvalidArgument when target_vertices is below 16 or above 20,000,000, or the angle is
// outside (0, 30], or when the region's geometry would need more than max(8 x target, 20000)
// vertices (a gap far narrower than the mesh's edges; the error names the narrowest gap and where
// it is): the cost of one mesh is bounded by its target whatever the geometry.
absl::StatusOr<TriMesh> MeshRegion(const Region& region, const MeshOptions& options);
// The same for a region expressed in `frame` (AnnulusMap meshes the site in its canonical frame):
// the errors give lengths and places in the metres the frame maps back to.
absl::StatusOr<TriMesh> MeshRegion(const Region& region, const MeshOptions& options, const Similarity& frame);

}  // namespace covplan

#endif  // COVPLAN_MESH_MESHER_H_
