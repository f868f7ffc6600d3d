// Benchmark of the conformal map pipeline on the square frame [-1,1]^2 \ [-0.5,0.5]^2, whose
// modulus is known (shared/reference/moduli.json). For each size it runs the whole build several
// times in a fresh child process (so peak RSS is per size) and prints medians: seconds per stage,
// end-to-end seconds, peak RSS, |L* - exact| / exact, mean |mu|, flipped triangles, and the time of
// one CHOLMOD factorisation of the same cotangent Laplacian (the floor any such pipeline pays).
//
//   map_bench                       # 10k, 100k and 1M vertices
//   map_bench --sizes 10000,100000 --repeat 5
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "covplan/conformal/annulus_map.h"
#include "covplan/conformal/cotan_laplacian.h"
#include "covplan/linalg/sparse_cholesky.h"
#include "covplan/mesh/mesher.h"

namespace {

using covplan::AnnulusMap;

constexpr double kExactModulus = 0.097712620168506969184;  // square-frame-half, moduli.json

covplan::Region SquareFrame() {
  auto square = [](double h) { return std::vector<Eigen::Vector2d>{{-h, -h}, {h, -h}, {h, h}, {-h, h}}; };
  return *covplan::MakeRegion({square(1.0), square(0.5)});
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double Seconds(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The floor: one factorisation of the interior cotangent Laplacian of the map's own mesh.
double FactorSeconds(const AnnulusMap& map) {
  const covplan::TriMesh mesh = map.WorldMesh();
  const covplan::CotanWeights w = covplan::ComputeCotanWeights(mesh.V, mesh.F);
  const Eigen::SparseMatrix<double> K = covplan::StiffnessMatrix(w, mesh.F, mesh.V.rows());
  std::vector<char> interior(mesh.V.rows(), 1);
  const double eps = 1e-12;
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    const double m = mesh.V.row(v).cwiseAbs().maxCoeff();
    if (std::abs(m - 1.0) < eps || std::abs(m - 0.5) < eps) interior[v] = 0;
  }
  std::vector<int> index;
  const Eigen::SparseMatrix<double> A = covplan::Restrict(K, interior, index);
  const auto t = std::chrono::steady_clock::now();
  auto chol = covplan::SparseCholesky::Factorize(A);
  const double s = Seconds(t);
  if (!chol.ok()) std::abort();
  return s;
}

// Child mode: runs one size `repeat` times, prints one line "key=value ..." of medians.
int RunOne(int vertices, int repeat) {
  const covplan::Region region = SquareFrame();
  std::map<std::string, std::vector<double>> stage;
  std::vector<double> total, factor, err, mu, flipped, nv;
  for (int r = 0; r < repeat; ++r) {
    covplan::MapOptions options;
    options.mesh.target_vertices = vertices;
    const auto t = std::chrono::steady_clock::now();
    absl::StatusOr<AnnulusMap> map = AnnulusMap::Build(region, options);
    total.push_back(Seconds(t));
    if (!map.ok()) {
      std::fprintf(stderr, "build failed: %s\n", std::string(map.status().message()).c_str());
      return 1;
    }
    for (const auto& [name, s] : map->stats().stages) stage[name].push_back(s);
    err.push_back(std::abs(map->modulus() - kExactModulus) / kExactModulus);
    mu.push_back(map->stats().distortion.mean);
    flipped.push_back(map->stats().distortion.flipped);
    nv.push_back(map->stats().vertices);
    factor.push_back(FactorSeconds(*map));
  }
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf("vertices=%.0f total=%.4f rss_mib=%.1f rel_err=%.3e mu_mean=%.5f flipped=%.0f factor=%.4f", Median(nv),
              Median(total), usage.ru_maxrss / 1024.0, Median(err), Median(mu),
              *std::max_element(flipped.begin(), flipped.end()), Median(factor));
  for (const auto& [name, s] : stage) std::printf(" stage.%s=%.4f", name.c_str(), Median(s));
  std::printf("\n");
  return 0;
}

std::map<std::string, std::string> ParseLine(const std::string& line) {
  std::map<std::string, std::string> kv;
  std::istringstream in(line);
  for (std::string tok; in >> tok;) {
    const size_t eq = tok.find('=');
    if (eq != std::string::npos) kv[tok.substr(0, eq)] = tok.substr(eq + 1);
  }
  return kv;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> sizes = {10000, 100000, 1000000};
  int repeat = 0;  // 0: 5 below 1M vertices, 3 at 1M and above
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--single") && i + 2 < argc)
      return RunOne(std::atoi(argv[i + 1]), std::atoi(argv[i + 2]));
    if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) repeat = std::atoi(argv[++i]);
    if (!std::strcmp(argv[i], "--sizes") && i + 1 < argc) {
      sizes.clear();
      std::istringstream in(argv[++i]);
      for (std::string s; std::getline(in, s, ',');) sizes.push_back(std::atoi(s.c_str()));
    }
  }
  const char* stages[] = {"mesh", "topology", "cut", "assemble", "harmonic_and_conjugate", "correction", "index"};
  std::printf("square frame [-1,1]^2 \\ [-0.5,0.5]^2, exact L* = %.15f; medians of the repeats\n\n", kExactModulus);
  std::printf(
      "| target | vertices | repeats | total s | mesh | topology | cut | assemble | solves | correction | index | one "
      "factorisation s | peak RSS MiB | rel. modulus error | mean abs(mu) | flipped |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (int n : sizes) {
    const int r = repeat > 0 ? repeat : (n >= 1000000 ? 3 : 5);
    const std::string cmd = std::string(argv[0]) + " --single " + std::to_string(n) + " " + std::to_string(r);
    FILE* pipe = popen(cmd.c_str(), "r");
    if (!pipe) return 1;
    char buffer[4096];
    std::string line;
    while (std::fgets(buffer, sizeof buffer, pipe)) line += buffer;
    if (pclose(pipe) != 0) return 1;
    auto kv = ParseLine(line);
    std::printf("| %d | %s | %d | %s |", n, kv["vertices"].c_str(), r, kv["total"].c_str());
    for (const char* s : stages) std::printf(" %s |", kv[std::string("stage.") + s].c_str());
    std::printf(" %s | %s | %s | %s | %s |\n", kv["factor"].c_str(), kv["rss_mib"].c_str(), kv["rel_err"].c_str(),
                kv["mu_mean"].c_str(), kv["flipped"].c_str());
    std::fflush(stdout);
  }
  return 0;
}
