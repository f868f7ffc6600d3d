// Internal: what an AnnulusMap holds, shared by its builder and its serialisation.
#ifndef COVPLAN_CONFORMAL_MAP_STATE_H_
#define COVPLAN_CONFORMAL_MAP_STATE_H_

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "covplan/conformal/annulus_map.h"
#include "covplan/linalg/sparse_cholesky.h"
#include "covplan/mesh/point_locator.h"

namespace covplan {

struct AnnulusMap::State {
  Similarity frame;                                    // world -> canonical
  TriMesh mesh;                                        // canonical coordinates
  std::vector<int> boundary_label;                     // per vertex, BoundaryLabel
  Eigen::MatrixX2d annulus;                            // #V x 2 image of each vertex
  Eigen::VectorXd rect_x;                              // #V: x in [0, L*]
  Eigen::VectorXd rect_y;                              // #V: y in [0, 1] on the right side of the cut
  Eigen::Matrix<int8_t, Eigen::Dynamic, 3> cut_shift;  // #F x 3: -1 where a corner is left of the cut
  MapStats stats;
  // Faces [0, main_faces) form the conformal chart; face_part (#F) names the narrow part of each
  // other face (-1 in the chart); sweep (#V) is s on narrow parts' vertices, NaN elsewhere.
  int main_faces = 0;
  std::vector<int> face_part;
  Eigen::VectorXd sweep;
  std::vector<NarrowPart> parts;
  std::vector<Slit> slits;  // one per SlitLabel, by label

  // Rebuilt from the above after Build or Deserialize.
  double inner_radius = 0;
  double annulus_tolerance = 0;  // how far a point of Xi can lie from the image's chords
  PointLocator source_locator;
  PointLocator annulus_locator;

  // Held after Build: factorisation of the cotangent Laplacian on interior vertices.
  std::unique_ptr<SparseCholesky> harmonic;
  std::vector<int> interior_index;

  void BuildIndexes();
};

}  // namespace covplan

#endif  // COVPLAN_CONFORMAL_MAP_STATE_H_
