#include "testing/regions.h"

#include <cmath>
#include <filesystem>
#include <random>
#include <stdexcept>

#include "covplan/geometry/geojson.h"
#include "covplan/mesh/mesh_io.h"

namespace covplan::testing {

Points CirclePoints(const Eigen::Vector2d& c, double r, int n) {
  Points p;
  for (int i = 0; i < n; ++i) {
    const double t = 2 * M_PI * i / n;
    p.push_back(c + r * Eigen::Vector2d(std::cos(t), std::sin(t)));
  }
  return p;
}

Points SquarePoints(double h) { return {{-h, -h}, {h, -h}, {h, h}, {-h, h}}; }

bool InsideRegion(const Region& r, const Eigen::Vector2d& p) {
  return PointInRing(r.outer, p) && !PointInRing(r.hole, p);
}

Region MustRegion(const std::vector<Points>& rings) {
  absl::StatusOr<Region> region = MakeRegion(rings);
  if (!region.ok()) throw std::runtime_error(std::string(region.status().message()));
  return *region;
}

Region CircleRegion(double R, double r, double d, int n_outer, int n_inner) {
  return MustRegion({CirclePoints({0, 0}, R, n_outer), CirclePoints({d, 0}, r, n_inner)});
}

Region SquareFrame(double inner_half) { return MustRegion({SquarePoints(1.0), SquarePoints(inner_half)}); }

double ConcentricModulus(double R, double r) { return std::log(R / r) / (2 * M_PI); }

double EccentricModulus(double R, double r, double d) {
  return std::acosh((R * R + r * r - d * d) / (2 * R * r)) / (2 * M_PI);
}

TriMesh StructuredAnnulus(double R, double r, int rings, int sectors) {
  TriMesh mesh;
  mesh.V.resize((rings + 1) * sectors, 2);
  for (int i = 0; i <= rings; ++i) {
    // Geometric radii keep the cells square-ish, as the conformal image of a grid would be.
    const double rho = r * std::pow(R / r, static_cast<double>(i) / rings);
    for (int j = 0; j < sectors; ++j) {
      const double t = 2 * M_PI * j / sectors;
      mesh.V.row(i * sectors + j) << rho * std::cos(t), rho * std::sin(t);
    }
  }
  mesh.F.resize(2 * rings * sectors, 3);
  int f = 0;
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < sectors; ++j) {
      const int a = i * sectors + j, b = i * sectors + (j + 1) % sectors;
      const int c = (i + 1) * sectors + j, d = (i + 1) * sectors + (j + 1) % sectors;
      mesh.F.row(f++) << a, c, b;
      mesh.F.row(f++) << b, c, d;
    }
  }
  return mesh;
}

Region Yard() {
  absl::StatusOr<std::string> text = ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson");
  if (!text.ok()) throw std::runtime_error("examples/yard.geojson missing");
  absl::StatusOr<Region> region = ParseGeoJsonRegion(*text);
  if (!region.ok()) throw std::runtime_error(std::string(region.status().message()));
  return *region;
}

Region CaseStudy() {
  absl::StatusOr<std::string> text = ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/case_study.geojson");
  if (!text.ok()) throw std::runtime_error("examples/case_study.geojson missing");
  absl::StatusOr<Region> region = ParseGeoJsonRegion(*text);
  if (!region.ok()) throw std::runtime_error(std::string(region.status().message()));
  return *region;
}

Points BoxPoints(double x0, double y0, double x1, double y1) { return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}; }

Region Warehouse(int racks) {
  const double depth = 2.4, aisle = 3, length = 30, end = 6;
  std::vector<Points> rings = {BoxPoints(0, 0, racks * (depth + aisle) + aisle, length + 2 * end)};
  for (int k = 0; k < racks; ++k) {
    const double x = aisle + k * (depth + aisle);
    rings.push_back(BoxPoints(x, end, x + depth, end + length));
  }
  return MustRegion(rings);
}

Points UBuildingPoints() { return {{50, 20}, {50, 70}, {62, 70}, {62, 20}, {58, 20}, {58, 60}, {54, 60}, {54, 20}}; }

Region BaysSite() {
  const Points fence = {{0, 0}, {140, 0}, {140, 90}, {73, 90}, {73, 140}, {67, 140}, {67, 90}, {0, 90}};
  return MustRegion(
      {fence, UBuildingPoints(), BoxPoints(10, 10, 30, 25), BoxPoints(100, 10, 120, 25), BoxPoints(95, 45, 115, 60)});
}

