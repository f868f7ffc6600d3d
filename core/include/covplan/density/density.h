// Workload densities over the real region, given in world coordinates: the "where is the work"
// input of every coverage plan. A DensityModel is the plain description (what the CLI reads from
// JSON and the API carries); a Density is a validated model ready to evaluate and integrate.
//
//   absl::StatusOr<DensityModel> model = ParseDensityJson(text);
//   absl::StatusOr<Density> density = Density::Create(*model);
//   absl::StatusOr<Eigen::VectorXd> mass = density->TriangleMasses(world_mesh);
#ifndef COVPLAN_DENSITY_DENSITY_H_
#define COVPLAN_DENSITY_DENSITY_H_

#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "covplan/mesh/tri_mesh.h"

namespace covplan {

// {"type": "uniform"}: density 1 everywhere.
struct UniformDensity {};

struct GaussianComponent {
  double weight = 1;                                         // >= 0, mass of this component
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();            // metres
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Identity();  // m^2, symmetric positive definite
};

// {"type": "gaussian_mixture", "components": [...], "floor": f}:
// rho(x) = floor + sum_k weight_k N(x; mean_k, covariance_k), N the normal density (1/m^2).
struct GaussianMixtureDensity {
  std::vector<GaussianComponent> components;
  double floor = 0;  // >= 0
};

// {"type": "raster", "bounds": [xmin, ymin, xmax, ymax], "width": W, "height": H, "values": [...]}:
// W x H samples at the grid nodes x_j = xmin + j (xmax - xmin) / (W - 1), y_i likewise, stored
// row-major with the first row at ymin; bilinear in between and 0 outside the bounds.
struct RasterDensity {
  Eigen::Vector4d bounds = Eigen::Vector4d::Zero();  // xmin, ymin, xmax, ymax, metres
  int width = 0, height = 0;                         // >= 2 each
  std::vector<double> values;                        // width * height, each >= 0 and finite
};

using DensityModel = std::variant<UniformDensity, GaussianMixtureDensity, RasterDensity>;

// Parses the JSON forms above. InvalidArgument naming the field ("density.components[1].weight")
// for syntax, structure and value errors (those Validate finds included).
absl::StatusOr<DensityModel> ParseDensityJson(std::string_view text);
std::string DensityToJson(const DensityModel& model);
const char* DensityTypeName(const DensityModel& model);

// Checks every value of a model: negative, NaN or infinite numbers, covariances that are not
// symmetric positive definite, raster shapes. Errors name the field.
absl::Status ValidateDensity(const DensityModel& model);

class Density {
 public:
  static absl::StatusOr<Density> Create(const DensityModel& model);

  const DensityModel& model() const { return model_; }
  // rho at a world point, work units per m^2.
  double Evaluate(const Eigen::Vector2d& p) const;

  // mesh  world mesh (V #V x 2 metres, F #F x 3) -> #F masses, the integral of rho over each
  // triangle with the 7-point Strang-Fix rule, exact for polynomials of degree 5 (so exact for
  // the uniform density; a raster's cell lines limit it to second order where they cross a
  // triangle). InvalidArgument when a raster's bounds miss the mesh or the total mass is zero.
  absl::StatusOr<Eigen::VectorXd> TriangleMasses(const TriMesh& mesh) const;

 private:
  explicit Density(DensityModel model);
  DensityModel model_;
  // Per Gaussian component: inverse covariance and normalisation weight / (2 pi sqrt(det)).
  std::vector<Eigen::Matrix2d> inverse_;
  std::vector<double> scale_;
};

}  // namespace covplan

#endif  // COVPLAN_DENSITY_DENSITY_H_
