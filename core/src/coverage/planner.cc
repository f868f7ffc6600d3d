#include "covplan/coverage/planner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "covplan/coverage/length_metric.h"
#include "covplan/coverage/lloyd_dynamics.h"
#include "covplan/coverage/sector_dynamics.h"

namespace covplan {

constexpr double kTwoPi = 2 * M_PI;

struct CoverageModel::State {
  std::shared_ptr<const AnnulusMap> map;
  Region domain;
  PolygonPaths paths;
  PushedMass mass;
  Eigen::MatrixX2d world_vertices;
  std::vector<std::pair<int, int>> edges;  // unique mesh edges
  // edge_bins[k]: the edges whose annulus image spans some angle of bin k (kEdgeBins equal bins
  // of the turn), so that a bar's preimage visits a few hundred edges instead of all of them.
  std::vector<std::vector<int>> edge_bins;
  std::vector<PolygonPaths::Query> polar_queries, triangle_queries;
  double diagonal = 0;

  State(std::shared_ptr<const AnnulusMap> m, Region d, PushedMass pm)
      : map(std::move(m)), domain(std::move(d)), paths(domain), mass(std::move(pm)) {}
};

namespace {

using Clock = std::chrono::steady_clock;

absl::Status FieldError(const std::string& field, absl::string_view problem) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", problem));
}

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
    if (len > 0 && std::abs(Cross(next - prev, v - prev)) / len <= tolerance &&
        (v - prev).dot(next - v) > 0) {
      continue;
    }
    out.push_back(v);
  }
  return out;
}

// Distance fields from each agent (world positions) and the mass-weighted mean squared distance
// of the nodes to their owners: J' / total mass.
double WorldCost(const PolygonPaths& paths, const MassNodes& nodes,
                 const std::vector<PolygonPaths::Query>& queries, const std::vector<int>& owner,
                 const Eigen::MatrixX2d& agents_world) {
  std::vector<PolygonPaths::Field> fields;
  for (Eigen::Index i = 0; i < agents_world.rows(); ++i) fields.push_back(paths.FieldFrom(agents_world.row(i)));
  double cost = 0;
  for (size_t j = 0; j < owner.size(); ++j) {
    if (!(nodes.mass[j] > 0)) continue;
    const double d = fields[owner[j]].To(queries[j]);
    cost += nodes.mass[j] * d * d;
  }
  return cost / nodes.mass.sum();
}

double MappedCost(const MassNodes& nodes, const std::vector<int>& owner, const Eigen::MatrixX2d& agents, double r0) {
  double cost = 0;
  for (size_t j = 0; j < owner.size(); ++j) {
    const double d = AnnulusDistance(agents.row(owner[j]).transpose(), nodes.annulus.row(j).transpose(), r0);
    cost += nodes.mass[j] * d * d;
  }
  return cost / nodes.mass.sum();
}

// Sector owner of each node from its annulus angle; bars increasing from bars[0] in [0, 2 pi).
std::vector<int> SectorOwners(const MassNodes& nodes, const std::vector<double>& bars) {
  std::vector<int> owner(nodes.polar.size());
  for (size_t j = 0; j < owner.size(); ++j) {
    double a = nodes.polar[j].angle;
    if (a < bars[0]) a += kTwoPi;
    owner[j] = static_cast<int>(std::upper_bound(bars.begin(), bars.end(), a) - bars.begin()) - 1;
    owner[j] = std::clamp(owner[j], 0, static_cast<int>(bars.size()) - 1);
  }
  return owner;
}

std::vector<int> NearestOwners(const Eigen::MatrixX2d& points, const Eigen::MatrixX2d& agents) {
  std::vector<int> owner(points.rows(), 0);
  for (Eigen::Index j = 0; j < points.rows(); ++j) {
    Eigen::Index best;
    (agents.rowwise() - points.row(j)).rowwise().squaredNorm().minCoeff(&best);
    owner[j] = static_cast<int>(best);
  }
  return owner;
}

