// Maps and densities for the coverage tests: built once per process and shared, since a map of a
// few thousand vertices takes tens of milliseconds and many tests use the same one.
#ifndef COVPLAN_TESTS_TESTING_MAPS_H_
#define COVPLAN_TESTS_TESTING_MAPS_H_

#include <memory>
#include <string>

#include "covplan/conformal/annulus_map.h"
#include "covplan/coverage/coverage_model.h"
#include "covplan/density/density.h"
#include "covplan/geometry/region.h"
#include "covplan/mesh/tri_mesh.h"

namespace covplan::testing {

std::shared_ptr<const AnnulusMap> MustMap(const TriMesh& mesh);
std::shared_ptr<const AnnulusMap> MustMap(const Region& region, int vertices);
Density MustDensity(const std::string& json);

// The concentric annulus 0.5 <= |x| <= 1 as a structured mesh with 840 sectors (divisible by
// 1..8) and 12 rings: its map is rotation-equivariant, so a uniform density is uniform in angle.
std::shared_ptr<const AnnulusMap> ConcentricMap();
// The yard at 3000 vertices.
std::shared_ptr<const AnnulusMap> YardMap();
// A two-bump Gaussian mixture over the yard, with a floor.
std::string YardMixtureJson();
// examples/case_study_density.json.
std::string CaseStudyDensityJson();
// The case study mapped at 20,000 vertices (as the README's tables).
std::shared_ptr<const AnnulusMap> CaseStudyMap();

std::shared_ptr<const CoverageModel> MustModel(std::shared_ptr<const AnnulusMap> map, const Region& region,
                                               const std::string& density_json);
// The yard's map with YardMixtureJson(), built once.
const CoverageModel& YardMixtureModel();

}  // namespace covplan::testing

#endif  // COVPLAN_TESTS_TESTING_MAPS_H_
