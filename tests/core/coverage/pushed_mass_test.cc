#include "covplan/coverage/pushed_mass.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "covplan/coverage/coverage_model.h"
#include "covplan/coverage/length_metric.h"
#include "testing/maps.h"
#include "testing/regions.h"
#include "testing/world_integration.h"

namespace covplan {
namespace {

double Angle(const Eigen::Vector2d& v) {
  const double a = std::atan2(v.y(), v.x());
  return a < 0 ? a + 2 * M_PI : a;
}

TEST(PushedMass, ConservesTheTotalMass) {
  const CoverageModel& model = testing::YardMixtureModel();
  const PushedMass& mass = model.mass();
  const Density density = testing::MustDensity(testing::YardMixtureJson());
  const MassElements elements = *MassElements::Build(density, model.map().WorldMesh());
  const double total = elements.total();
  EXPECT_NEAR(mass.total(), total, 1e-12 * total);
  EXPECT_NEAR(mass.Cumulative(2 * M_PI), total, 1e-12 * total);
  double cells = 0;
  for (const MassNode& n : mass.cells()) cells += n.mass;
  EXPECT_NEAR(cells, total, 1e-12 * total);
  // Any partition into sectors, wrapping through angle 0 or not, adds up to the total.
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-10, 10);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<double> bars(7);
    for (double& b : bars) b = u(rng);
    const double base = *std::min_element(bars.begin(), bars.end());
    for (double& b : bars) b = base + std::fmod(b - base, 2 * M_PI);
    std::sort(bars.begin(), bars.end());
    double sum = 0;
    for (size_t i = 0; i < bars.size(); ++i) {
      sum += mass.Sector(bars[i], i + 1 < bars.size() ? bars[i + 1] : bars[0] + 2 * M_PI);
    }
    EXPECT_NEAR(sum, total, 1e-12 * total);
  }
}

TEST(PushedMass, CumulativeIsMonotoneAndItsInverseExact) {
  const PushedMass& mass = testing::YardMixtureModel().mass();
  double previous = 0;
  for (int i = 1; i <= 20000; ++i) {
    const double c = mass.Cumulative(2 * M_PI * i / 20000);
    EXPECT_GE(c, previous - 1e-14 * mass.total());
    previous = c;
  }
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 500; ++i) {
    const double c = u(rng) * mass.total();
    const double theta = mass.InverseCumulative(c);
    // The least angle reaching c: C there is c to the angle's last place.
    EXPECT_NEAR(mass.Cumulative(theta), c, 4e-15 * mass.total());
    EXPECT_LT(mass.Cumulative(std::nextafter(std::nextafter(theta, 0.0), 0.0)), c + 1e-15 * mass.total());
  }
}

TEST(PushedMass, SlicesOfABinCarryExactlyItsMassOnEitherSide) {
  const PushedMass& mass = testing::YardMixtureModel().mass();
  const double width = mass.cell_bin_width(), total = mass.total();
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(0, 1);
  for (int k = 0; k < mass.cell_bins(); k += 37) {
    const double theta = (k + u(rng)) * width;
    const auto [below, above] = mass.Split(k, theta);
    double mb = 0, ma = 0;
    for (const MassNode& n : below) mb += n.mass;
    for (const MassNode& n : above) ma += n.mass;
    EXPECT_NEAR(mb, mass.Cumulative(theta) - mass.Cumulative(k * width), 1e-13 * total) << k;
    EXPECT_NEAR(ma, mass.Cumulative(std::min((k + 1) * width, 2 * M_PI)) - mass.Cumulative(theta), 1e-13 * total) << k;
    // The same slices one turn on.
    const std::vector<MassNode> turned = mass.Slice(k + mass.cell_bins(), theta + 2 * M_PI, (k + 1) * width + 2 * M_PI);
    double mt = 0;
    for (const MassNode& n : turned) mt += n.mass;
    EXPECT_NEAR(mt, ma, 1e-13 * total);
  }
}

// Split integrates one side and takes the other as the whole cells without it; that holds only
// if every cell of a cut bin is the same population of pieces as its whole cell. Each side must
// equal the slice integrated directly, cell by cell, moments included (a piece filed under another
// radial shell than its element's whole piece once gave a negative cell at the origin and made the
// sectors' costs jump as a bar moved).
TEST(PushedMass, SplitCellsAreTheDirectlyIntegratedSlicesCellByCell) {
  const std::shared_ptr<const CoverageModel> model =
      testing::MustModel(testing::CaseStudyMap(), testing::CaseStudy(), testing::CaseStudyDensityJson());
  const PushedMass& mass = model->mass();
  const double width = mass.cell_bin_width();
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(0, 1);
  auto expect_same = [&](const std::vector<MassNode>& split, const std::vector<MassNode>& slice, long k) {
    ASSERT_EQ(split.size(), slice.size()) << "bin " << k;
    for (size_t j = 0; j < split.size(); ++j) {
      const MassNode &a = split[j], &b = slice[j];
      ASSERT_EQ(a.cell, b.cell) << "bin " << k;
      const double scale = std::max(std::abs(b.mass), 1e-9 * mass.total() / mass.cells().size());
      EXPECT_NEAR(a.mass, b.mass, 1e-9 * scale) << "bin " << k << " cell " << b.cell;
      if (b.mass < 1e-6 * mass.total() / mass.cells().size()) continue;  // too light to place
      EXPECT_LT((a.annulus - b.annulus).norm(), 1e-6 * std::sqrt(width)) << "bin " << k << " cell " << b.cell;
      EXPECT_LT((a.world - b.world).norm(), 1e-6 * model->diagonal()) << "bin " << k << " cell " << b.cell;
    }
  };
  for (long k = 0; k < mass.cell_bins(); k += 7) {
    const double theta = (k + u(rng)) * width;
    const auto [below, above] = mass.Split(k, theta);
    expect_same(below, mass.Slice(k, k * width, theta), k);
    expect_same(above, mass.Slice(k, theta, (k + 1) * width), k);
    for (const MassNode& n : below) EXPECT_GE(n.mass, -1e-12 * mass.total()) << "bin " << k;
    for (const MassNode& n : above) EXPECT_GE(n.mass, -1e-12 * mass.total()) << "bin " << k;
  }
}

