// Finds the triangle of a planar mesh that contains a point, with barycentric coordinates, using a
// uniform grid over the triangles' bounding boxes (about one triangle per cell). Points within
// `tolerance` of the mesh are snapped onto the nearest triangle.
//
//   PointLocator locator(V, F);
//   std::optional<Location> hit = locator.Locate(p, 1e-9);
#ifndef COVPLAN_MESH_POINT_LOCATOR_H_
#define COVPLAN_MESH_POINT_LOCATOR_H_

#include <optional>
#include <vector>

#include <Eigen/Core>

namespace covplan {

struct Location {
  int face = -1;
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();  // weights of F(face, 0..2), sum 1
  double distance = 0.0;                                  // from the point to the face; 0 when inside
};

class PointLocator {
 public:
  PointLocator() = default;
  // V  #V x 2 vertex positions; F  #F x 3 triangles (no folds: a point is in at most one).
  PointLocator(const Eigen::MatrixX2d& V, const Eigen::MatrixX3i& F);

  // The triangle containing p, or the nearest one when it is within `tolerance`, else nullopt.
  std::optional<Location> Locate(const Eigen::Vector2d& p, double tolerance) const;
  // Every triangle within `tolerance` of p, each with its nearest point's barycentric weights:
  // where the mesh's image has a seam (a slit's two sides), the point's candidates on each side.
  std::vector<Location> LocateAll(const Eigen::Vector2d& p, double tolerance) const;

 private:
  Eigen::MatrixX2d V_;
  Eigen::MatrixX3i F_;
  Eigen::Vector2d lo_ = Eigen::Vector2d::Zero();
  double cell_ = 1.0;
  int nx_ = 0, ny_ = 0;
  std::vector<int> cell_start_;  // CSR: faces of cell c are cell_faces_[cell_start_[c] ..)
  std::vector<int> cell_faces_;

  int CellIndex(int ix, int iy) const { return iy * nx_ + ix; }
  void Candidates(const Eigen::Vector2d& p, double radius, std::vector<int>& out) const;
};

// Barycentric coordinates of p in triangle (a, b, c).
Eigen::Vector3d Barycentric(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                            const Eigen::Vector2d& c);

}  // namespace covplan

#endif  // COVPLAN_MESH_POINT_LOCATOR_H_
