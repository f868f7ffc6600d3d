// Internal to covplan::conformal: finding the narrow parts of a mapped mesh (see NarrowPart in
// annulus_map.h) and their sweep coordinate. Everything here works in the mesh's own (canonical)
// coordinates; `frame` only turns places into world coordinates for messages.
//
//   absl::StatusOr<std::vector<NarrowCut>> cuts = FindNarrowParts(mesh, topo, image, kNarrowScale, frame);
//   absl::StatusOr<Eigen::VectorXd> s = SolveSweep(mesh, cut.faces, boundary_values);
#ifndef COVPLAN_CONFORMAL_NARROW_PARTS_H_
#define COVPLAN_CONFORMAL_NARROW_PARTS_H_

#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "covplan/geometry/similarity.h"
#include "covplan/mesh/tri_mesh.h"

namespace covplan {

// One narrow part as found on a mesh: its faces, bounded by the mouth (a path of mesh edges
// through the interior) and the chain (the ring vertices around the part); both run from the same
// first vertex a to the same last vertex b.
struct NarrowCut {
  int ring = kOuter;
  std::vector<int> faces;
  std::vector<int> mouth;
  std::vector<int> chain;
};

// #F scale factors of the map from mesh.V to `image`: sqrt(image area / area) times the outer
// loop's length over 2 pi (about 1 across a round region); 0 where the image is folded or flat.
Eigen::VectorXd ScaleFactors(const TriMesh& mesh, const AnnulusTopology& topology, const Eigen::MatrixX2d& image);

// Each connected set of faces whose scale factor is below `threshold`, grown to the bay that holds
// it: the faces beyond the shortest interior path between the ring vertices just outside its run
// along the ring (the fence or the centre obstacle). InvalidArgument naming the place (world
// coordinates) when a crowded set cannot be cut off so: it touches two rings or none, it lies on a
// further obstacle (whose slit has two sides), its cut does not separate it, or two parts overlap.
// A set on a further obstacle of folded faces only (a slit tip's fold) is not crowding: skipped.
absl::StatusOr<std::vector<NarrowCut>> FindNarrowParts(const TriMesh& mesh, const AnnulusTopology& topology,
                                                       const Eigen::MatrixX2d& image, double threshold,
                                                       const Similarity& frame);

// The harmonic function on `faces` (a disk) with the values `boundary` gives (#V; NaN where not
// given: the unknowns, which must all be vertices of `faces`). Returns `boundary` with the
// unknowns filled in.
absl::StatusOr<Eigen::VectorXd> SolveSweep(const TriMesh& mesh, const std::vector<int>& faces,
                                           const Eigen::VectorXd& boundary);

}  // namespace covplan

#endif  // COVPLAN_CONFORMAL_NARROW_PARTS_H_
