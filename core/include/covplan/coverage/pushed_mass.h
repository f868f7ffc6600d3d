// The real workload pushed forward into the annulus (PAPER-NOTES section 3). Each mass element of
// the density (MassElements: quadratics on an adaptive refinement of the mesh) keeps its real
// mass, spread over its image in Xi as the density is spread over it in the world: tau is affine
// on every mesh triangle, so the piece of an element below a ray of Xi is the element cut by one
// straight line, in the world as in Xi, and its mass is the quadratic's integral over that piece.
// A narrow part's elements go onto their mouth's arc by the sweep coordinate (NarrowPart), cut
// along its level lines. So the mass of any sector of Xi is the real workload of its preimage, to
// the elements' tolerance, however small an element's image is.
//
// What the coverage engine asks of it:
//   - Cumulative(theta), the mass at angles in [0, theta): continuous and non-decreasing, exact
//     per element; Sector(a, b); InverseCumulative(c), the angle where it reaches c;
//   - quadrature cells for integrals over sectors: per (angular bin, radial shell, narrow part) the
//     mass, its centres in Xi and in the world and its world covariance; Slice(k, lo, hi) gives
//     the same cells, exactly, for the part of bin k between two angles (a bin a bar cuts).
//
//   absl::StatusOr<PushedMass> mass = PushedMass::Build(map, elements, {});
//   double workload = mass->Sector(psi_i, psi_next);
#ifndef COVPLAN_COVERAGE_PUSHED_MASS_H_
#define COVPLAN_COVERAGE_PUSHED_MASS_H_

#include <utility>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "covplan/conformal/annulus_map.h"
#include "covplan/coverage/length_metric.h"
#include "covplan/density/mass_elements.h"

namespace covplan {

struct PushedMassOptions {
  int cdf_bins = 2048;     // angular bins of the cumulative table, split further where crowded
  int cell_bins = 1024;    // angular bins of the quadrature cells
  int radial_shells = 16;  // shells of the cells, equal steps of log |w| from r0 to 1
};

// A weighted point of a quadrature: a cell or a slice of one. What the annulus integrals read
// comes first and fills one cache line; the world's part follows.
struct MassNode {
  double mass = 0;                                       // real units
  Eigen::Vector2d annulus = Eigen::Vector2d::Zero();     // centre of mass in Xi
  double annulus_spread = 0;                             // E |w - annulus|^2 in Xi
  PolarPoint polar;                                      // `annulus` in polar form
  Eigen::Vector2d world = Eigen::Vector2d::Zero();       // centre of mass in the world, metres
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();  // of the world positions, m^2
  // Index in cells() of the whole cell this node is (or, for a slice, is part of); -1 if none.
  int cell = -1;
};

class PushedMass {
 public:
  // map       the region's annulus map (its narrow parts included)
  // elements  the density over map.WorldMesh()
  static absl::StatusOr<PushedMass> Build(const AnnulusMap& map, const MassElements& elements,
                                          const PushedMassOptions& options = {});

  PushedMass(PushedMass&&) noexcept;
  PushedMass& operator=(PushedMass&&) noexcept;
  ~PushedMass();

  double total() const;
  double inner_radius() const;
  // The elements' own error bound, relative to the total (MassElements::error_bound).
  double error_bound() const;

  // Mass at angles in [0, theta), theta in [0, 2 pi] (clamped).
  double Cumulative(double theta) const;
  // Mass of the sector swept counter-clockwise from angle a to angle b (any reals; a full turn
  // when b - a is a positive multiple of 2 pi, empty when a == b).
  double Sector(double a, double b) const;
  // The theta in [0, 2 pi] where Cumulative(theta) = c (c clamped into [0, total]), to the last
  // place of theta: of the two neighbouring doubles, the one whose cumulative is nearer c. Where
  // the cumulative is flat at c (no mass), the first angle of the flat stretch.
  double InverseCumulative(double c) const;
  // Cumulative(theta) for any real theta, counting whole turns: Sector(a, b) = Unwrapped(b) -
  // Unwrapped(a).
  double Unwrapped(double theta) const;
  // d Cumulative / d theta near theta (the bin's mean there), mass per radian.
  double AngularDensity(double theta) const;

  int cell_bins() const;
  double cell_bin_width() const;
  // The cells of bin k are cells()[bin_start()[k] .. bin_start()[k + 1]).
  const std::vector<MassNode>& cells() const;
  const std::vector<int>& bin_start() const;
  // Each bin's cells merged into one node (its shells and parts together): a coarse quadrature for
  // a first look.
  const std::vector<MassNode>& bin_summaries() const;
  // The same cells for the part of bin k at (unwrapped) angles in [lo, hi], k * width <= lo <= hi
  // <= (k + 1) * width; k may exceed the bin count by whole turns.
  std::vector<MassNode> Slice(long k, double lo, double hi) const;
  // Slice(k, k width, angle) and Slice(k, angle, (k + 1) width) in one pass.
  std::pair<std::vector<MassNode>, std::vector<MassNode>> Split(long k, double angle) const;

 private:
  struct State;
  explicit PushedMass(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_PUSHED_MASS_H_