int ClosestBar(const std::vector<double>& bars, double angle) {
  int best = 0;
  double best_d = 1e300;
  for (size_t i = 0; i < bars.size(); ++i) {
    const double d = std::abs(std::remainder(bars[i] - angle, kTwoPi));
    if (d < best_d) best_d = d, best = static_cast<int>(i);
  }
  return best;
}

// Records world trajectories: every step's position counts for the length and the collision
// check; the polyline keeps a point each 1/1000 of the region's size.
class PathRecorder {
 public:
  PathRecorder(const PolygonPaths& paths, double spacing, const Eigen::MatrixX2d& start)
      : paths_(paths), spacing_(spacing), polylines_(start.rows()), lengths_(Eigen::VectorXd::Zero(start.rows())),
        collided_(start.rows(), false), last_(start) {
    for (Eigen::Index i = 0; i < start.rows(); ++i) {
      polylines_[i].push_back(start.row(i).transpose());
      Check(i, start.row(i).transpose());
    }
  }
  void Record(const Eigen::MatrixX2d& world) {
    for (Eigen::Index i = 0; i < world.rows(); ++i) {
      const Eigen::Vector2d p = world.row(i).transpose();
      lengths_[i] += (p - last_.row(i).transpose()).norm();
      Check(i, p);
      if ((p - polylines_[i].back()).norm() >= spacing_) polylines_[i].push_back(p);
    }
    last_ = world;
  }
  std::vector<Eigen::MatrixX2d> Finish() {
    std::vector<Eigen::MatrixX2d> out;
    for (size_t i = 0; i < polylines_.size(); ++i) {
      const Eigen::Vector2d end = last_.row(i).transpose();
      if ((end - polylines_[i].back()).norm() > 0) polylines_[i].push_back(end);
      Eigen::MatrixX2d m(polylines_[i].size(), 2);
      for (size_t k = 0; k < polylines_[i].size(); ++k) m.row(k) = polylines_[i][k].transpose();
      out.push_back(m);
    }
    return out;
  }
  const Eigen::VectorXd& lengths() const { return lengths_; }
  int collisions() const { return static_cast<int>(std::count(collided_.begin(), collided_.end(), true)); }

 private:
  void Check(Eigen::Index i, const Eigen::Vector2d& p) {
    if (!collided_[i] && !paths_.Contains(p)) collided_[i] = true;
  }
  const PolygonPaths& paths_;
  double spacing_;
  std::vector<std::vector<Eigen::Vector2d>> polylines_;
  Eigen::VectorXd lengths_;
  std::vector<bool> collided_;
  Eigen::MatrixX2d last_;
};

absl::StatusOr<Eigen::MatrixX2d> ToWorld(const AnnulusMap& map, const Eigen::MatrixX2d& annulus) {
  absl::StatusOr<Eigen::MatrixX2d> world = map.ToWorld(annulus);
  if (!world.ok()) return absl::InternalError(absl::StrCat("agent left the annulus: ", world.status().message()));
  return world;
}

