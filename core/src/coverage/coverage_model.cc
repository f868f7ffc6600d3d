#include "covplan/coverage/coverage_model.h"

#include <cmath>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "coverage/bar_preimage.h"
#include "covplan/coverage/length_metric.h"
#include "covplan/mesh/tri_mesh.h"

namespace covplan {

struct CoverageModel::State {
  std::shared_ptr<const AnnulusMap> map;
  Region domain;
  PolygonPaths paths;
  PushedMass mass;
  BarPreimage preimage;
  std::vector<PolygonPaths::Query> cell_queries;
  std::vector<PolygonPaths::Query> bin_queries;  // of the bin summaries (the coarse quadrature)
  double diagonal = 0;

  State(std::shared_ptr<const AnnulusMap> m, Region d, PushedMass pm)
      : map(std::move(m)), domain(std::move(d)), paths(domain), mass(std::move(pm)), preimage(*map) {}
};

namespace {

// Removes ring vertices that lie on the segment between their neighbours (a mesher's boundary
// points): they are not corners and only slow the visibility tests.
std::vector<Eigen::Vector2d> DropCollinear(const std::vector<Eigen::Vector2d>& ring, double tolerance) {
  std::vector<Eigen::Vector2d> out;
  const size_t n = ring.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& prev = ring[(i + n - 1) % n];
    const Eigen::Vector2d& next = ring[(i + 1) % n];
    const Eigen::Vector2d& v = ring[i];
    const double len = (next - prev).norm();
    if (len > 0 && std::abs(Cross(next - prev, v - prev)) / len <= tolerance && (v - prev).dot(next - v) > 0) {
      continue;
    }
    out.push_back(v);
  }
  return out;
}

// A folded triangle of the chart has no consistent image: name where they are. Folds that touch a
// further obstacle are let through: at a slit's tip the map itself folds (w ~ (z - z_tip)^2), and
// a triangle there is still one affine piece whose mass and bar crossings stay its own.
absl::Status CheckUnfolded(const AnnulusMap& map) {
  const TriMesh mesh = map.WorldMesh();
  const Eigen::MatrixX2d& w = map.AnnulusVertices();
  const std::vector<int>& labels = map.BoundaryLabels();
  int folded = 0;
  Eigen::Vector2d where = Eigen::Vector2d::Zero();
  for (int f = 0; f < map.main_faces(); ++f) {
    const Eigen::Vector2d a = w.row(mesh.F(f, 0)), b = w.row(mesh.F(f, 1)), c = w.row(mesh.F(f, 2));
    if (Cross(b - a, c - a) > 0) continue;
    if (IsSlitLabel(labels[mesh.F(f, 0)]) || IsSlitLabel(labels[mesh.F(f, 1)]) || IsSlitLabel(labels[mesh.F(f, 2)]))
      continue;
    if (folded++ == 0)
      where = (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2))).transpose() / 3;
  }
  if (folded == 0) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat("region: the map folds ", folded, " triangle", folded == 1 ? "" : "s",
                                                 " near (", std::round(where.x() * 100) / 100, ", ",
                                                 std::round(where.y() * 100) / 100,
                                                 "); the mesh is too coarse there (raise the vertex count)"));
}

}  // namespace

CoverageModel::CoverageModel(std::unique_ptr<State> state) : state_(std::move(state)) {}
CoverageModel::CoverageModel(CoverageModel&&) noexcept = default;
CoverageModel& CoverageModel::operator=(CoverageModel&&) noexcept = default;
CoverageModel::~CoverageModel() = default;

const AnnulusMap& CoverageModel::map() const { return *state_->map; }
const PushedMass& CoverageModel::mass() const { return state_->mass; }
const PolygonPaths& CoverageModel::paths() const { return state_->paths; }
const Region& CoverageModel::domain() const { return state_->domain; }
double CoverageModel::diagonal() const { return state_->diagonal; }
std::vector<Eigen::MatrixX2d> CoverageModel::BarPieces(double angle) const { return state_->preimage.Ray(angle); }
const PolygonPaths::Query& CoverageModel::CellQuery(int cell) const { return state_->cell_queries[cell]; }
const PolygonPaths::Query& CoverageModel::BinQuery(int bin) const { return state_->bin_queries[bin]; }

