// The real workload pushed forward into the annulus (PAPER-NOTES section 3): every mesh triangle
// carries its real mass, spread uniformly over its image in Xi, so the mass of any sector of Xi is
// the real workload of its preimage. PushedMass answers the two questions the dynamics ask:
//   - Cumulative(theta): the mass at annulus angles in [0, theta), exact per triangle (each
//     triangle clipped by the ray), so sector workloads are continuous in the bar angles;
//   - quadrature nodes for integrals over sectors: one node per (angular bin, radial shell) cell
//     with the cell's exact mass and its centres of mass in Xi and in the world, and one node per
//     triangle for the reported costs.
//
//   absl::StatusOr<PushedMass> mass = PushedMass::Build(annulus_mesh, world_V, masses, r0, {});
//   double workload = mass->Sector(psi_i, psi_next);
#ifndef COVPLAN_COVERAGE_PUSHED_MASS_H_
#define COVPLAN_COVERAGE_PUSHED_MASS_H_

#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "covplan/coverage/length_metric.h"
#include "covplan/geometry/region.h"
#include "covplan/mesh/tri_mesh.h"

namespace covplan {

struct PushedMassOptions {
  int cdf_bins = 2048;   // angular bins of the cumulative function (lookup only, no accuracy loss)
  int polar_bins = 512;  // angular bins of the quadrature; must divide cdf_bins
  int radial_shells = 8; // shells of the quadrature, equal steps of log |w| from r0 to 1
};

// Weighted points: mass (real units), position in Xi and in the world.
struct MassNodes {
  Eigen::VectorXd mass;      // #Q
  Eigen::MatrixX2d annulus;  // #Q x 2
  Eigen::MatrixX2d world;    // #Q x 2, metres
  std::vector<PolarPoint> polar;  // #Q, the annulus positions in polar form
};

class PushedMass {
 public:
  // annulus         the mesh in Xi: V = tau(world vertices) (#V x 2), F (#F x 3)
  // world_vertices  #V x 2 world positions of the same vertices, metres
  // mass            #F real masses of the triangles (> 0 in total)
  // r0              inner radius of Xi
  static absl::StatusOr<PushedMass> Build(const TriMesh& annulus, const Eigen::MatrixX2d& world_vertices,
                                          const Eigen::VectorXd& mass, double r0,
                                          const PushedMassOptions& options = {});

  double total() const { return total_; }
  double inner_radius() const { return r0_; }

  // Mass at angles in [0, theta), theta in [0, 2 pi] (clamped).
  double Cumulative(double theta) const;
  // Mass of the sector swept counter-clockwise from angle a to angle b (any reals; a full turn
  // when b - a is a positive multiple of 2 pi, empty when a == b).
  double Sector(double a, double b) const;

  int polar_bins() const { return polar_bins_; }
  double polar_bin_width() const { return 2 * M_PI / polar_bins_; }
  // Nodes of polar bin k are polar_nodes() rows bin_start()[k] .. bin_start()[k+1].
  const MassNodes& polar_nodes() const { return polar_; }
  const std::vector<int>& bin_start() const { return bin_start_; }
  // Exact mass of polar bin k and the cumulative mass at its lower edge.
  double bin_mass(int k) const { return bin_cumulative_[k + 1] - bin_cumulative_[k]; }
  double bin_cumulative(int k) const { return bin_cumulative_[k]; }

  // One node per triangle: image centroid, world centroid, mass.
  const MassNodes& triangle_nodes() const { return triangles_; }

 private:
  struct Span {
    double start = 0, width = 0;  // unwrapped angular extent [start, start + width], width < pi
    double wrap_base = 1;         // P(2 pi): the share below angle 2 pi of a span that wraps
  };
  struct Entry {
    int triangle;
    double at_edge;  // G_T at the bin's lower edge
  };
  double ShareBelow(int t, double x) const;  // P_T(x), x unwrapped
  double G(int t, double theta) const;       // share of T at angles in [0, theta)

  double r0_ = 0, total_ = 0;
  Eigen::MatrixX2d corners_;  // #F*3 x 2 annulus triangle corners
  Eigen::VectorXd mass_, area_;
  std::vector<Span> span_;
  int cdf_bins_ = 0;
  std::vector<int> entry_start_;
  std::vector<Entry> entries_;
  std::vector<double> cdf_;  // cdf_bins_ + 1 values at the bin edges
  int polar_bins_ = 0;
  std::vector<double> bin_cumulative_;  // polar_bins_ + 1
  std::vector<int> bin_start_;
  MassNodes polar_, triangles_;
};

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_PUSHED_MASS_H_
