// Planar triangle meshes of annulus topology, the discrete form of a region that the conformal
// map works on. AnalyzeAnnulus checks that a mesh is a manifold annulus and finds its two boundary
// loops; SplitBoundaryTriangles removes triangles whose three vertices lie on one boundary loop
// (ears at convex corners), which every map sending that loop to a line or circle would flatten.
//
//   absl::StatusOr<AnnulusTopology> topo = AnalyzeAnnulus(mesh);   // may reorient faces
//   SplitBoundaryTriangles(mesh, *topo);
#ifndef COVPLAN_MESH_TRI_MESH_H_
#define COVPLAN_MESH_TRI_MESH_H_

#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "covplan/geometry/region.h"

namespace covplan {

struct TriMesh {
  Eigen::MatrixX2d V;  // #V x 2 vertex positions, metres
  Eigen::MatrixX3i F;  // #F x 3 vertex indices, counter-clockwise once analysed
};

struct AnnulusTopology {
  // Boundary loops as vertex cycles, each traversed with the region on its left: the inner loop
  // (the obstacle) clockwise, the outer loop counter-clockwise.
  std::vector<int> inner_loop;
  std::vector<int> outer_loop;
  // The further obstacles' loops (clockwise) of a region with several: each maps to a circular
  // slit. In a fixed order (by each loop's lowest, then leftmost vertex).
  std::vector<std::vector<int>> slit_loops;
  // Per vertex: 0 interior, 1 on the inner loop, 2 on the outer loop, SlitLabel(k) on slit loop k.
  std::vector<int> boundary_label;
};

enum BoundaryLabel { kInterior = 0, kInner = 1, kOuter = 2, kFirstSlit = 3 };
inline int SlitLabel(int k) { return kFirstSlit + k; }
inline bool IsSlitLabel(int label) { return label >= kFirstSlit; }

// Checks that `mesh` is a connected, consistently oriented, edge- and vertex-manifold triangle mesh
// with two boundary loops, or more for a region with further obstacles (the largest clockwise loop
// is the inner one, the others slit loops), no degenerate (repeated index or zero area), duplicate or
// unused element, and no inverted triangle. Reorients all faces when they are all clockwise.
// Errors are InvalidArgument naming the face, vertex or loop count at fault.
// centre, when given, is the centre obstacle's ring: the clockwise loop nearest to it is the inner
// loop (a region's choice, which ties in area or rounding must not change).
absl::StatusOr<AnnulusTopology> AnalyzeAnnulus(TriMesh& mesh, const Ring* centre = nullptr);

// Splits each triangle whose three vertices lie on the same boundary loop: an ear (two boundary
// edges) by the midpoint of its interior edge, which also splits the neighbour across that edge;
// any other such triangle by its centroid. Updates `topology.boundary_label` for the new (interior)
// vertices. Returns the number of triangles split.
int SplitBoundaryTriangles(TriMesh& mesh, AnnulusTopology& topology);

// #F x 3: entry (f, k) is the face across edge k of face f (from corner k to corner k + 1), -1 on
// the boundary. InvalidArgument when an edge has more than two faces.
absl::StatusOr<Eigen::MatrixX3i> FaceNeighbors(const Eigen::MatrixX3i& F);

// Vertex -> incident faces in CSR form: the faces of vertex v are faces[start[v] .. start[v + 1]).
struct VertexFaces {
  std::vector<int> start, faces;
  // F  #F x 3 vertex indices into nv vertices
  VertexFaces(const Eigen::MatrixX3i& F, int nv);
};

// The corner (0, 1 or 2) of face f that holds vertex v, which the face must contain.
int CornerOf(const Eigen::MatrixX3i& F, int f, int v);

// Twice the signed area of face f (positive when counter-clockwise), square metres.
double TwiceSignedArea(const TriMesh& mesh, int f);

}  // namespace covplan

#endif  // COVPLAN_MESH_TRI_MESH_H_