std::vector<Eigen::Vector2d> CoverageModel::GeodesicPreimage(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                                             bool* crossed_slit) const {
  if (crossed_slit) *crossed_slit = false;
  const AnnulusMap& map = *state_->map;
  const BarPreimage& preimage = state_->preimage;
  const AnnulusGeodesic g = Geodesic(a, b, map.inner_radius());
  std::vector<Eigen::Vector2d> out;
  auto point = [&](const Eigen::Vector2d& w) {
    absl::StatusOr<Eigen::MatrixX2d> x = map.ToWorld(w.transpose());
    if (x.ok()) out.push_back(x->row(0).transpose());
  };
  auto segment = [&](const Eigen::Vector2d& from, const Eigen::Vector2d& to) {
    for (const BarPreimage::Crossing& c : preimage.Crossings(from, to)) {
      if (c.around && !out.empty()) {
        // Across a slit: from the obstacle's near side round it to its far side, the site's
        // shortest way (its corners, then the far side's point).
        const std::vector<Eigen::Vector2d> round = state_->paths.FieldFrom(out.back()).PathTo(c.world);
        out.insert(out.end(), round.begin(), round.end());
        if (crossed_slit) *crossed_slit = true;
        continue;
      }
      out.push_back(c.world);
    }
    point(to);
  };
  if (!g.around) {
    segment(g.from, g.to);
    return out;
  }
  segment(g.from, g.enter);
  const std::vector<Eigen::Vector2d> arc = preimage.InnerArc(g.arc_from, g.arc_to);
  out.insert(out.end(), arc.begin(), arc.end());
  point(g.leave);
  segment(g.leave, g.to);
  return out;
}

absl::StatusOr<CoverageModel> CoverageModel::Create(std::shared_ptr<const AnnulusMap> map, const Region& domain,
                                                    const Density& density, const CoverageModelOptions& options) {
  if (!map) return absl::InvalidArgumentError("map: missing");
  if (map->slits().size() != domain.other_holes.size()) {
    return absl::InvalidArgumentError(absl::StrCat("map: ", map->slits().size(), " slits for a region with ",
                                                   domain.other_holes.size(), " further obstacles"));
  }
  if (absl::Status s = CheckUnfolded(*map); !s.ok()) return s;
  absl::StatusOr<MassElements> elements = MassElements::Build(density, map->WorldMesh(), options.elements);
  if (!elements.ok()) return elements.status();
  absl::StatusOr<PushedMass> mass = PushedMass::Build(*map, *elements, options.mass);
  if (!mass.ok()) return mass.status();
  auto state = std::make_unique<State>(std::move(map), domain, *std::move(mass));
  state->diagonal = BoundingDiagonal(domain.outer);
  state->cell_queries.reserve(state->mass.cells().size());
  for (const MassNode& n : state->mass.cells()) state->cell_queries.push_back(state->paths.MakeQuery(n.world));
  state->bin_queries.reserve(state->mass.bin_summaries().size());
  for (const MassNode& n : state->mass.bin_summaries()) state->bin_queries.push_back(state->paths.MakeQuery(n.world));
  return CoverageModel(std::move(state));
}

absl::StatusOr<CoverageModel> CoverageModel::Create(std::shared_ptr<const AnnulusMap> map, const Density& density,
                                                    const CoverageModelOptions& options) {
  if (!map) return absl::InvalidArgumentError("map: missing");
  TriMesh mesh = map->WorldMesh();
  absl::StatusOr<AnnulusTopology> topology = AnalyzeAnnulus(mesh);
  if (!topology.ok()) return topology.status();
  const double tolerance = 1e-9 * (mesh.V.colwise().maxCoeff() - mesh.V.colwise().minCoeff()).norm();
  auto ring = [&](const std::vector<int>& loop) {
    std::vector<Eigen::Vector2d> points;
    for (int v : loop) points.push_back(mesh.V.row(v).transpose());
    return DropCollinear(points, tolerance);
  };
  std::vector<std::vector<Eigen::Vector2d>> rings = {ring(topology->outer_loop), ring(topology->inner_loop)};
  for (const std::vector<int>& loop : topology->slit_loops) rings.push_back(ring(loop));
  absl::StatusOr<Region> domain = MakeRegion(rings);
  if (!domain.ok()) return domain.status();
  return Create(std::move(map), *domain, density, options);
}

}  // namespace covplan