TEST(PushedMass, AUniformDensityOnConcentricCirclesIsUniformInAngle) {
  // The structured annulus's map is rotation-equivariant: vertex j of the inner ring lands at an
  // angle offset +- 2 pi j / 840, so the sector between the images of vertices j and k holds
  // exactly (k - j) / 840 of the mass.
  const std::shared_ptr<const AnnulusMap> map = testing::ConcentricMap();
  const CoverageModel model = *CoverageModel::Create(map, testing::MustDensity(R"({"type": "uniform"})"));
  const PushedMass& mass = model.mass();
  const Eigen::MatrixX2d& image = map->AnnulusVertices();
  const double a0 = Angle(image.row(0)), a1 = Angle(image.row(1));
  const double orientation = std::remainder(a1 - a0, 2 * M_PI) > 0 ? 1 : -1;
  for (int k : {1, 7, 105, 210, 419, 600}) {
    const double b = a0 + orientation * 2 * M_PI * k / 840;
    const double sector = orientation > 0 ? mass.Sector(a0, b) : mass.Sector(b, a0);
    EXPECT_NEAR(sector, mass.total() * k / 840, 1e-9 * mass.total()) << k;
  }
}

// The workloads against an integration that knows nothing of the engine: the density over the
// world piece between two bar polylines, closed along the fence and the obstacle, on a 0.25 m grid.
void ExpectWorkloadsMatchTheWorld(const CoverageModel& model, const Region& region, const std::string& density_json,
                                  const std::vector<double>& bars, double tolerance) {
  const Density density = testing::MustDensity(density_json);
  std::vector<Eigen::MatrixX2d> lines;
  for (double b : bars) lines.push_back(model.BarPieces(b).front());
  for (size_t i = 0; i < bars.size(); ++i) {
    const size_t j = (i + 1) % bars.size();
    const double end = j == 0 ? bars[0] + 2 * M_PI : bars[j];
    const double engine = model.mass().Sector(bars[i], end);
    const double world =
        testing::IntegrateOverPolygon(density, testing::SectorPolygon(region, lines[i], lines[j]), 0.25);
    EXPECT_NEAR(world, engine, tolerance * engine) << "sector " << i << " of " << bars.size();
  }
}

TEST(PushedMass, SectorWorkloadsAreTheWorldMassBetweenTheBarPolylines) {
  const std::string json = testing::CaseStudyDensityJson();
  const std::shared_ptr<const CoverageModel> model =
      testing::MustModel(testing::CaseStudyMap(), testing::CaseStudy(), json);
  ExpectWorkloadsMatchTheWorld(*model, testing::CaseStudy(), json, {0.3, 1.7, 2.2, 4.0, 5.9}, 1e-6);
}

TEST(PushedMass, WorkloadsFollowTheDensityThroughANarrowPart) {
  // A driveway 6 m wide and 60 m deep, cut off from the chart and swept lengthwise, with work at
  // its far end: bars through its mouth split it between sectors exactly.
  const Region site = testing::DrivewaySite(6, 10);
  const std::shared_ptr<const AnnulusMap> map = testing::MustMap(site, 20000);
  ASSERT_EQ(map->narrow_parts().size(), 1u);
  const std::string json = R"({"type": "gaussian_mixture", "floor": 0.2, "components": [
      {"weight": 300, "mean": [50, -50], "covariance": [[4, 0], [0, 4]]}]})";
  const std::shared_ptr<const CoverageModel> model = testing::MustModel(map, site, json);
  const NarrowPart& part = map->narrow_parts()[0];
  const double mouth = 0.5 * (part.angle_start + part.angle_end), span = part.angle_end - part.angle_start;
  std::vector<double> bars = {WrapAngle(mouth - 0.3 * span), WrapAngle(mouth + 0.2 * span), WrapAngle(mouth + 2.5)};
  std::sort(bars.begin(), bars.end());
  ExpectWorkloadsMatchTheWorld(*model, site, json, bars, 1e-6);
}

TEST(PushedMass, RefusesBadInput) {
  PushedMassOptions options;
  options.cell_bins = 4;
  const Density density = testing::MustDensity(testing::YardMixtureJson());
  const MassElements elements = *MassElements::Build(density, testing::YardMap()->WorldMesh());
  EXPECT_FALSE(PushedMass::Build(*testing::YardMap(), elements, options).ok());
}

}  // namespace
}  // namespace covplan
