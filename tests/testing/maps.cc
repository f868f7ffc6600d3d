#include "testing/maps.h"

#include <stdexcept>

#include "covplan/mesh/mesh_io.h"
#include "testing/regions.h"

namespace covplan::testing {

std::shared_ptr<const AnnulusMap> MustMap(const TriMesh& mesh) {
  absl::StatusOr<AnnulusMap> map = AnnulusMap::Build(mesh, {});
  if (!map.ok()) throw std::runtime_error(std::string(map.status().message()));
  return std::make_shared<const AnnulusMap>(std::move(*map));
}

std::shared_ptr<const AnnulusMap> MustMap(const Region& region, int vertices) {
  MapOptions options;
  options.mesh.target_vertices = vertices;
  absl::StatusOr<AnnulusMap> map = AnnulusMap::Build(region, options);
  if (!map.ok()) throw std::runtime_error(std::string(map.status().message()));
  return std::make_shared<const AnnulusMap>(std::move(*map));
}

Density MustDensity(const std::string& json) {
  absl::StatusOr<DensityModel> model = ParseDensityJson(json);
  if (!model.ok()) throw std::runtime_error(std::string(model.status().message()));
  absl::StatusOr<Density> density = Density::Create(*model);
  if (!density.ok()) throw std::runtime_error(std::string(density.status().message()));
  return *density;
}

std::shared_ptr<const AnnulusMap> ConcentricMap() {
  static const std::shared_ptr<const AnnulusMap> map = MustMap(StructuredAnnulus(1.0, 0.5, 12, 840));
  return map;
}

std::shared_ptr<const AnnulusMap> YardMap() {
  static const std::shared_ptr<const AnnulusMap> map = MustMap(Yard(), 3000);
  return map;
}

std::string YardMixtureJson() {
  return R"({"type": "gaussian_mixture", "floor": 0.1, "components": [
      {"weight": 4000, "mean": [20, 55], "covariance": [[90, 20], [20, 60]]},
      {"weight": 2500, "mean": [100, 15], "covariance": [[50, 0], [0, 120]]}]})";
}

std::string CaseStudyDensityJson() {
  absl::StatusOr<std::string> text = ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/case_study_density.json");
  if (!text.ok()) throw std::runtime_error("examples/case_study_density.json missing");
  return *text;
}

std::shared_ptr<const AnnulusMap> CaseStudyMap() {
  static const std::shared_ptr<const AnnulusMap> map = MustMap(CaseStudy(), 20000);
  return map;
}

std::shared_ptr<const CoverageModel> MustModel(std::shared_ptr<const AnnulusMap> map, const Region& region,
                                               const std::string& density_json) {
  absl::StatusOr<CoverageModel> model = CoverageModel::Create(std::move(map), region, MustDensity(density_json));
  if (!model.ok()) throw std::runtime_error(std::string(model.status().message()));
  return std::make_shared<const CoverageModel>(std::move(*model));
}

const CoverageModel& YardMixtureModel() {
  static const std::shared_ptr<const CoverageModel> model = MustModel(YardMap(), Yard(), YardMixtureJson());
  return *model;
}

}  // namespace covplan::testing
