// Test regions: analytic cases (concentric and eccentric circles as polygons, square frames),
// the shipped example, a seeded corpus of generated regions, and access to shared/reference.
#ifndef COVPLAN_TESTS_TESTING_REGIONS_H_
#define COVPLAN_TESTS_TESTING_REGIONS_H_

#include <string>
#include <vector>

#include <Eigen/Core>

#include "covplan/geometry/region.h"
#include "covplan/mesh/tri_mesh.h"

namespace covplan::testing {

using Points = std::vector<Eigen::Vector2d>;

// n-gon inscribed in the circle of radius r about c, counter-clockwise.
Points CirclePoints(const Eigen::Vector2d& c, double r, int n);
Points SquarePoints(double half);
Region MustRegion(const std::vector<Points>& rings);

// Whether p lies inside the outer ring and outside the hole (a region's closed interior up to its
// boundary, as PointInRing decides it).
bool InsideRegion(const Region& r, const Eigen::Vector2d& p);

// Outer circle radius R at the origin, inner circle radius r at (d, 0).
Region CircleRegion(double R, double r, double d, int n_outer, int n_inner);
Region SquareFrame(double inner_half);

// Exact moduli (moduli.json conventions).
double ConcentricModulus(double R, double r);
double EccentricModulus(double R, double r, double d);

// A structured mesh of the concentric annulus r <= |x| <= R: `rings` + 1 circles of `sectors`
// vertices each (no ears: every triangle touches two circles).
TriMesh StructuredAnnulus(double R, double r, int rings, int sectors);

// The example region shipped in examples/yard.geojson.
Region Yard();

// The case study of examples/case_study.geojson (100 m x 60 m, two notches, a serpentine block).
Region CaseStudy();

// Real-site shapes with a narrow part: a yard of 100 m x 60 m around a 30 m x 20 m building with a
// driveway `width` metres wide and `ratio` times as deep leaving the fence's bottom side; and a
// U-shaped building whose courtyard, `width` wide and `ratio` times as deep, opens upwards. The
// whole site turned by `angle` and moved by `shift` (metres).
Region DrivewaySite(double width, double ratio, double angle = 0, const Eigen::Vector2d& shift = {0, 0});
Region CourtyardSite(double width, double ratio, double angle = 0, const Eigen::Vector2d& shift = {0, 0});

// The axis-aligned box [x0, x1] x [y0, y1], counter-clockwise.
Points BoxPoints(double x0, double y0, double x1, double y1);

// A warehouse floor: `racks` rack blocks 2.4 m deep and 30 m long in a row, 3 m aisles between
// them and round them, 6 m at each end.
Region Warehouse(int racks);

// A yard of five buildings with two deep bays: a driveway x in [67, 73] from the fence's north
// side (y = 90) up to y = 140, and a courtyard x in [54, 58], y in [20, 60] opening south in the
// U-shaped centre building (x in [50, 62], y in [20, 70]); three boxes besides.
Region BaysSite();

// The U-shaped building of BaysSite (clockwise from its south-west corner).
Points UBuildingPoints();

// A seeded corpus of sites with several obstacles the map was not built around: yards of 2, 5, 9
// and 16 rectangular buildings placed at random without overlap (at least 3 m apart and from the
// fence), warehouses of 4, 8 and 12 racks.
std::vector<std::pair<std::string, Region>> ManyObstacleCorpus();

// A few seeded, generated regions: non-convex outer rings, offset holes of varied shape.
std::vector<std::pair<std::string, Region>> Corpus();

// tests/data/reference: the published moduli (moduli.json) and their polygonal cases.
std::string ReferenceDir();

// Points drawn uniformly inside the region (seeded).
Eigen::MatrixX2d SamplePoints(const Region& region, int n, unsigned seed);

Region Transformed(const Region& region, double angle, double scale, const Eigen::Vector2d& shift);

}  // namespace covplan::testing

#endif  // COVPLAN_TESTS_TESTING_REGIONS_H_
