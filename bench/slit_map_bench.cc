// Benchmark of the map of sites with several obstacles (an annulus minus circular slits): the
// shipped warehouse (12 rack blocks, 3 m aisles, racks 30 m long) and campus (six buildings, a
// pond and a loading bay as keep-out zones). For each site and size it prints medians of the
// build's wall time and its stages, the flipped triangles, and the slit radii's largest relative
// difference from the same site at four times the vertices (the reference: the error falls about
// fourfold per fourfold refinement, so this is about 4/3 of the error itself), and the widest
// certified bracket of a slit radius relative to the radius (Slit::radius_lower..radius_upper).
//
//   slit_map_bench                         # 25k and 100k vertices, 3 repeats, 4x references
//   slit_map_bench --sizes 100000 --repeat 5
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "covplan/conformal/annulus_map.h"
#include "covplan/geometry/geojson.h"

namespace {

using covplan::AnnulusMap;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

covplan::Region Site(const std::string& name) {
  std::ifstream in(std::string(COVPLAN_SOURCE_DIR) + "/examples/" + name + ".geojson");
  std::stringstream text;
  text << in.rdbuf();
  absl::StatusOr<covplan::Region> region = covplan::ParseGeoJsonRegion(text.str());
  if (!region.ok()) {
    std::fprintf(stderr, "%s: %s\n", name.c_str(), std::string(region.status().message()).c_str());
    std::exit(1);
  }
  return *region;
}

AnnulusMap Build(const covplan::Region& region, int vertices, double* seconds) {
  covplan::MapOptions options;
  options.mesh.target_vertices = vertices;
  const auto t = std::chrono::steady_clock::now();
  absl::StatusOr<AnnulusMap> map = AnnulusMap::Build(region, options);
  *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  if (!map.ok()) {
    std::fprintf(stderr, "build failed: %s\n", std::string(map.status().message()).c_str());
    std::exit(1);
  }
  return *std::move(map);
}

std::vector<double> Radii(const AnnulusMap& map) {
  std::vector<double> r(map.slits().size() + 1);
  r[0] = map.inner_radius();
  for (const covplan::Slit& s : map.slits()) r[s.obstacle] = s.radius;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> sizes = {25000, 100000};
  int repeat = 3;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) {
      repeat = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--sizes") && i + 1 < argc) {
      sizes.clear();
      std::stringstream list(argv[++i]);
      for (std::string item; std::getline(list, item, ',');) sizes.push_back(std::stoi(item));
    } else {
      std::fprintf(stderr, "usage: slit_map_bench [--sizes N,N] [--repeat K]\n");
      return 2;
    }
  }
  std::printf("%-10s %8s %8s %9s %9s %9s %8s %12s %12s\n", "site", "target", "vertices", "obstacles", "seconds",
              "solve_s", "flipped", "max_rel_dr", "bracket");
  for (const std::string name : {"warehouse", "campus"}) {
    const covplan::Region region = Site(name);
    for (int vertices : sizes) {
      std::vector<double> total, solve;
      int flipped = 0, nv = 0;
      std::vector<double> radii;
      double bracket = 0;
      for (int r = 0; r < repeat; ++r) {
        double seconds = 0;
        const AnnulusMap map = Build(region, vertices, &seconds);
        total.push_back(seconds);
        double s = 0;
        for (const auto& [stage, t] : map.stats().stages) {
          if (stage == "assemble" || stage == "harmonic_and_conjugate") s += t;
        }
        solve.push_back(s);
        flipped = map.stats().distortion.flipped;
        nv = map.stats().vertices;
        radii = Radii(map);
        bracket = 0;
        for (const covplan::Slit& slit : map.slits()) {
          bracket = std::max(bracket, (slit.radius_upper - slit.radius_lower) / slit.radius);
        }
      }
      double ignored = 0;
      const std::vector<double> reference = Radii(Build(region, 4 * vertices, &ignored));
      double worst = 0;
      for (size_t k = 0; k < radii.size(); ++k) worst = std::max(worst, std::abs(radii[k] / reference[k] - 1));
      std::printf("%-10s %8d %8d %9zu %9.3f %9.3f %8d %12.2e %12.2e\n", name.c_str(), vertices, nv, radii.size(),
                  Median(total), Median(solve), flipped, worst, bracket);
      std::fflush(stdout);
    }
  }
  return 0;
}