absl::Status ValidateOptions(const PlanOptions& o) {
  if (o.agents < 1 || o.agents > 1024) return FieldError("agents", absl::StrCat("must be 1 to 1024, got ", o.agents));
  if (o.k_star < 1 || o.k_star > 3600) return FieldError("k_star", absl::StrCat("must be 1 to 3600, got ", o.k_star));
  auto positive = [](double v, const char* field) -> absl::Status {
    if (!std::isfinite(v) || !(v > 0)) return FieldError(field, absl::StrCat("must be a positive number, got ", v));
    return absl::OkStatus();
  };
  if (!std::isfinite(o.dt) || o.dt < 0) return FieldError("dt", "must be 0 (automatic) or a positive number");
  for (auto [value, field] : {std::pair{o.t_eps, "t_eps"}, {o.k_psi, "k_psi"}, {o.k_p, "k_p"},
                              {o.imbalance_tolerance, "imbalance_tolerance"},
                              {o.speed_tolerance, "speed_tolerance"}, {o.barrier_rate, "barrier_rate"}}) {
    if (absl::Status s = positive(value, field); !s.ok()) return s;
  }
  if (!std::isfinite(o.max_time) || o.max_time < 0) return FieldError("max_time", "must be 0 (default) or positive");
  if (o.start) {
    if (o.start->rows() != o.agents) {
      return FieldError("start", absl::StrCat("has ", o.start->rows(), " positions for ", o.agents, " agents"));
    }
    for (Eigen::Index i = 0; i < o.start->rows(); ++i) {
      if (!o.start->row(i).allFinite()) return FieldError(absl::StrCat("start[", i, "]"), "is not finite");
    }
  }
  return absl::OkStatus();
}

}  // namespace

// Explicit Euler limits: agents relax at up to 2 k_p x 100 per time unit (faster ones sub-step),
// bars at up to 4 k_psi omega_max with omega the angular density of the workload in percent per
// radian. A given dt above the limit is refused; the automatic one is kDefaultDt, or half the
// limit where the density is too concentrated for that.
absl::StatusOr<double> ResolveTimeStep(const PlanOptions& o, const PushedMass& mass) {
  double omega = 0;
  for (int k = 0; k < mass.polar_bins(); ++k) omega = std::max(omega, mass.bin_mass(k));
  omega *= kWorkloadScale / mass.total() / mass.polar_bin_width();
  const double limit = std::min(1.0 / (kWorkloadScale * o.k_p), 1.0 / (2 * o.k_psi * omega));
  const double dt = o.dt > 0 ? o.dt : (kDefaultDt <= limit ? kDefaultDt : 0.5 * limit);
  if (dt > limit) {
    return FieldError("dt", absl::StrCat(dt, " is above the stability limit ", limit, " for k_p = ", o.k_p,
                                         " and k_psi = ", o.k_psi, " on this density"));
  }
  const double run = std::max(o.max_time, o.k_star * o.t_eps);
  if (run / dt > 2e7) {
    return FieldError("dt", absl::StrCat("the run would take ", run / dt,
                                         " steps (limit 2e7); raise dt or lower k_star x t_eps"));
  }
  return dt;
}

Eigen::MatrixX2d DepotPositions(double inner_radius, int n) {
  const double gap = std::min(0.05, M_PI / n);
  const double radius = std::sqrt(inner_radius);
  Eigen::MatrixX2d annulus(n, 2);
  for (int i = 0; i < n; ++i) {
    const double angle = (i - 0.5 * (n - 1)) * gap;
    annulus.row(i) << radius * std::cos(angle), radius * std::sin(angle);
  }
  return annulus;
}

namespace {

struct Start {
  Eigen::MatrixX2d world, annulus;  // in the user's agent order
};

absl::StatusOr<Start> StartPositions(const AnnulusMap& map, const PlanOptions& o) {
  Start s;
  if (o.start) {
    s.world = *o.start;
    absl::StatusOr<Eigen::MatrixX2d> a = map.ToAnnulus(s.world);
    if (!a.ok()) {
      std::string message(a.status().message());
      if (message.rfind("points[", 0) == 0) message.replace(0, 6, "start");
      return absl::InvalidArgumentError(message);
    }
    s.annulus = *a;
    return s;
  }
  s.annulus = DepotPositions(map.inner_radius(), o.agents);
  absl::StatusOr<Eigen::MatrixX2d> w = ToWorld(map, s.annulus);
  if (!w.ok()) return w.status();
  s.world = *w;
  return s;
}

}  // namespace

