// The certified modulus bracket on the published polygonal cases of tests/data/reference (a copy
// of the project's shared/reference), and its
// convergence under refinement.
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "covplan/conformal/annulus_map.h"
#include "covplan/geometry/geojson.h"
#include "covplan/mesh/mesh_io.h"
#include "testing/regions.h"

namespace covplan {
namespace {

struct ReferenceCase {
  std::string name;
  Region region;
  double modulus;
};

std::vector<ReferenceCase> PolygonCases(const std::string& dir) {
  std::ifstream in(dir + "/moduli.json");
  const nlohmann::json doc = nlohmann::json::parse(in);
  std::vector<ReferenceCase> cases;
  for (const auto& c : doc["cases"]) {
    if (c["kind"] != "polygon") continue;
    absl::StatusOr<std::string> text = ReadFile(dir + "/" + c["file"].get<std::string>());
    absl::StatusOr<Region> region = ParseGeoJsonRegion(*text);
    if (!region.ok()) throw std::runtime_error(std::string(region.status().message()));
    cases.push_back({c["name"], *region, c["modulus"]});
  }
  return cases;
}

TEST(Modulus, BracketContainsThePublishedValues) {
  const std::string dir = testing::ReferenceDir();
  const std::vector<ReferenceCase> cases = PolygonCases(dir);
  ASSERT_GE(cases.size(), 2u);
  for (const ReferenceCase& c : cases) {
    SCOPED_TRACE(c.name);
    MapOptions options;
    options.mesh.target_vertices = 20000;
    absl::StatusOr<AnnulusMap> map = AnnulusMap::Build(c.region, options);
    ASSERT_TRUE(map.ok()) << map.status();
    const ModulusEstimate& m = map->stats().modulus;
    EXPECT_LE(m.lower, c.modulus);
    EXPECT_GE(m.upper, c.modulus);
    EXPECT_NEAR(m.value, c.modulus, 1.5e-4 * c.modulus);
    EXPECT_EQ(map->stats().distortion.flipped, 0);
  }
}

TEST(Modulus, BoundsConvergeAtTheReentrantCornerRate) {
  // With re-entrant corners (interior angle 3pi/2) the energies converge like h^(4/3): each
  // halving of h (4x the vertices) divides the error by 2^(4/3) = 2.52. Allow down to 2.0.
  const std::string dir = testing::ReferenceDir();
  const ReferenceCase c = PolygonCases(dir)[0];
  double last_lower = 0, last_upper = 0;
  for (int vertices : {2500, 10000, 40000}) {
    MapOptions options;
    options.mesh.target_vertices = vertices;
    absl::StatusOr<AnnulusMap> map = AnnulusMap::Build(c.region, options);
    ASSERT_TRUE(map.ok()) << map.status();
    const double lower = (c.modulus - map->stats().modulus.lower) / c.modulus;
    const double upper = (map->stats().modulus.upper - c.modulus) / c.modulus;
    ASSERT_GT(lower, 0);
    ASSERT_GT(upper, 0);
    if (last_lower > 0) {
      EXPECT_GT(last_lower / lower, 2.0) << vertices << " vertices";
      EXPECT_GT(last_upper / upper, 2.0) << vertices << " vertices";
    }
    // The geometric mean is far closer than either bound.
    EXPECT_LT(std::abs(map->modulus() - c.modulus) / c.modulus, 0.1 * std::min(lower, upper));
    last_lower = lower;
    last_upper = upper;
  }
}

}  // namespace
}  // namespace covplan
