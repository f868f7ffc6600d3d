#include "covplan/geometry/visibility.h"

#include <random>

#include <gtest/gtest.h>

#include "covplan/geometry/polygon_paths.h"
#include "testing/regions.h"

namespace covplan {
namespace {

std::vector<VisibilityPolygon::Segment> Edges(const Region& region) {
  std::vector<VisibilityPolygon::Segment> edges;
  for (const Ring* ring : {&region.outer, &region.hole}) {
    for (Eigen::Index i = 0; i < ring->rows(); ++i) {
      edges.emplace_back(ring->row(i).transpose(), ring->row((i + 1) % ring->rows()).transpose());
    }
  }
  return edges;
}

// Points of the region: inside, on its edges and at its corners.
std::vector<Eigen::Vector2d> Probes(const Region& region, unsigned seed) {
  std::vector<Eigen::Vector2d> out;
  const Eigen::MatrixX2d inside = testing::SamplePoints(region, 60, seed);
  for (Eigen::Index i = 0; i < inside.rows(); ++i) out.push_back(inside.row(i).transpose());
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  for (const Ring* ring : {&region.outer, &region.hole}) {
    for (Eigen::Index i = 0; i < ring->rows(); ++i) {
      const Eigen::Vector2d a = ring->row(i).transpose(), b = ring->row((i + 1) % ring->rows()).transpose();
      out.push_back(a);
      out.push_back(a + u(rng) * (b - a));
    }
  }
  return out;
}

// Against the segment test of PolygonPaths (every edge crossed, every touched vertex), for sources
// and targets inside, on edges and at corners of real-site shapes.
TEST(VisibilityPolygon, AgreesWithTheSegmentTestEverywhere) {
  std::vector<std::pair<std::string, Region>> regions = testing::Corpus();
  regions.emplace_back("case study", testing::CaseStudy());
  regions.emplace_back("driveway", testing::DrivewaySite(6, 4));
  regions.emplace_back("courtyard", testing::CourtyardSite(4, 5, 0.3, {1000, 2000}));
  for (const auto& [name, region] : regions) {
    const PolygonPaths paths(region);
    const double eps = 1e-9 * BoundingDiagonal(region.outer);
    const std::vector<Eigen::Vector2d> probes = Probes(region, 7);
    int disagreements = 0, seen = 0, checked = 0;
    for (size_t i = 0; i < probes.size(); i += 3) {
      const VisibilityPolygon polygon(Edges(region), probes[i], eps);
      for (const Eigen::Vector2d& q : probes) {
        const bool reference = paths.Visible(probes[i], q);
        if (polygon.Sees(q) != reference) {
          ++disagreements;
          if (disagreements <= 3)
            ADD_FAILURE() << name << ": from (" << probes[i].x() << ", " << probes[i].y() << ") to (" << q.x() << ", "
                          << q.y() << "): segment test " << reference;
        }
        seen += reference;
        ++checked;
      }
    }
    EXPECT_EQ(disagreements, 0) << name << ": of " << checked;
    EXPECT_GT(seen, checked / 10) << name;
    EXPECT_LT(seen, checked) << name;
  }
}

TEST(VisibilityPolygon, ABoundarySourceDoesNotSeeThroughTheObstacle) {
  const Region frame = testing::SquareFrame(0.5);
  const VisibilityPolygon corner(Edges(frame), {-0.5, -0.5}, 1e-9);
  EXPECT_FALSE(corner.Sees({0.5, 0.5}));  // the diagonal crosses the hole
  EXPECT_TRUE(corner.Sees({0.5, -0.5}));  // along its side
  EXPECT_TRUE(corner.Sees({-0.9, -0.9}));
  const VisibilityPolygon side(Edges(frame), {0, -0.5}, 1e-9);
  EXPECT_FALSE(side.Sees({0, 0.5}));
  EXPECT_TRUE(side.Sees({0.9, -0.9}));
}

}  // namespace
}  // namespace covplan
