// Distortion of piecewise-linear planar maps: the Beltrami coefficient mu = f_zbar / f_z of each
// triangle's affine map (|mu| = 0 conformal, |mu| < 1 orientation preserving) and summary
// statistics.
//
//   Eigen::VectorXcd mu = BeltramiCoefficients(V, W, F);
//   DistortionStats s = SummarizeDistortion(V, W, F);
#ifndef COVPLAN_CONFORMAL_BELTRAMI_H_
#define COVPLAN_CONFORMAL_BELTRAMI_H_

#include <Eigen/Core>

namespace covplan {

struct DistortionStats {
  double mean = 0;  // mean |mu| over triangles
  double p95 = 0;   // 95th percentile of |mu|
  double max = 0;   // largest |mu|
  int flipped = 0;  // triangles whose image has a non-positive Jacobian
};

// V  #V x 2 source positions; W  #V x 2 image positions; F  #F x 3 counter-clockwise faces.
// Returns #F coefficients; a flipped or collapsed triangle gets |mu| >= 1 (infinity when f_z = 0).
Eigen::VectorXcd BeltramiCoefficients(const Eigen::MatrixX2d& V, const Eigen::MatrixX2d& W, const Eigen::MatrixX3i& F);

DistortionStats SummarizeDistortion(const Eigen::MatrixX2d& V, const Eigen::MatrixX2d& W, const Eigen::MatrixX3i& F);

}  // namespace covplan

#endif  // COVPLAN_CONFORMAL_BELTRAMI_H_
