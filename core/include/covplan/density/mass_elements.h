// The density over a triangle mesh as quadratic polynomials on an adaptive refinement of its
// triangles: what lets a coverage plan integrate the real density over any piece of a triangle
// that a straight line cuts off (the world side of a bar), exactly for the polynomial and to the
// asked tolerance for the density. Each mesh triangle is split into four at its edge midpoints,
// recursively, largest error first, while its quadratic (the L2 projection of the density, by the
// 7-point rule) misses the 7-point masses of its four children by more than the tolerance; a
// narrow peak is refined where it is, a smooth density hardly at all.
//
//   absl::StatusOr<MassElements> elements = MassElements::Build(density, world_mesh, {});
//   PieceMoments m = elements->elements()[k].Integrate(polygon);   // polygon in the element's (l1, l2)
#ifndef COVPLAN_DENSITY_MASS_ELEMENTS_H_
#define COVPLAN_DENSITY_MASS_ELEMENTS_H_

#include <array>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "covplan/density/density.h"
#include "covplan/mesh/tri_mesh.h"

namespace covplan {

struct MassElementOptions {
  // Largest accepted error of an element: the integral of |quadratic - density| over its four
  // children (estimated), relative to the total mass.
  double tolerance = 1e-11;
  int max_depth = 14;          // splits of one mesh triangle; 4^-14 of its area
  int max_elements = 2000000;  // beyond it the largest errors stay (error_bound says how large)
};

// The mass of a piece of an element and its first and second moments, in the element's reference
// coordinates l = (l1, l2) (the point l0 c0 + l1 c1 + l2 c2 of the element's corners c).
struct PieceMoments {
  double mass = 0;                                       // density units x m^2
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();        // of l, mass-weighted
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();  // of l, mass-weighted
};

struct MassElement {
  int face = 0;  // the mesh triangle it lies in
  // Its corners in the face's reference coordinates (rows: corners 0, 1, 2; columns: l1, l2).
  Eigen::Matrix<double, 3, 2> corners;
  // The density's quadratic by its values at corners 0, 1, 2 and edge midpoints 01, 12, 20, and
  // the same as c0 + c1 l1 + c2 l2 + c3 l1^2 + c4 l1 l2 + c5 l2^2 (what Evaluate uses).
  std::array<double, 6> nodal{};
  std::array<double, 6> monomial{};
  double mass = 0;  // integral of the quadratic: the 7-point mass
  double area = 0;  // world area, m^2

  // The quadratic at reference coordinates (l1, l2), density units per m^2.
  double Evaluate(double l1, double l2) const {
    const std::array<double, 6>& c = monomial;
    return c[0] + l1 * (c[1] + c[3] * l1 + c[4] * l2) + l2 * (c[2] + c[5] * l2);
  }
  // Sets `monomial` from `nodal`.
  void SetMonomial();
  // Integral of the quadratic over a convex polygon (counter-clockwise, n >= 3 points) given in
  // the element's reference coordinates, with its moments.
  PieceMoments Integrate(const Eigen::Vector2d* polygon, int n) const;
  // The mass alone (a cheaper rule, exact for the quadratic).
  double IntegrateMass(const Eigen::Vector2d* polygon, int n) const;
};

class MassElements {
 public:
  // density  the workload density; world  mesh (V #V x 2 metres, F #F x 3 counter-clockwise).
  // InvalidArgument "density: ..." when the total mass over the mesh is zero or not finite, or a
  // raster's bounds miss the mesh.
  static absl::StatusOr<MassElements> Build(const Density& density, const TriMesh& world,
                                            const MassElementOptions& options = {});

  const std::vector<MassElement>& elements() const { return elements_; }
  double total() const { return total_; }
  // The summed error estimates of the elements kept, relative to the total mass: a bound on the
  // error of any region's integral built from whole and cut elements.
  double error_bound() const { return error_bound_; }
  // #F mass of each mesh triangle.
  Eigen::VectorXd FaceMasses(int faces) const;

 private:
  std::vector<MassElement> elements_;
  double total_ = 0;
  double error_bound_ = 0;
};

}  // namespace covplan

#endif  // COVPLAN_DENSITY_MASS_ELEMENTS_H_