std::vector<std::pair<std::string, Region>> ManyObstacleCorpus() {
  std::vector<std::pair<std::string, Region>> out;
  std::mt19937 rng(26);
  for (int buildings : {2, 5, 9, 16}) {
    std::uniform_real_distribution<double> size(4, 14), where(0, 1);
    std::vector<Points> rings = {BoxPoints(0, 0, 120, 80)};
    std::vector<Eigen::Vector4d> placed;
    for (int tries = 0; static_cast<int>(placed.size()) < buildings && tries < 10000; ++tries) {
      const double w = size(rng), h = size(rng);
      const double x = 3 + where(rng) * (120 - 6 - w), y = 3 + where(rng) * (80 - 6 - h);
      bool clear = true;
      for (const Eigen::Vector4d& b : placed) {
        clear = clear && (x > b[2] + 3 || x + w < b[0] - 3 || y > b[3] + 3 || y + h < b[1] - 3);
      }
      if (!clear) continue;
      placed.emplace_back(x, y, x + w, y + h);
      rings.push_back(BoxPoints(x, y, x + w, y + h));
    }
    out.emplace_back("yard with " + std::to_string(buildings) + " buildings", MustRegion(rings));
  }
  for (int racks : {4, 8, 12}) out.emplace_back("warehouse of " + std::to_string(racks) + " racks", Warehouse(racks));
  return out;
}

namespace {

Region Placed(const std::vector<Points>& rings, double angle, const Eigen::Vector2d& shift) {
  return Transformed(MustRegion(rings), angle, 1.0, shift);
}

}  // namespace

Region DrivewaySite(double width, double ratio, double angle, const Eigen::Vector2d& shift) {
  const double depth = width * ratio, x0 = 50 - width / 2, x1 = 50 + width / 2;
  return Placed({{{0, 0}, {x0, 0}, {x0, -depth}, {x1, -depth}, {x1, 0}, {100, 0}, {100, 60}, {0, 60}},
                 {{35, 20}, {65, 20}, {65, 40}, {35, 40}}},
                angle, shift);
}

Region CourtyardSite(double width, double ratio, double angle, const Eigen::Vector2d& shift) {
  const double top = 14 + width * ratio, x0 = 50 - width / 2, x1 = 50 + width / 2;
  return Placed({{{0, 0}, {100, 0}, {100, top + 20}, {0, top + 20}},
                 {{30, 10}, {70, 10}, {70, top}, {x1, top}, {x1, 14}, {x0, 14}, {x0, top}, {30, top}}},
                angle, shift);
}

std::vector<std::pair<std::string, Region>> Corpus() {
  std::vector<std::pair<std::string, Region>> corpus;
  corpus.emplace_back("yard", Yard());
  corpus.emplace_back("square-frame", SquareFrame(0.5));
  corpus.emplace_back("eccentric", CircleRegion(1.0, 0.3, 0.45, 96, 48));
  // Seeded star-like outer rings with random radii and an offset, rotated triangle as the hole.
  std::mt19937 rng(20261213);
  std::uniform_real_distribution<double> radius(0.85, 1.15);
  for (int k = 0; k < 2; ++k) {
    Points outer;
    const int n = 14 + 4 * k;
    for (int i = 0; i < n; ++i) {
      const double t = 2 * M_PI * i / n;
      const double rho = (i % 2 == 0 ? 1.0 : 0.8) * radius(rng) * 10.0;
      outer.push_back(rho * Eigen::Vector2d(std::cos(t), std::sin(t)));
    }
    Points hole = CirclePoints({0.8 * k, -0.5}, 2.5, 3 + 2 * k);
    corpus.emplace_back("generated-" + std::to_string(k), MustRegion({outer, hole}));
  }
  return corpus;
}

std::string ReferenceDir() { return COVPLAN_REFERENCE_DIR; }

Eigen::MatrixX2d SamplePoints(const Region& region, int n, unsigned seed) {
  std::mt19937 rng(seed);
  const Eigen::RowVector2d lo = region.outer.colwise().minCoeff(), hi = region.outer.colwise().maxCoeff();
  std::uniform_real_distribution<double> ux(lo.x(), hi.x()), uy(lo.y(), hi.y());
  Eigen::MatrixX2d out(n, 2);
  for (int i = 0; i < n;) {
    const Eigen::Vector2d p(ux(rng), uy(rng));
    if (PointInRing(region.outer, p) && !PointInRing(region.hole, p)) out.row(i++) = p.transpose();
  }
  return out;
}

Region Transformed(const Region& region, double angle, double scale, const Eigen::Vector2d& shift) {
  auto map = [&](const Ring& ring) {
    Points p;
    for (Eigen::Index i = 0; i < ring.rows(); ++i) {
      const Eigen::Vector2d x = ring.row(i).transpose();
      p.push_back(shift + scale * Eigen::Vector2d(std::cos(angle) * x.x() - std::sin(angle) * x.y(),
                                                  std::sin(angle) * x.x() + std::cos(angle) * x.y()));
    }
    return p;
  };
  return MustRegion({map(region.outer), map(region.hole)});
}

}  // namespace covplan::testing