SectorStart SortAgents(const Eigen::MatrixX2d& annulus) {
  const int n = static_cast<int>(annulus.rows());
  std::vector<double> angle(n);
  for (int i = 0; i < n; ++i) angle[i] = WrapAngle(std::atan2(annulus(i, 1), annulus(i, 0)));
  SectorStart s;
  s.order.resize(n);
  std::iota(s.order.begin(), s.order.end(), 0);
  std::stable_sort(s.order.begin(), s.order.end(), [&](int a, int b) { return angle[a] < angle[b]; });
  s.agents.resize(n, 2);
  for (int i = 0; i < n; ++i) s.agents.row(i) = annulus.row(s.order[i]);
  s.bars.resize(n);
  if (n == 1) {
    s.bars[0] = angle[0] - M_PI;
  } else {
    for (int i = 0; i < n; ++i) {
      const double prev = i == 0 ? angle[s.order[n - 1]] - kTwoPi : angle[s.order[i - 1]];
      s.bars[i] = 0.5 * (prev + angle[s.order[i]]);
    }
  }
  // Agents at one angle would give coinciding bars: keep the order strict.
  for (int i = 1; i < n; ++i) s.bars[i] = std::max(s.bars[i], s.bars[i - 1] + 1e-9);
  return s;
}

namespace {

// The reported costs, on the fine (one node per triangle) quadrature.
void FinalCosts(CoveragePlan& plan, const CoverageModel::State& st, const std::vector<int>& owner,
                const Eigen::MatrixX2d& agents_world, const std::optional<Eigen::MatrixX2d>& agents_annulus) {
  const MassNodes& nodes = st.mass.triangle_nodes();
  plan.cost_world = WorldCost(st.paths, nodes, st.triangle_queries, owner, agents_world);
  if (agents_annulus) plan.cost_mapped = MappedCost(nodes, owner, *agents_annulus, st.mass.inner_radius());
}

// The ray at `angle` crosses mesh edges (and maybe vertices); tau^-1 is linear on each edge, so
// the crossings' world images, in order of radius, are the exact preimage of the ray.
constexpr int kEdgeBins = 1024;

int EdgeBin(double angle) {
  const int k = static_cast<int>(WrapAngle(angle) / kTwoPi * kEdgeBins);
  return std::clamp(k, 0, kEdgeBins - 1);
}

// An edge's image never crosses the inner disk, so it spans the shorter arc between its ends.
void IndexEdgesByAngle(CoverageModel::State& st) {
  const Eigen::MatrixX2d& image = st.map->AnnulusVertices();
  st.edge_bins.assign(kEdgeBins, {});
  for (size_t e = 0; e < st.edges.size(); ++e) {
    const auto [a, b] = st.edges[e];
    const double ta = std::atan2(image(a, 1), image(a, 0));
    const double span = std::remainder(std::atan2(image(b, 1), image(b, 0)) - ta, kTwoPi);
    const double from = span >= 0 ? ta : ta + span;
    const int first = EdgeBin(from);
    const int count = static_cast<int>(std::abs(span) / kTwoPi * kEdgeBins) + 2;  // both end bins
    for (int k = 0; k < std::min(count, kEdgeBins); ++k) st.edge_bins[(first + k) % kEdgeBins].push_back(static_cast<int>(e));
  }
}

Eigen::MatrixX2d BarPolyline(const CoverageModel::State& st, double angle) {
  const Eigen::MatrixX2d& image = st.map->AnnulusVertices();
  const Eigen::Vector2d u(std::cos(angle), std::sin(angle));
  std::vector<std::pair<double, Eigen::Vector2d>> hits;
  const double eps = 1e-14;
  auto add_vertex = [&](int v) {
    hits.emplace_back(image.row(v).dot(u), st.world_vertices.row(v).transpose());
  };
  for (int e : st.edge_bins[EdgeBin(angle)]) {
    const auto [a, b] = st.edges[e];
    const Eigen::Vector2d pa = image.row(a), pb = image.row(b);
    const double ca = Cross(u, pa), cb = Cross(u, pb);
    if (std::abs(ca) <= eps && pa.dot(u) > 0) add_vertex(a);
    if (std::abs(cb) <= eps && pb.dot(u) > 0) add_vertex(b);
    if ((ca < -eps && cb > eps) || (ca > eps && cb < -eps)) {
      const double t = ca / (ca - cb);
      const Eigen::Vector2d p = pa + t * (pb - pa);
      if (p.dot(u) <= 0) continue;
      hits.emplace_back(p.dot(u), ((1 - t) * st.world_vertices.row(a) + t * st.world_vertices.row(b)).transpose());
    }
  }
  std::sort(hits.begin(), hits.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<Eigen::Vector2d> points;
  double last = -1;
  for (const auto& [r, w] : hits) {
    if (r - last > 1e-12) points.push_back(w);
    last = r;
  }
  Eigen::MatrixX2d out(points.size(), 2);
  for (size_t i = 0; i < points.size(); ++i) out.row(i) = points[i].transpose();
  return out;
}

// Reorders rows from sorted (sector) order back to the user's agent order.
Eigen::MatrixX2d ToUserOrder(const Eigen::MatrixX2d& sorted, const std::vector<int>& order) {
  Eigen::MatrixX2d out(sorted.rows(), 2);
  for (size_t i = 0; i < order.size(); ++i) out.row(order[i]) = sorted.row(i);
  return out;
}

absl::Status PlanSectorial(const CoverageModel::State& st, const PlanOptions& o, const Start& start,
                           CoveragePlan& plan) {
  const AnnulusMap& map = *st.map;
  SectorParams params;
  params.k_psi = o.k_psi;
  params.k_p = o.k_p;
  params.barrier_rate = o.barrier_rate;
  params.metric = o.strategy == Strategy::kSectorialCbf ? SectorMetric::kEuclideanBarrier : SectorMetric::kLength;
  const SectorStart initial = SortAgents(start.annulus);
  SectorDynamics dynamics(st.mass, params);
  if (absl::Status s = dynamics.Reset(initial.bars, initial.agents); !s.ok()) return s;
  auto converged = [&] {
    return dynamics.last_imbalance() <= o.imbalance_tolerance && dynamics.last_speed() <= o.speed_tolerance;
  };

  // Algorithm 2: rotation k holds the bar nearest 2 pi (k-1) / K* there (the whole configuration
  // turned with it, so each rotation starts near an equitable partition) for T_eps.
  const int per_rotation = std::max(1, static_cast<int>(std::lround(o.t_eps / o.dt)));
  const MassNodes& polar = st.mass.polar_nodes();
  for (int k = 1; k <= o.k_star; ++k) {
    const double target = kTwoPi * (k - 1) / o.k_star;
    const int bar = ClosestBar(dynamics.bars(), target);
    dynamics.Rotate(std::remainder(target - dynamics.bars()[bar], kTwoPi), /*agents_too=*/true);
    dynamics.Pin(bar, target);
    for (int s = 0; s < per_rotation; ++s) {
      dynamics.Step(o.dt);
      ++plan.steps;
      if (converged()) break;
    }
    absl::StatusOr<Eigen::MatrixX2d> world = ToWorld(map, dynamics.agents());
    if (!world.ok()) return world.status();
    SearchRecord record;
    record.k = k;
    record.angle = target;
    record.cost_world = WorldCost(st.paths, polar, st.polar_queries, SectorOwners(polar, dynamics.bars()), *world);
    record.cost_mapped = dynamics.Cost();
    record.imbalance = dynamics.Imbalance();
    plan.search.push_back(record);
    if (o.progress) o.progress("search", 0.9 * k / o.k_star);
  }
  const auto best = std::min_element(plan.search.begin(), plan.search.end(),
                                     [](const SearchRecord& a, const SearchRecord& b) { return a.cost_world < b.cost_world; });
  plan.k_best = best->k;

  // The run the fleet executes: from the real start, bars turned so the chosen bar sits at the
  // chosen angle and held there, until converged (or max_time).
  if (absl::Status s = dynamics.Reset(initial.bars, initial.agents); !s.ok()) return s;
  const int bar = ClosestBar(dynamics.bars(), best->angle);
  dynamics.Rotate(std::remainder(best->angle - dynamics.bars()[bar], kTwoPi), /*agents_too=*/false);
  dynamics.Pin(bar, best->angle);
  Eigen::MatrixX2d world_sorted(initial.agents.rows(), 2);
  for (size_t i = 0; i < initial.order.size(); ++i) world_sorted.row(i) = start.world.row(initial.order[i]);
  PathRecorder recorder(st.paths, 1e-3 * st.diagonal, world_sorted);
  const double max_time = o.max_time > 0 ? o.max_time : o.k_star * o.t_eps;
  const long max_steps = std::max(1L, std::lround(max_time / o.dt));
  for (long s = 1; s <= max_steps; ++s) {
    dynamics.Step(o.dt);
    ++plan.steps;
    absl::StatusOr<Eigen::MatrixX2d> world = ToWorld(map, dynamics.agents());
    if (!world.ok()) return world.status();
    recorder.Record(*world);
    world_sorted = *world;
    if (o.progress && s % 200 == 0) o.progress("final run", 0.9 + 0.1 * s / max_steps);
    if (converged()) {
      plan.converged_at = s * o.dt;
      break;
    }
  }

  const int n = dynamics.size();
  const Eigen::VectorXd workloads = dynamics.Workloads();
  plan.workloads.resize(n);
  for (int i = 0; i < n; ++i) plan.workloads[initial.order[i]] = workloads[i];
  plan.imbalance = dynamics.Imbalance();
  for (int i = 0; i < n; ++i) {
    PlanBar b;
    b.angle = WrapAngle(dynamics.bars()[i]);
    b.agent = initial.order[i];
    b.polyline = BarPolyline(st, b.angle);
    plan.bars.push_back(std::move(b));
  }
  Eigen::MatrixX2d centroids(n, 2);
  for (int i = 0; i < n; ++i) centroids.row(i) = dynamics.Centroid(i).transpose();
  for (int i = 0; i < n; ++i) {
    // The barrier strategy's Euclidean centroid may lie in the hole: show where it is aimed at.
    const Eigen::Vector2d c = centroids.row(i).transpose();
    const double r = c.norm(), r0 = st.mass.inner_radius();
    if (r < r0) centroids.row(i) = (c * (r0 / r)).transpose();
  }
  absl::StatusOr<Eigen::MatrixX2d> centroids_world = ToWorld(map, centroids);
  if (!centroids_world.ok()) return centroids_world.status();
  plan.centroids = ToUserOrder(*centroids_world, initial.order);
  plan.positions = ToUserOrder(world_sorted, initial.order);
  std::vector<Eigen::MatrixX2d> paths = recorder.Finish();
  plan.paths.resize(n);
  plan.path_lengths.resize(n);
  for (int i = 0; i < n; ++i) {
    plan.paths[initial.order[i]] = std::move(paths[i]);
    plan.path_lengths[initial.order[i]] = recorder.lengths()[i];
  }
  plan.collisions = recorder.collisions();
  const std::vector<int> owner = SectorOwners(st.mass.triangle_nodes(), dynamics.bars());
  FinalCosts(plan, st, owner, world_sorted, dynamics.agents());
  return absl::OkStatus();
}

absl::Status PlanVoronoi(const CoverageModel::State& st, const PlanOptions& o, const Start& start, CoveragePlan& plan) {
  const AnnulusMap& map = *st.map;
  const bool mapped = o.strategy == Strategy::kVoronoiMapped;
  const double r0 = st.mass.inner_radius();
  LloydDynamics lloyd(st.mass.polar_nodes(), mapped ? LloydSpace::kAnnulus : LloydSpace::kWorld, o.k_p, r0);
  lloyd.Reset(mapped ? start.annulus : start.world);
  // Speeds in the world are measured in half bounding diagonals, the annulus radius's analogue.
  const double speed_tolerance = mapped ? o.speed_tolerance : o.speed_tolerance * 0.5 * st.diagonal;
  PathRecorder recorder(st.paths, 1e-3 * st.diagonal, start.world);
  Eigen::MatrixX2d world = start.world;
  const double max_time = o.max_time > 0 ? o.max_time : o.k_star * o.t_eps;
  const long max_steps = std::max(1L, std::lround(max_time / o.dt));
  for (long s = 1; s <= max_steps; ++s) {
    lloyd.Step(o.dt);
    ++plan.steps;
    if (mapped) {
      absl::StatusOr<Eigen::MatrixX2d> w = ToWorld(map, lloyd.agents());
      if (!w.ok()) return w.status();
      world = *w;
    } else {
      world = lloyd.agents();
    }
    recorder.Record(world);
    if (o.progress && s % 200 == 0) o.progress("lloyd", static_cast<double>(s) / max_steps);
    if (lloyd.last_speed() <= speed_tolerance) {
      plan.converged_at = s * o.dt;
      break;
    }
  }
  plan.workloads = lloyd.Workloads();
  plan.imbalance = (plan.workloads.maxCoeff() - plan.workloads.minCoeff()) / plan.workloads.mean();
  plan.positions = world;
  if (mapped) {
    Eigen::MatrixX2d c = lloyd.Centroids();
    for (Eigen::Index i = 0; i < c.rows(); ++i) {
      const double r = c.row(i).norm();
      if (r < r0) c.row(i) *= r0 / r;
      if (r > 1) c.row(i) /= r;
    }
    absl::StatusOr<Eigen::MatrixX2d> cw = ToWorld(map, c);
    if (!cw.ok()) return cw.status();
    plan.centroids = *cw;
  } else {
    plan.centroids = lloyd.Centroids();
  }
  plan.paths = recorder.Finish();
  plan.path_lengths = recorder.lengths();
  plan.collisions = recorder.collisions();
  const MassNodes& nodes = st.mass.triangle_nodes();
  std::optional<Eigen::MatrixX2d> annulus;
  if (mapped) {
    annulus = lloyd.agents();
  } else if (absl::StatusOr<Eigen::MatrixX2d> a = map.ToAnnulus(world); a.ok()) {
    annulus = *a;  // agents that ended in the obstacle have no image in Xi: no mapped cost then
  }
  const std::vector<int> owner = NearestOwners(mapped ? nodes.annulus : nodes.world, lloyd.agents());
  FinalCosts(plan, st, owner, world, annulus);
  return absl::OkStatus();
}

}  // namespace

const char* StrategyName(Strategy strategy) {
  switch (strategy) {
    case Strategy::kSectorial: return "sectorial";
    case Strategy::kSectorialCbf: return "sectorial-cbf";
    case Strategy::kVoronoiMapped: return "voronoi-mapped";
    case Strategy::kVoronoi: return "voronoi";
  }
  return "?";
}

absl::StatusOr<Strategy> ParseStrategy(std::string_view name) {
  for (Strategy s : {Strategy::kSectorial, Strategy::kSectorialCbf, Strategy::kVoronoiMapped, Strategy::kVoronoi}) {
    if (name == StrategyName(s)) return s;
  }
  return FieldError("strategy", absl::StrCat("unknown strategy \"", std::string(name),
                                             "\" (expected sectorial, sectorial-cbf, voronoi-mapped or voronoi)"));
}

CoverageModel::CoverageModel(std::unique_ptr<State> state) : state_(std::move(state)) {}
CoverageModel::CoverageModel(CoverageModel&&) noexcept = default;
CoverageModel& CoverageModel::operator=(CoverageModel&&) noexcept = default;
CoverageModel::~CoverageModel() = default;

const AnnulusMap& CoverageModel::map() const { return *state_->map; }
const PushedMass& CoverageModel::mass() const { return state_->mass; }
const PolygonPaths& CoverageModel::paths() const { return state_->paths; }
const Region& CoverageModel::domain() const { return state_->domain; }
Eigen::MatrixX2d CoverageModel::BarPolyline(double angle) const { return covplan::BarPolyline(*state_, angle); }

absl::StatusOr<CoverageModel> CoverageModel::Create(std::shared_ptr<const AnnulusMap> map, const Region& domain,
                                                    const Density& density, const PushedMassOptions& options) {
  if (!map) return absl::InvalidArgumentError("map: missing");
  const TriMesh world = map->WorldMesh();
  absl::StatusOr<Eigen::VectorXd> masses = density.TriangleMasses(world);
  if (!masses.ok()) return masses.status();
  absl::StatusOr<PushedMass> mass = PushedMass::Build(map->AnnulusMesh(), world.V, *masses, map->inner_radius(), options);
  if (!mass.ok()) return mass.status();
  auto state = std::make_unique<State>(std::move(map), domain, std::move(*mass));
  state->world_vertices = world.V;
  state->diagonal = BoundingDiagonal(domain.outer);
  for (Eigen::Index f = 0; f < world.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = world.F(f, k), b = world.F(f, (k + 1) % 3);
      state->edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(state->edges.begin(), state->edges.end());
  state->edges.erase(std::unique(state->edges.begin(), state->edges.end()), state->edges.end());
  IndexEdgesByAngle(*state);
  auto queries_of = [&](const MassNodes& nodes) {
    std::vector<PolygonPaths::Query> queries;
    queries.reserve(nodes.world.rows());
    for (Eigen::Index j = 0; j < nodes.world.rows(); ++j) queries.push_back(state->paths.MakeQuery(nodes.world.row(j)));
    return queries;
  };
  state->polar_queries = queries_of(state->mass.polar_nodes());
  state->triangle_queries = queries_of(state->mass.triangle_nodes());
  return CoverageModel(std::move(state));
}

absl::StatusOr<CoverageModel> CoverageModel::Create(std::shared_ptr<const AnnulusMap> map, const Density& density,
                                                    const PushedMassOptions& options) {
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
  absl::StatusOr<Region> domain = MakeRegion({ring(topology->outer_loop), ring(topology->inner_loop)});
  if (!domain.ok()) return domain.status();
  return Create(std::move(map), *domain, density, options);
}

absl::StatusOr<CoveragePlan> PlanCoverage(const CoverageModel& model, const PlanOptions& options) {
  const Clock::time_point begin = Clock::now();
  if (absl::Status s = ValidateOptions(options); !s.ok()) return s;
  const CoverageModel::State& st = *model.state_;
  absl::StatusOr<double> dt = ResolveTimeStep(options, st.mass);
  if (!dt.ok()) return dt.status();
  PlanOptions resolved = options;
  resolved.dt = *dt;
  absl::StatusOr<Start> start = StartPositions(*st.map, resolved);
  if (!start.ok()) return start.status();
  CoveragePlan plan;
  plan.strategy = options.strategy;
  plan.agents = options.agents;
  plan.total_mass = st.mass.total();
  plan.dt = resolved.dt;
  const bool sectorial = options.strategy == Strategy::kSectorial || options.strategy == Strategy::kSectorialCbf;
  absl::Status status = sectorial ? PlanSectorial(st, resolved, *start, plan) : PlanVoronoi(st, resolved, *start, plan);
  if (!status.ok()) return status;
  plan.seconds = std::chrono::duration<double>(Clock::now() - begin).count();
  return plan;
}

}  // namespace covplan
