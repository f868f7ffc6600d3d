#include "covplan/conformal/annulus_map.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <limits>
#include <queue>

#include <Eigen/LU>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "conformal/map_state.h"
#include "conformal/narrow_parts.h"
#include "covplan/conformal/cotan_laplacian.h"

namespace covplan {
namespace {

// How far (annulus units) a point may lie from a face that holds it: rounding, not a sagitta.
constexpr double kHoldTolerance = 1e-12;

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Records the wall time of each stage (a stage run twice, as for a region with narrow parts,
// adds up) and reports progress, which may cancel the build. Fractions are of the current range.
class StageTimer {
 public:
  StageTimer(MapStats& stats, const MapOptions& options)
      : stats_(stats), progress_(options.progress), start_(Clock::now()), last_(start_) {}

  void SetRange(double lo, double hi) { lo_ = lo, hi_ = hi; }

  absl::Status Finish(const std::string& stage, double fraction) {
    const double seconds = SecondsSince(last_);
    auto it = std::find_if(stats_.stages.begin(), stats_.stages.end(), [&](const auto& e) { return e.first == stage; });
    if (it == stats_.stages.end()) {
      stats_.stages.emplace_back(stage, seconds);
    } else {
      it->second += seconds;
    }
    last_ = Clock::now();
    stats_.seconds = SecondsSince(start_);
    if (progress_ && !progress_(stage, lo_ + (hi_ - lo_) * fraction)) {
      return absl::CancelledError(absl::StrCat("map build cancelled after stage ", stage));
    }
    return absl::OkStatus();
  }

 private:
  MapStats& stats_;
  std::function<bool(std::string_view, double)> progress_;
  Clock::time_point start_, last_;
  double lo_ = 0, hi_ = 1;
};

// Shortest mesh path (Dijkstra on edge lengths) from any vertex labelled `from` (the centre
// obstacle's by default) to the outer boundary, or for a further obstacle to the outer boundary
// or the centre obstacle, whichever is nearer, through no vertex of another further obstacle:
// returns p0 (on the obstacle), ..., pk (on the other boundary), or an empty path when there is
// none.
std::vector<int> ShortestCut(const TriMesh& mesh, const std::vector<int>& label, const VertexFaces& vf,
                             int from = kInner) {
  const int nv = static_cast<int>(mesh.V.rows());
  std::vector<double> dist(nv, std::numeric_limits<double>::infinity());
  std::vector<int> parent(nv, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  for (int v = 0; v < nv; ++v) {
    if (label[v] == from) {
      dist[v] = 0;
      queue.emplace(0.0, v);
    }
  }
  int end = -1;
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > dist[v]) continue;
    if (label[v] == kOuter || (from != kInner && label[v] == kInner)) {
      end = v;
      break;
    }
    for (int i = vf.start[v]; i < vf.start[v + 1]; ++i) {
      const int f = vf.faces[i];
      for (int k = 0; k < 3; ++k) {
        const int w = mesh.F(f, k);
        if (IsSlitLabel(label[w])) continue;  // the cut goes between the further obstacles
        const double nd = d + (mesh.V.row(w) - mesh.V.row(v)).norm();
        if (nd < dist[w]) {
          dist[w] = nd;
          parent[w] = v;
          queue.emplace(nd, w);
        }
      }
    }
  }
  std::vector<int> path;
  for (int v = end; v >= 0; v = parent[v]) path.push_back(v);
  std::reverse(path.begin(), path.end());
  return path;
}

// Marks the face corners that lie on the left of the directed cut p0 -> pk with shift -1, so that
// y on those corners is y(vertex) - 1: y then increases counter-clockwise around the obstacle.
Eigen::Matrix<int8_t, Eigen::Dynamic, 3> CutShifts(const TriMesh& mesh, const std::vector<int>& path,
                                                   const VertexFaces& vf) {
  const Eigen::MatrixX3i& F = mesh.F;
  Eigen::Matrix<int8_t, Eigen::Dynamic, 3> shift = Eigen::Matrix<int8_t, Eigen::Dynamic, 3>::Zero(F.rows(), 3);
  auto next_of = [&](int f, int v) { return F(f, (CornerOf(F, f, v) + 1) % 3); };
  auto prev_of = [&](int f, int v) { return F(f, (CornerOf(F, f, v) + 2) % 3); };
  auto find_face = [&](int v, auto&& pred) {
    for (int i = vf.start[v]; i < vf.start[v + 1]; ++i)
      if (pred(vf.faces[i])) return vf.faces[i];
    return -1;
  };
  const int k = static_cast<int>(path.size()) - 1;
  for (int j = 0; j <= k; ++j) {
    const int v = path[j];
    const int degree = vf.start[v + 1] - vf.start[v];
    if (j < k) {
      // Counter-clockwise about v from the outgoing cut edge to the incoming one (or the boundary).
      int f = find_face(v, [&](int g) { return next_of(g, v) == path[j + 1]; });
      for (int steps = 0; f >= 0 && steps < degree; ++steps) {
        shift(f, CornerOf(F, f, v)) = -1;
        const int c = prev_of(f, v);
        if (j > 0 && c == path[j - 1]) break;
        f = find_face(v, [&](int g) { return next_of(g, v) == c; });
      }
    } else {
      // Clockwise about the outer end from the last cut edge to the boundary.
      int f = find_face(v, [&](int g) { return prev_of(g, v) == path[j - 1]; });
      for (int steps = 0; f >= 0 && steps < degree; ++steps) {
        shift(f, CornerOf(F, f, v)) = -1;
        const int a = next_of(f, v);
        f = find_face(v, [&](int g) { return prev_of(g, v) == a; });
      }
    }
  }
  return shift;
}

using CutShift = Eigen::Matrix<int8_t, Eigen::Dynamic, 3>;

struct ConjugateResult {
  Eigen::VectorXd y;  // per vertex, right side of the cut
  double energy = 0;  // E2
  // Per further obstacle k, for the field y_k + shift_k of least energy with a unit jump across
  // k's own cut: its energy E_kk and its cross energy E_k0 with the main field (SlitRadiusBracket).
  std::vector<double> slit_energy, slit_cross;
  absl::Status status;
};

// The conjugate problem: minimise the Dirichlet energy of y + shift over y (one vertex pinned);
// then the same for each further obstacle's cut (`slit_cuts`, shifts made a few at a time so that
// 64 obstacles on a large mesh hold 8 columns, not 64), on the same factorisation.
ConjugateResult SolveConjugate(const Eigen::SparseMatrix<double>& K, const CotanWeights& w, const TriMesh& mesh,
                               const CutShift& shift, int pinned, const std::vector<std::vector<int>>& slit_cuts,
                               const VertexFaces& vf) {
  const Eigen::MatrixX3i& F = mesh.F;
  const int nv = static_cast<int>(K.rows());
  std::vector<char> keep(nv, 1);
  keep[pinned] = 0;
  std::vector<int> index;
  const Eigen::SparseMatrix<double> A = Restrict(K, keep, index);
  auto add_rhs = [&](const CutShift& s, Eigen::MatrixXd& rhs, Eigen::Index col) {
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      if (s.row(f).isZero()) continue;
      for (int k = 0; k < 3; ++k) {
        const int ca = (k + 1) % 3, cb = (k + 2) % 3;
        const double ds = s(f, ca) - s(f, cb);
        // d/dy of w (y_a + s_a - y_b - s_b)^2 contributes 2 w ds at a and -2 w ds at b; halved.
        if (index[F(f, ca)] >= 0) rhs(index[F(f, ca)], col) -= w(f, k) * ds;
        if (index[F(f, cb)] >= 0) rhs(index[F(f, cb)], col) += w(f, k) * ds;
      }
    }
  };
  auto full = [&](const Eigen::MatrixXd& sol, Eigen::Index col) {
    Eigen::VectorXd y = Eigen::VectorXd::Zero(nv);
    for (int v = 0; v < nv; ++v)
      if (index[v] >= 0) y[v] = sol(index[v], col);
    return y;
  };
  // The energy form of the fields y_a + s_a and y_b + s_b.
  auto form = [&](const Eigen::VectorXd& ya, const CutShift& sa, const Eigen::VectorXd& yb, const CutShift& sb) {
    double e = 0;
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const int ca = (k + 1) % 3, cb = (k + 2) % 3;
        const double da = ya[F(f, ca)] + sa(f, ca) - ya[F(f, cb)] - sa(f, cb);
        const double db = yb[F(f, ca)] + sb(f, ca) - yb[F(f, cb)] - sb(f, cb);
        e += w(f, k) * da * db;
      }
    }
    return e;
  };
  ConjugateResult result;
  absl::StatusOr<SparseCholesky> chol = SparseCholesky::Factorize(A);
  if (!chol.ok()) {
    result.status = chol.status();
    return result;
  }
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(nv - 1, 1);
  add_rhs(shift, rhs, 0);
  result.y = full(chol->Solve(rhs), 0);
  result.energy = form(result.y, shift, result.y, shift);
  constexpr int kColumns = 8;
  for (size_t first = 0; first < slit_cuts.size(); first += kColumns) {
    const size_t n = std::min<size_t>(kColumns, slit_cuts.size() - first);
    std::vector<CutShift> shifts;
    Eigen::MatrixXd block = Eigen::MatrixXd::Zero(nv - 1, static_cast<Eigen::Index>(n));
    for (size_t j = 0; j < n; ++j) {
      const std::vector<int>& cut = slit_cuts[first + j];
      shifts.push_back(cut.size() >= 2 ? CutShifts(mesh, cut, vf) : CutShift::Zero(F.rows(), 3));
      add_rhs(shifts.back(), block, static_cast<Eigen::Index>(j));
    }
    const Eigen::MatrixXd sol = chol->Solve(block);
    for (size_t j = 0; j < n; ++j) {
      const Eigen::VectorXd yk = full(sol, static_cast<Eigen::Index>(j));
      result.slit_energy.push_back(form(yk, shifts[j], yk, shifts[j]));
      result.slit_cross.push_back(form(yk, shifts[j], result.y, shift));
    }
  }
  return result;
}

// Twice the signed area of the triangle (a, b, c) of the points P (#P x 2).
double TwiceArea(const Eigen::MatrixX2d& P, int a, int b, int c) {
  const Eigen::Vector2d p = P.row(a), q = P.row(b), r = P.row(c);
  return (q - p).x() * (r - p).y() - (q - p).y() * (r - p).x();
}

double ImageArea(const Eigen::MatrixX2d& W, const Eigen::MatrixX3i& F, int f) {
  return TwiceArea(W, F(f, 0), F(f, 1), F(f, 2));
}

// A vertex of a further obstacle with only two triangles cannot be a slit's tip: about a tip the
// image turns a full circle (the map folds there), more than two triangles of under a half turn
// each can cover. Each such vertex's two triangles are split at their centroids (four then).
// Returns the number of triangles split.
int SplitSlitFans(TriMesh& mesh, AnnulusTopology& topology) {
  const int nv = static_cast<int>(mesh.V.rows());
  const VertexFaces vf(mesh.F, nv);
  std::vector<int> targets;
  for (int v = 0; v < nv; ++v) {
    if (IsSlitLabel(topology.boundary_label[v]) && vf.start[v + 1] - vf.start[v] == 2) {
      for (int i = vf.start[v]; i < vf.start[v + 1]; ++i) targets.push_back(vf.faces[i]);
    }
  }
  std::sort(targets.begin(), targets.end());
  targets.erase(std::unique(targets.begin(), targets.end()), targets.end());
  if (targets.empty()) return 0;
  const int nf = static_cast<int>(mesh.F.rows()), n = static_cast<int>(targets.size());
  mesh.V.conservativeResize(nv + n, 2);
  mesh.F.conservativeResize(nf + 2 * n, 3);
  for (int i = 0; i < n; ++i) {
    const int f = targets[i], m = nv + i;
    const Eigen::Vector3i t = mesh.F.row(f).transpose();
    mesh.V.row(m) = (mesh.V.row(t[0]) + mesh.V.row(t[1]) + mesh.V.row(t[2])) / 3.0;
    mesh.F.row(f) << t[0], t[1], m;
    mesh.F.row(nf + 2 * i) << t[1], t[2], m;
    mesh.F.row(nf + 2 * i + 1) << t[2], t[0], m;
    topology.boundary_label.push_back(kInterior);
  }
  return n;
}

// About a slit's tip the map is w ~ (z - z_tip)^2: the normal to the obstacle at the tip goes to
// the circle beyond the tip, and a point on either side of that normal to its own side of the
// slit. So a triangle with an obstacle edge on one side of the normal and its apex on the other
// flips even under the exact map (Im (z^2) changes sign across the normal): the mesh, not the
// solve, is at fault. Its edge to the apex is flipped where the quad it spans is convex and the
// two new triangles are positive in the world and in the image (the vertex images stay: the
// interpolant between them changes). Faces the cut crosses are left alone (their corners carry
// its shift). Returns the number of edges flipped.
int FlipEdgesAtSlitTips(TriMesh& mesh, const std::vector<int>& label,
                        const Eigen::Matrix<int8_t, Eigen::Dynamic, 3>& cut_shift, const Eigen::MatrixX2d& W) {
  Eigen::MatrixX3i& F = mesh.F;
  int flips = 0;
  // Passes over the faces with one neighbour table each: a flip rewrites its two faces, so within a
  // pass a face already rewritten is left for the next (the table still holds between the others).
  bool changed = true;
  for (int pass = 0; changed && pass < 8; ++pass) {
    changed = false;
    absl::StatusOr<Eigen::MatrixX3i> nbr = FaceNeighbors(F);
    if (!nbr.ok()) return flips;
    std::vector<char> rewritten(F.rows(), 0);
    for (int f = 0; f < static_cast<int>(F.rows()); ++f) {
      if (rewritten[f] || ImageArea(W, F, f) > 0 || !cut_shift.row(f).isZero()) continue;
      bool by_slit = false;
      for (int k = 0; k < 3; ++k) by_slit = by_slit || IsSlitLabel(label[F(f, k)]);
      if (!by_slit) continue;
      // Each of its edges with a triangle across it.
      for (int e = 0; e < 3; ++e) {
        const int g = (*nbr)(f, e);
        if (g < 0 || rewritten[g] || !cut_shift.row(g).isZero()) continue;
        const int p = F(f, e), q = F(f, (e + 1) % 3), o = F(f, (e + 2) % 3);  // edge p -> q, o across
        int d = -1;
        for (int j = 0; j < 3; ++j) {
          if (F(g, j) != p && F(g, j) != q) d = F(g, j);
        }
        // New faces (o, p, d) and (o, d, q), counter-clockwise as f and g were.
        auto positive = [&](int x, int y, int z) {
          return TwiceArea(mesh.V, x, y, z) > 0 && TwiceArea(W, x, y, z) > 0;
        };
        if (d < 0 || !positive(o, p, d) || !positive(o, d, q)) continue;
        F.row(f) << o, p, d;
        F.row(g) << o, d, q;
        rewritten[f] = rewritten[g] = 1;
        ++flips;
        changed = true;
        break;
      }
    }
  }
  return flips;
}

// A slit's ends are where the map folds the obstacle's boundary (dw/dz = 0: the flux through the
// boundary changes sign there, so u is flat to second order), and the P1 solution can put a
// vertex next to a tip on the wrong side of the slit's circle by a small fraction of an edge: its
// triangle with a slit edge flips. Such a vertex is mirrored in the circle (w -> r^2 / conj(w),
// the reflection that keeps the map conformal to first order) where that leaves fewer flipped
// triangles around it, else moved to its neighbours' average.
int RepairSlitTips(const TriMesh& mesh, const std::vector<int>& label, const VertexFaces& vf, Eigen::MatrixX2d& W) {
  int moved = 0;
  const Eigen::MatrixX3i& F = mesh.F;
  auto flipped_around = [&](int v) {
    int n = 0;
    for (int i = vf.start[v]; i < vf.start[v + 1]; ++i) n += ImageArea(W, F, vf.faces[i]) <= 0;
    return n;
  };
  for (int pass = 0; pass < 3; ++pass) {
    bool changed = false;
    for (int f = 0; f < static_cast<int>(F.rows()); ++f) {
      if (ImageArea(W, F, f) > 0) continue;
      int slit_vertex = -1;
      for (int k = 0; k < 3; ++k) {
        if (IsSlitLabel(label[F(f, k)])) slit_vertex = F(f, k);
      }
      if (slit_vertex < 0) continue;
      for (int k = 0; k < 3; ++k) {
        const int c = F(f, k);
        if (label[c] != kInterior) continue;
        const double r = W.row(slit_vertex).norm(), rc = W.row(c).norm();
        if (!(rc > 0)) continue;
        const Eigen::RowVector2d before = W.row(c);
        // Where it may go: its mirror image, its neighbours' average (untangling), and a small
        // polar grid about it, nearest first.
        Eigen::RowVector2d average = Eigen::RowVector2d::Zero();
        int neighbours = 0;
        for (int i = vf.start[c]; i < vf.start[c + 1]; ++i) {
          for (int j = 0; j < 3; ++j) {
            if (F(vf.faces[i], j) != c) average += W.row(F(vf.faces[i], j)), ++neighbours;
          }
        }
        average /= std::max(neighbours, 1);
        std::vector<Eigen::RowVector2d> candidates = {before * (r * r / (rc * rc)), average, 0.5 * (before + average)};
        const double step = 0.25 * (average - before).norm() + 0.25 * std::abs(r - rc);
        const Eigen::RowVector2d radial = before / rc, tangent(-radial.y(), radial.x());
        for (int i = -3; i <= 3; ++i) {
          for (int j = -3; j <= 3; ++j) {
            if (i != 0 || j != 0) candidates.push_back(before + step * (i * radial + j * tangent));
          }
        }
        int best_flips = flipped_around(c);
        Eigen::RowVector2d best = before;
        for (const Eigen::RowVector2d& candidate : candidates) {
          W.row(c) = candidate;
          const int now = flipped_around(c);
          if (now < best_flips) best_flips = now, best = candidate, changed = true, ++moved;
          if (now == 0) break;
        }
        W.row(c) = best;
      }
    }
    if (!changed) break;
  }
  return moved;
}

Eigen::MatrixX2d RollIntoAnnulus(const Eigen::VectorXd& x, const Eigen::VectorXd& y, double L) {
  Eigen::MatrixX2d W(x.size(), 2);
  for (Eigen::Index v = 0; v < x.size(); ++v) {
    const double r = std::exp(2 * M_PI * (x[v] - L));
    W(v, 0) = r * std::cos(2 * M_PI * y[v]);
    W(v, 1) = r * std::sin(2 * M_PI * y[v]);
  }
  return W;
}

double TotalSignedArea(const Eigen::MatrixX2d& W, const Eigen::MatrixX3i& F) {
  double twice = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector2d a = W.row(F(f, 0)), b = W.row(F(f, 1)), c = W.row(F(f, 2));
    twice += (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
  }
  return 0.5 * twice;
}

// centre: the ring of the centre obstacle, canonical coordinates (null: the largest hole).
absl::StatusOr<AnnulusMap> BuildFromCanonicalMesh(TriMesh mesh, const Similarity& frame, StageTimer& timer,
                                                  std::unique_ptr<AnnulusMap::State> state, const Ring* centre);

}  // namespace

void AnnulusMap::State::BuildIndexes() {
  inner_radius = std::exp(-2 * M_PI * stats.modulus.value);
  source_locator = PointLocator(mesh.V, mesh.F);
  // Only the chart's faces: a narrow part's images are slivers along its mouth's arc.
  annulus_locator = PointLocator(annulus, mesh.F.topRows(main_faces));
  // Boundary edges of the image are chords of the circles: points of Xi between a chord and its
  // arc are snapped onto the chord's triangle. The gap is at most the largest sagitta.
  double sagitta = 0;
  for (Eigen::Index f = 0; f < main_faces; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.F(f, k), b = mesh.F(f, (k + 1) % 3);
      if (boundary_label[a] == kInterior || boundary_label[a] != boundary_label[b]) continue;
      const double r = boundary_label[a] == kInner   ? inner_radius
                       : boundary_label[a] == kOuter ? 1.0
                                                     : slits[boundary_label[a] - kFirstSlit].radius;
      const double half = 0.5 * (annulus.row(a) - annulus.row(b)).norm();
      sagitta = std::max(sagitta, r - std::sqrt(std::max(0.0, r * r - half * half)));
    }
  }
  annulus_tolerance = 2 * sagitta + 1e-9;
}

AnnulusMap::AnnulusMap(std::unique_ptr<State> state) : state_(std::move(state)) {}
AnnulusMap AnnulusMap::FromState(std::unique_ptr<State> state) { return AnnulusMap(std::move(state)); }
AnnulusMap::AnnulusMap(AnnulusMap&&) noexcept = default;
AnnulusMap& AnnulusMap::operator=(AnnulusMap&&) noexcept = default;
AnnulusMap::~AnnulusMap() = default;

absl::StatusOr<AnnulusMap> AnnulusMap::Build(const Region& region, const MapOptions& options) {
  auto state = std::make_unique<State>();
  StageTimer timer(state->stats, options);
  const Similarity frame = CanonicalFrame(region);
  const Region snapped = ToCanonical(region, frame);
  std::vector<const Ring*> source = {&snapped.outer, &snapped.hole};
  for (const Ring& r : snapped.other_holes) source.push_back(&r);
  std::vector<std::vector<Eigen::Vector2d>> rings(source.size());
  for (size_t r = 0; r < source.size(); ++r) {
    for (Eigen::Index i = 0; i < source[r]->rows(); ++i) rings[r].push_back(source[r]->row(i).transpose());
  }
  absl::StatusOr<Region> canonical = MakeRegion(rings);
  if (!canonical.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("region has features smaller than 1e-12 of its size: ", canonical.status().message()));
  }
  if (absl::Status s = timer.Finish("canonicalize", 0.01); !s.ok()) return s;
  // Its errors in the site's metres.
  absl::StatusOr<TriMesh> mesh = MeshRegion(*canonical, options.mesh, frame);
  if (!mesh.ok()) return mesh.status();
  if (absl::Status s = timer.Finish("mesh", 0.3); !s.ok()) return s;
  // The region's centre obstacle, whatever the canonical frame's rounding does to the areas.
  absl::StatusOr<AnnulusMap> map =
      BuildFromCanonicalMesh(*std::move(mesh), frame, timer, std::move(state), &snapped.hole);
  if (!map.ok() || map->state_->slits.empty()) return map;
  // Each slit's obstacle: the further obstacle its loop lies on (the mesh orders its loops in the
  // canonical frame, the region its obstacles in the world).
  State& built = *map->state_;
  for (Slit& slit : built.slits) {
    const int label = SlitLabel(static_cast<int>(&slit - built.slits.data()));
    int v = 0;
    while (built.boundary_label[v] != label) ++v;
    const Eigen::Vector2d p = built.mesh.V.row(v).transpose();
    double best = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < snapped.other_holes.size(); ++j) {
      const double d = DistanceToRing(snapped.other_holes[j], p);
      if (d < best) best = d, slit.obstacle = static_cast<int>(j) + 1;
    }
  }
  return map;
}

absl::StatusOr<AnnulusMap> AnnulusMap::Build(const TriMesh& mesh, const MapOptions& options) {
  auto state = std::make_unique<State>();
  StageTimer timer(state->stats, options);
  if (mesh.V.rows() < 3) return absl::InvalidArgumentError("mesh has fewer than 3 vertices");
  if (!mesh.V.allFinite()) return absl::InvalidArgumentError("mesh has a non-finite vertex coordinate");
  const Similarity frame = NormalizingFrame(mesh.V);
  TriMesh canonical{frame.ApplyRows(mesh.V), mesh.F};
  if (absl::Status s = timer.Finish("canonicalize", 0.01); !s.ok()) return s;
  return BuildFromCanonicalMesh(std::move(canonical), frame, timer, std::move(state), nullptr);
}

namespace {

// x reduced to [0, 1).
double WrapTurn(double x) { return x - std::floor(x); }

double DistanceToSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

// The passage's width at a part's mouth: the distance from each end of the mouth to the wall
// (the part's chain) at the other end, the nearer. The mouth runs along mesh edges, so on a coarse
// mesh its ends can sit an edge apart along the passage and their own distance overstates the
// width (6.7 m for a 6 m driveway at 3000 vertices).
double MouthWidth(const TriMesh& mesh, const NarrowCut& cut) {
  const Eigen::Vector2d a = mesh.V.row(cut.mouth.front()), b = mesh.V.row(cut.mouth.back());
  double width = (a - b).norm();
  // The chain runs from one end of the mouth through the part to the other: its first edges are
  // the wall at one end, its last the wall at the other. Half the chain at most on each side.
  const size_t n = cut.chain.size();
  auto to_wall = [&](const Eigen::Vector2d& p, bool from_front) {
    double best = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i + 1 < n && i < n / 2; ++i) {
      const int u = from_front ? cut.chain[i] : cut.chain[n - 1 - i];
      const int w = from_front ? cut.chain[i + 1] : cut.chain[n - 2 - i];
      best = std::min(best, DistanceToSegment(p, mesh.V.row(u).transpose(), mesh.V.row(w).transpose()));
    }
    return best;
  };
  const bool front_at_a = cut.chain.front() == cut.mouth.front();
  width = std::min(width, to_wall(a, /*from_front=*/!front_at_a));
  width = std::min(width, to_wall(b, /*from_front=*/front_at_a));
  return width;
}

// The longest shortest path (mesh edges) from `sources` to a vertex of `faces`.
double FarthestFrom(const TriMesh& mesh, const std::vector<int>& faces, const std::vector<int>& sources) {
  std::vector<std::vector<std::pair<int, double>>> adjacent(mesh.V.rows());
  for (int f : faces) {
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.F(f, k), b = mesh.F(f, (k + 1) % 3);
      const double d = (mesh.V.row(a) - mesh.V.row(b)).norm();
      adjacent[a].emplace_back(b, d);
      adjacent[b].emplace_back(a, d);
    }
  }
  std::vector<double> dist(mesh.V.rows(), std::numeric_limits<double>::infinity());
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  for (int v : sources) {
    dist[v] = 0;
    queue.emplace(0.0, v);
  }
  double farthest = 0;
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > dist[v]) continue;
    farthest = std::max(farthest, d);
    for (const auto& [w, len] : adjacent[v]) {
      if (d + len < dist[w]) {
        dist[w] = d + len;
        queue.emplace(dist[w], w);
      }
    }
  }
  return farthest;
}

// One conformal chart: the pipeline of the header on a mesh of annulus topology, in canonical
// coordinates.
struct Chart {
  TriMesh mesh;  // after ear splitting
  AnnulusTopology topology;
  int split_triangles = 0, cut_length = 0;
  Eigen::MatrixX2d annulus;
  Eigen::VectorXd rect_x, rect_y;
  Eigen::Matrix<int8_t, Eigen::Dynamic, 3> cut_shift;
  ModulusEstimate modulus;
  DistortionStats before_correction, distortion;
  std::vector<Slit> slits;
  std::unique_ptr<SparseCholesky> harmonic;
};

struct SlitRadiusBracket {
  double lower = 0, upper = 1;
};

// A certified bracket of further obstacle k's slit radius r_k = exp(2 pi L (u_k - 1)), from the
// discrete solutions only (u_h the harmonic measure, z_h the potential of a unit charge on k, both
// Galerkin in the same conforming space V0 of functions 0 on the centre obstacle and the fence and
// constant on each further obstacle):
//   |u_k - u_h,k| = |a(u - u_h, z - z_h)| <= |u - u_h| |z - z_h|  (Galerkin orthogonality),
//   |u - u_h|^2 = E1 - C <= E1 - 1 / E2                            (C = 1/L* >= 1/E2),
//   |z - z_h|^2 = a(z, z) - z_h,k <= E* - z_h,k                     (a(z_h, z_h) = z_h,k),
// where a(z, z) <= E* by the complementary principle: the rotated gradient of any field with a
// unit jump round k (across k's own cut), none round the other further obstacles and any jump
// alpha round the centre one carries unit flux out of k; E* = E_kk - E_k0^2 / E2 is the least
// such energy over alpha, combining k's conjugate field with the main one (jump 1 round the
// centre, energy E2). With L* in [1/E1, E2] and u_k in u_h,k -/+ delta, r_k falls as L* grows.
SlitRadiusBracket BracketSlitRadius(const ModulusEstimate& modulus, double e1, double u_k, double z_k, bool has_cut,
                                    double e2, double e_kk, double e_k0) {
  SlitRadiusBracket out;
  if (!has_cut || !(e2 > 0) || !(z_k > 0)) return out;  // nothing certified: (0, 1)
  const double u_error = std::max(0.0, e1 - 1.0 / e2);
  const double z_error = std::max(0.0, e_kk - e_k0 * e_k0 / e2 - z_k);
  const double delta = std::sqrt(u_error * z_error);
  const double u_lo = std::max(0.0, u_k - delta), u_hi = std::min(1.0, u_k + delta);
  out.lower = std::exp(2 * M_PI * modulus.upper * (u_lo - 1));
  out.upper = std::exp(2 * M_PI * modulus.lower * (u_hi - 1));
  return out;
}

// A^-1 b for A the leading n x n block of M = [[A, B], [B^T, C]] (C of the m = rows - n further
// obstacles' floating potentials), through M's factorisation: M [x; y] = [b; 0] gives
// x = A^-1 (b - B y), and M [X; Y] = [B; 0] gives X = A^-1 B (I - Y), so
// A^-1 b = x + X (I - Y)^-1 y, where X (I - Y)^-1 y is the top of M^-1 [B (I - Y)^-1 y; 0].
// I - Y = S^-1 C with S = C - B^T A^-1 B, both positive definite, so it is invertible.
// m + 4 back-substitutions in all (B's columns 8 at a time), where a factorisation of A would
// cost as much as M's again.
Eigen::MatrixXd InteriorBlockSolve(const SparseCholesky& chol, const Eigen::SparseMatrix<double>& M, int n,
                                   const Eigen::MatrixXd& b) {
  const int total = static_cast<int>(M.rows()), m = total - n;
  Eigen::MatrixXd padded = Eigen::MatrixXd::Zero(total, b.cols());
  padded.topRows(n) = b;
  const Eigen::MatrixXd z = chol.Solve(padded);
  // B's column j: M's column n + j above row n (M is stored whole).
  auto add_column = [&](int j, Eigen::Ref<Eigen::VectorXd> out, double scale) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(M, n + j); it; ++it) {
      if (it.row() < n) out[it.row()] += scale * it.value();
    }
  };
  Eigen::MatrixXd Y(m, m);
  constexpr int kColumns = 8;
  for (int first = 0; first < m; first += kColumns) {
    const int k = std::min(kColumns, m - first);
    Eigen::MatrixXd columns = Eigen::MatrixXd::Zero(total, k);
    for (int j = 0; j < k; ++j) add_column(first + j, columns.col(j), 1.0);
    Y.middleCols(first, k) = chol.Solve(columns).bottomRows(m);
  }
  const Eigen::MatrixXd c = (Eigen::MatrixXd::Identity(m, m) - Y).fullPivLu().solve(z.bottomRows(m));
  Eigen::MatrixXd bc = Eigen::MatrixXd::Zero(total, b.cols());
  for (int j = 0; j < m; ++j) {
    for (int col = 0; col < b.cols(); ++col) add_column(j, bc.col(col), c(j, col));
  }
  return z.topRows(n) + chol.Solve(bc).topRows(n);
}

absl::StatusOr<Chart> MapChart(TriMesh mesh, StageTimer& t, const Ring* centre) {
  Chart chart;
  absl::StatusOr<AnnulusTopology> topo = AnalyzeAnnulus(mesh, centre);
  if (!topo.ok()) return topo.status();
  chart.split_triangles = SplitBoundaryTriangles(mesh, *topo);
  if (!topo->slit_loops.empty()) chart.split_triangles += SplitSlitFans(mesh, *topo);
  const int nv = static_cast<int>(mesh.V.rows());
  if (absl::Status s = t.Finish("topology", 0.35); !s.ok()) return s;

  const VertexFaces vf(mesh.F, nv);
  const std::vector<int> path = ShortestCut(mesh, topo->boundary_label, vf);
  if (path.size() < 2) {
    // Only where the further obstacles leave no mesh path between them (a gap of one edge).
    return absl::InvalidArgumentError(
        "no path of the mesh leads from the centre obstacle to the fence between the other obstacles: a gap between "
        "them is narrower than the mesh's edges (raise target_vertices)");
  }
  chart.cut_length = static_cast<int>(path.size()) - 1;
  chart.cut_shift = CutShifts(mesh, path, vf);
  if (absl::Status s = t.Finish("cut", 0.4); !s.ok()) return s;

  const CotanWeights w = ComputeCotanWeights(mesh.V, mesh.F);
  const Eigen::SparseMatrix<double> K = StiffnessMatrix(w, mesh.F, nv);
  // Unknowns: every interior vertex, and one per further obstacle (its floating potential: the
  // Galerkin equation of the hat function that is 1 on all its vertices says its net flux is 0).
  const int n_slits = static_cast<int>(topo->slit_loops.size());
  std::vector<int> interior_index(nv, -1);
  int n_interior = 0;
  for (int v = 0; v < nv; ++v) {
    if (topo->boundary_label[v] == kInterior) interior_index[v] = n_interior++;
  }
  std::vector<int> unknown = interior_index;
  for (int v = 0; v < nv; ++v) {
    if (IsSlitLabel(topo->boundary_label[v])) unknown[v] = n_interior + topo->boundary_label[v] - kFirstSlit;
  }
  const Eigen::SparseMatrix<double> K_ii = Collapse(K, unknown, n_interior + n_slits);
  if (absl::Status s = t.Finish("assemble", 0.45); !s.ok()) return s;

  // The conjugate problem runs on a second thread while this one solves the harmonic measure;
  // single-threaded BLAS then (measured at 1M vertices: 10.4 s for both solves, 17.1 s with two
  // BLAS threads per factorisation on two cores).
  const ScopedBlasThreads single_threaded_blas(1);
  // Each further obstacle's own cut, for its radius's bracket (empty where none leads out).
  std::vector<std::vector<int>> slit_cuts;
  for (int k = 0; k < n_slits; ++k) slit_cuts.push_back(ShortestCut(mesh, topo->boundary_label, vf, SlitLabel(k)));
  std::future<ConjugateResult> conjugate = std::async(
      std::launch::async, [&] { return SolveConjugate(K, w, mesh, chart.cut_shift, path.front(), slit_cuts, vf); });
  absl::StatusOr<SparseCholesky> chol = SparseCholesky::Factorize(K_ii);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(nv);
  // z_k's own value: the discrete solution of K_ii z = e_k, the potential of a unit charge on
  // further obstacle k (SlitRadiusBracket).
  std::vector<double> z_self(n_slits, 0.0);
  if (chol.ok()) {
    Eigen::MatrixXd g(nv, 1);
    for (int v = 0; v < nv; ++v) g(v, 0) = topo->boundary_label[v] == kOuter ? 1.0 : 0.0;
    const Eigen::VectorXd u_i = chol->Solve(DirichletRhs(w, mesh.F, unknown, n_interior + n_slits, g));
    for (int v = 0; v < nv; ++v) u[v] = unknown[v] >= 0 ? u_i[unknown[v]] : g(v, 0);
    constexpr int kColumns = 8;
    for (int first = 0; first < n_slits; first += kColumns) {
      const int n = std::min(kColumns, n_slits - first);
      Eigen::MatrixXd e = Eigen::MatrixXd::Zero(n_interior + n_slits, n);
      for (int j = 0; j < n; ++j) e(n_interior + first + j, j) = 1;
      const Eigen::MatrixXd z = chol->Solve(e);
      for (int j = 0; j < n; ++j) z_self[first + j] = z(n_interior + first + j, j);
    }
  }
  ConjugateResult conj = conjugate.get();
  if (!chol.ok()) return absl::InternalError(absl::StrCat("harmonic solve: ", chol.status().message()));
  if (!conj.status.ok()) return absl::InternalError(absl::StrCat("conjugate solve: ", conj.status.message()));
  const double e1 = DirichletEnergy(w, mesh.F, u);
  chart.modulus.lower = 1.0 / e1;
  chart.modulus.upper = conj.energy;
  chart.modulus.value = std::sqrt(chart.modulus.lower * chart.modulus.upper);
  const double L = chart.modulus.value;
  if (absl::Status s = t.Finish("harmonic_and_conjugate", 0.8); !s.ok()) return s;

  // theta*: x in [0, L*]; the cut's obstacle end p0 at y = 1 on the right side, 0 on the left.
  chart.rect_x = L * u;
  chart.rect_y = conj.y.array() + (1.0 - conj.y[path.front()]);
  Eigen::MatrixX2d rolled = RollIntoAnnulus(chart.rect_x, chart.rect_y, L);
  if (!(TotalSignedArea(rolled, mesh.F) > 0)) {
    return absl::InternalError("annulus image has the wrong orientation");
  }
  // The faces the weights were assembled on, before the slit tips' edge flips.
  const Eigen::MatrixX3i assembled_faces = n_slits > 0 ? mesh.F : Eigen::MatrixX3i();
  if (n_slits > 0) {
    // Edge flips and vertex moves in turn: each can open the way for the other.
    for (int round = 0; round < 4; ++round) {
      const int flipped = FlipEdgesAtSlitTips(mesh, topo->boundary_label, chart.cut_shift, rolled);
      const int moved = RepairSlitTips(mesh, topo->boundary_label, VertexFaces(mesh.F, nv), rolled);
      if (flipped + moved == 0) break;
    }
  }
  chart.before_correction = SummarizeDistortion(mesh.V, rolled, mesh.F);

  // varpi: boundary circles held, interior by the cotangent Laplace equation (see header).
  Eigen::MatrixX2d corrected = rolled;
  if (n_interior > 0 && n_slits == 0) {
    const Eigen::MatrixXd W_i = chol->Solve(DirichletRhs(w, mesh.F, interior_index, n_interior, rolled));
    for (int v = 0; v < nv; ++v) {
      if (interior_index[v] >= 0) corrected.row(v) = W_i.row(interior_index[v]);
    }
  } else if (n_interior > 0) {
    // With slits the harmonic factorisation's unknowns are the interior vertices and each further
    // obstacle's floating potential; varpi holds every boundary vertex (a slit's on its arc), so
    // its system is that matrix's interior block alone, solved through the same factorisation
    // (InteriorBlockSolve), on the faces the weights were assembled on. Then the tips are repaired
    // again: without that the correction folded a tip triangle and was dropped on the warehouse at
    // 25k vertices. It halves the map's pointwise error on symmetric sites
    // (SlitMap.TheMapCommutesWithTheSitesQuarterTurnToItsError).
    const Eigen::MatrixXd W_i = InteriorBlockSolve(
        *chol, K_ii, n_interior, DirichletRhs(w, assembled_faces, interior_index, n_interior, rolled));
    for (int v = 0; v < nv; ++v) {
      if (interior_index[v] >= 0) corrected.row(v) = W_i.row(interior_index[v]);
    }
    const VertexFaces faces_now(mesh.F, nv);
    for (int round = 0; round < 4; ++round) {
      if (RepairSlitTips(mesh, topo->boundary_label, faces_now, corrected) == 0) break;
    }
  }
  const DistortionStats after = SummarizeDistortion(mesh.V, corrected, mesh.F);
  // The correction can only be kept where it does not fold a triangle the rolled map did not.
  if (after.flipped <= chart.before_correction.flipped) {
    chart.annulus = std::move(corrected);
    chart.distortion = after;
  } else {
    chart.annulus = rolled;
    chart.distortion = chart.before_correction;
  }
  if (absl::Status s = t.Finish("correction", 0.9); !s.ok()) return s;
  // Each further obstacle's slit: its radius from its potential, its arc from its vertices' y
  // (continuous around it: the cut passes no obstacle but the centre one).
  for (int k = 0; k < n_slits; ++k) {
    const std::vector<int>& loop = topo->slit_loops[k];
    Slit slit;
    slit.obstacle = k + 1;
    slit.radius = std::exp(2 * M_PI * (chart.rect_x[loop.front()] - L));
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (int v : loop) lo = std::min(lo, chart.rect_y[v]), hi = std::max(hi, chart.rect_y[v]);
    slit.angle_from = 2 * M_PI * lo;
    slit.angle_to = 2 * M_PI * hi;
    const SlitRadiusBracket bracket =
        BracketSlitRadius(chart.modulus, e1, u[loop.front()], z_self[k], slit_cuts[k].size() >= 2, conj.energy,
                          conj.slit_energy[k], conj.slit_cross[k]);
    // The point estimate lies inside by construction; min and max only absorb rounding.
    slit.radius_lower = std::min(bracket.lower, slit.radius);
    slit.radius_upper = std::max(bracket.upper, slit.radius);
    chart.slits.push_back(slit);
  }
  chart.mesh = std::move(mesh);
  chart.topology = *std::move(topo);
  chart.harmonic = std::make_unique<SparseCholesky>(*std::move(chol));
  return chart;
}

void FillFromChart(AnnulusMap::State& state, Chart& chart) {
  MapStats& stats = state.stats;
  stats.modulus = chart.modulus;
  stats.before_correction = chart.before_correction;
  stats.distortion = chart.distortion;
  stats.split_triangles += chart.split_triangles;
  stats.cut_length = chart.cut_length;
  state.boundary_label = chart.topology.boundary_label;
  state.annulus = std::move(chart.annulus);
  state.rect_x = std::move(chart.rect_x);
  state.rect_y = std::move(chart.rect_y);
  state.cut_shift = std::move(chart.cut_shift);
  state.harmonic = std::move(chart.harmonic);
  state.slits = std::move(chart.slits);
  state.mesh = std::move(chart.mesh);
  state.main_faces = static_cast<int>(state.mesh.F.rows());
  state.face_part.assign(state.main_faces, -1);
  state.sweep = Eigen::VectorXd::Constant(state.mesh.V.rows(), std::numeric_limits<double>::quiet_NaN());
}

// The narrow parts `cuts` of the first chart's mesh cut off: the rest mapped again (`main`), each
// part swept, and both put together in `state` (the chart's faces first). centre: as for MapChart,
// so that the same obstacle stays the centre one when a bay is cut off from it (which only makes its
// hole larger) or from the fence.
absl::Status AssembleWithParts(AnnulusMap::State& state, const TriMesh& full, std::vector<NarrowCut>& cuts,
                               const Similarity& frame, StageTimer& t, const Ring* centre) {
  const int nv = static_cast<int>(full.V.rows()), nf = static_cast<int>(full.F.rows());
  std::vector<int> part_of(nf, -1);
  for (size_t k = 0; k < cuts.size(); ++k) {
    for (int f : cuts[k].faces) part_of[f] = static_cast<int>(k);
  }
  // The chart's submesh, its vertices renumbered in order.
  std::vector<int> to_main(nv, -1);
  int n_main = 0, f_main = 0;
  for (int f = 0; f < nf; ++f) {
    if (part_of[f] >= 0) continue;
    ++f_main;
    for (int k = 0; k < 3; ++k) to_main[full.F(f, k)] = 0;
  }
  for (int v = 0; v < nv; ++v) {
    if (to_main[v] == 0) to_main[v] = n_main++;
  }
  TriMesh sub;
  sub.V.resize(n_main, 2);
  sub.F.resize(f_main, 3);
  for (int v = 0; v < nv; ++v) {
    if (to_main[v] >= 0) sub.V.row(to_main[v]) = full.V.row(v);
  }
  for (int f = 0, i = 0; f < nf; ++f) {
    if (part_of[f] < 0) sub.F.row(i++) << to_main[full.F(f, 0)], to_main[full.F(f, 1)], to_main[full.F(f, 2)];
  }
  t.SetRange(0.9, 0.98);
  absl::StatusOr<Chart> chart = MapChart(std::move(sub), t, centre);
  if (!chart.ok()) return chart.status();
  t.SetRange(0, 1);
  const double r0 = std::exp(-2 * M_PI * chart->modulus.value);
  const int n_chart = static_cast<int>(chart->mesh.V.rows());

  // Every vertex of the full mesh gets its final number: the chart's first, then the parts' own.
  std::vector<int> final_id(nv, -1);
  int next = n_chart;
  for (int v = 0; v < nv; ++v) final_id[v] = to_main[v];
  for (const NarrowCut& cut : cuts) {
    for (int f : cut.faces) {
      for (int k = 0; k < 3; ++k) {
        if (final_id[full.F(f, k)] < 0) final_id[full.F(f, k)] = next++;
      }
    }
  }
  const int n_all = next;
  const int f_parts = nf - f_main;
  const int f_chart = static_cast<int>(chart->mesh.F.rows());
  TriMesh mesh;
  mesh.V.resize(n_all, 2);
  mesh.V.topRows(n_chart) = chart->mesh.V;
  for (int v = 0; v < nv; ++v) {
    if (final_id[v] >= n_chart) mesh.V.row(final_id[v]) = full.V.row(v);
  }
  mesh.F.resize(chart->mesh.F.rows() + f_parts, 3);
  mesh.F.topRows(chart->mesh.F.rows()) = chart->mesh.F;
  std::vector<int> face_part(mesh.F.rows(), -1);
  int row = static_cast<int>(chart->mesh.F.rows());
  for (size_t k = 0; k < cuts.size(); ++k) {
    for (int f : cuts[k].faces) {
      mesh.F.row(row) << final_id[full.F(f, 0)], final_id[full.F(f, 1)], final_id[full.F(f, 2)];
      face_part[row++] = static_cast<int>(k);
    }
  }

  Eigen::MatrixX2d annulus(n_all, 2);
  annulus.topRows(n_chart) = chart->annulus;
  Eigen::VectorXd sweep = Eigen::VectorXd::Constant(n_all, std::numeric_limits<double>::quiet_NaN());
  std::vector<int> label(n_all, kInterior);
  std::copy(chart->topology.boundary_label.begin(), chart->topology.boundary_label.end(), label.begin());
  Eigen::VectorXd rect_x(n_all), rect_y(n_all);
  rect_x.head(n_chart) = chart->rect_x;
  rect_y.head(n_chart) = chart->rect_y;
  std::vector<NarrowPart> parts;
  for (size_t k = 0; k < cuts.size(); ++k) {
    NarrowCut& cut = cuts[k];
    for (int& v : cut.mouth) v = final_id[v];
    for (int& v : cut.chain) v = final_id[v];
    std::vector<int> faces;
    for (int f = 0; f < static_cast<int>(face_part.size()); ++f) {
      if (face_part[f] == static_cast<int>(k)) faces.push_back(f);
    }
    // The mouth's image angles, unwrapped along it: a boundary arc of the chart, so monotone.
    auto angle_of = [&](int v) { return std::atan2(annulus(v, 1), annulus(v, 0)); };
    std::vector<double> angle(cut.mouth.size());
    angle[0] = angle_of(cut.mouth[0]);
    for (size_t i = 1; i < cut.mouth.size(); ++i) {
      angle[i] = angle[i - 1] + std::remainder(angle_of(cut.mouth[i]) - angle[i - 1], 2 * M_PI);
    }
    NarrowPart part;
    part.ring = cut.ring;
    part.angle_start = angle.front();
    part.angle_end = angle.back();
    const double span = part.angle_end - part.angle_start;
    if (!(std::abs(span) > 0)) {
      return absl::InternalError(absl::StrCat("map: the mouth of a narrow part has no width in the annulus"));
    }
    Eigen::VectorXd boundary = Eigen::VectorXd::Constant(n_all, std::numeric_limits<double>::quiet_NaN());
    double reached = 0;
    for (size_t i = 0; i < cut.mouth.size(); ++i) {
      // Monotone by construction; the running maximum only irons out rounding.
      reached = std::clamp((angle[i] - part.angle_start) / span, reached, 1.0);
      boundary[cut.mouth[i]] = i + 1 == cut.mouth.size() ? 1.0 : reached;
    }
    double chain_length = 0;
    std::vector<double> along(cut.chain.size(), 0.0);
    for (size_t i = 1; i < cut.chain.size(); ++i) {
      chain_length += (mesh.V.row(cut.chain[i]) - mesh.V.row(cut.chain[i - 1])).norm();
      along[i] = chain_length;
    }
    for (size_t i = 0; i < cut.chain.size(); ++i) boundary[cut.chain[i]] = along[i] / chain_length;
    absl::StatusOr<Eigen::VectorXd> s = SolveSweep(mesh, faces, boundary);
    if (!s.ok()) return s.status();
    const double radius = cut.ring == kOuter ? 1.0 : r0;
    for (int f : faces) {
      for (int c = 0; c < 3; ++c) {
        const int v = mesh.F(f, c);
        const double sv = std::clamp((*s)[v], 0.0, 1.0);
        sweep[v] = sv;
        if (v < n_chart) continue;  // the mouth keeps its chart image
        const double theta = part.angle_start + sv * span;
        annulus.row(v) << radius * std::cos(theta), radius * std::sin(theta);
        rect_x[v] = cut.ring == kOuter ? chart->modulus.value : 0.0;
        rect_y[v] = WrapTurn(theta / (2 * M_PI));
      }
    }
    for (int v : cut.chain) label[v] = cut.ring;
    // Where it is and how deep: the mouth's middle, its width, and the farthest point from it.
    const Eigen::Vector2d a = mesh.V.row(cut.mouth.front()), b = mesh.V.row(cut.mouth.back());
    part.location = frame.ApplyInverse(0.5 * (a + b));
    part.width = MouthWidth(mesh, cut) / frame.scale;
    part.depth = FarthestFrom(mesh, faces, cut.mouth) / frame.scale;
    part.triangles = static_cast<int>(faces.size());
    parts.push_back(part);
  }
  FillFromChart(state, *chart);
  state.mesh = std::move(mesh);
  state.annulus = std::move(annulus);
  state.rect_x = std::move(rect_x);
  state.rect_y = std::move(rect_y);
  state.boundary_label = std::move(label);
  state.cut_shift.conservativeResize(state.mesh.F.rows(), 3);
  state.cut_shift.bottomRows(f_parts).setZero();
  state.main_faces = f_chart;
  state.face_part = std::move(face_part);
  state.sweep = std::move(sweep);
  state.parts = std::move(parts);
  state.stats.narrow_parts = static_cast<int>(state.parts.size());
  return t.Finish("narrow_parts", 1.0);
}

absl::StatusOr<AnnulusMap> BuildFromCanonicalMesh(TriMesh mesh, const Similarity& frame, StageTimer& t,
                                                  std::unique_ptr<AnnulusMap::State> state, const Ring* centre) {
  absl::StatusOr<Chart> chart = MapChart(std::move(mesh), t, centre);
  if (!chart.ok()) return chart.status();
  absl::StatusOr<std::vector<NarrowCut>> cuts =
      FindNarrowParts(chart->mesh, chart->topology, chart->annulus, kNarrowScale, frame);
  if (!cuts.ok()) return cuts.status();
  state->frame = frame;
  if (cuts->empty()) {
    FillFromChart(*state, *chart);
  } else {
    const TriMesh full = chart->mesh;
    state->stats.split_triangles = chart->split_triangles;
    if (absl::Status s = AssembleWithParts(*state, full, *cuts, frame, t, centre); !s.ok()) return s;
  }
  state->stats.vertices = static_cast<int>(state->mesh.V.rows());
  state->stats.triangles = static_cast<int>(state->mesh.F.rows());
  state->BuildIndexes();
  if (absl::Status s = t.Finish("index", 1.0); !s.ok()) return s;
  return AnnulusMap::FromState(std::move(state));
}

}  // namespace

absl::StatusOr<Eigen::MatrixX2d> AnnulusMap::ToAnnulus(const Eigen::MatrixX2d& points) const {
  const State& s = *state_;
  Eigen::MatrixX2d out(points.rows(), 2);
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const Eigen::Vector2d p = points.row(i).transpose();
    const std::optional<Location> hit = s.source_locator.Locate(s.frame.Apply(p), 1e-9);
    if (!hit) {
      return absl::InvalidArgumentError(
          absl::StrCat("points[", i, "]: (", p.x(), ", ", p.y(), ") is outside the region"));
    }
    if (hit->face >= s.main_faces) {
      // A narrow part: the point of its mouth's arc at the sweep coordinate's angle.
      const NarrowPart& part = s.parts[s.face_part[hit->face]];
      double sweep = 0;
      for (int k = 0; k < 3; ++k) sweep += hit->barycentric[k] * s.sweep[s.mesh.F(hit->face, k)];
      const double theta = part.angle_start + std::clamp(sweep, 0.0, 1.0) * (part.angle_end - part.angle_start);
      const double radius = part.ring == kOuter ? 1.0 : s.inner_radius;
      out.row(i) << radius * std::cos(theta), radius * std::sin(theta);
      continue;
    }
    Eigen::Vector2d w = Eigen::Vector2d::Zero();
    for (int k = 0; k < 3; ++k) w += hit->barycentric[k] * s.annulus.row(s.mesh.F(hit->face, k)).transpose();
    out.row(i) = w.transpose();
  }
  return out;
}

absl::StatusOr<Eigen::MatrixX2d> AnnulusMap::ToWorld(const Eigen::MatrixX2d& points) const {
  const State& s = *state_;
  Eigen::MatrixX2d out(points.rows(), 2);
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const Eigen::Vector2d w = points.row(i).transpose();
    const double r = w.norm();
    std::optional<Location> hit;
    if (w.allFinite() && r >= s.inner_radius * (1 - 1e-9) && r <= 1 + 1e-9) {
      hit = s.annulus_locator.Locate(w, s.annulus_tolerance);
    }
    if (!hit) {
      return absl::InvalidArgumentError(absl::StrCat("points[", i, "]: (", w.x(), ", ", w.y(),
                                                     ") is outside the annulus (|w| = ", r, ", radii ", s.inner_radius,
                                                     " to 1)"));
    }
    Eigen::Vector2d x = Eigen::Vector2d::Zero();
    for (int k = 0; k < 3; ++k) x += hit->barycentric[k] * s.mesh.V.row(s.mesh.F(hit->face, k)).transpose();
    out.row(i) = s.frame.ApplyInverse(x).transpose();
  }
  return out;
}

absl::StatusOr<Eigen::Vector2d> AnnulusMap::ToWorldNear(const Eigen::Vector2d& w, const Eigen::Vector2d& near) const {
  const State& s = *state_;
  absl::StatusOr<Eigen::MatrixX2d> first = ToWorld(w.transpose());
  if (!first.ok()) return first.status();
  Eigen::Vector2d best = first->row(0).transpose();
  if (s.slits.empty()) return best;  // no seam: one preimage
  // The faces that hold w (up to rounding): two where one side's chord dips over the other's.
  double best_distance = (best - near).norm();
  for (const Location& hit : s.annulus_locator.LocateAll(w, kHoldTolerance)) {
    Eigen::Vector2d x = Eigen::Vector2d::Zero();
    for (int k = 0; k < 3; ++k) x += hit.barycentric[k] * s.mesh.V.row(s.mesh.F(hit.face, k)).transpose();
    x = s.frame.ApplyInverse(x);
    if (const double d = (x - near).norm(); d < best_distance) best = x, best_distance = d;
  }
  return best;
}

double AnnulusMap::modulus() const { return state_->stats.modulus.value; }
double AnnulusMap::inner_radius() const { return state_->inner_radius; }
const MapStats& AnnulusMap::stats() const { return state_->stats; }
const Eigen::MatrixX2d& AnnulusMap::AnnulusVertices() const { return state_->annulus; }
bool AnnulusMap::has_factorization() const { return state_->harmonic != nullptr; }

TriMesh AnnulusMap::WorldMesh() const {
  return TriMesh{state_->frame.ApplyInverseRows(state_->mesh.V), state_->mesh.F};
}

TriMesh AnnulusMap::AnnulusMesh() const { return TriMesh{state_->annulus, state_->mesh.F}; }
int AnnulusMap::main_faces() const { return state_->main_faces; }
const std::vector<NarrowPart>& AnnulusMap::narrow_parts() const { return state_->parts; }
const std::vector<Slit>& AnnulusMap::slits() const { return state_->slits; }
const std::vector<int>& AnnulusMap::BoundaryLabels() const { return state_->boundary_label; }
int AnnulusMap::FacePart(int f) const { return state_->face_part[f]; }
const Eigen::VectorXd& AnnulusMap::SweepCoordinates() const { return state_->sweep; }

Eigen::MatrixXd AnnulusMap::RectangleCorners() const {
  const State& s = *state_;
  Eigen::MatrixXd out(s.mesh.F.rows(), 6);
  for (Eigen::Index f = 0; f < s.mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      out(f, 2 * k) = s.rect_x[s.mesh.F(f, k)];
      out(f, 2 * k + 1) = s.rect_y[s.mesh.F(f, k)] + s.cut_shift(f, k);
      // A narrow part's face holds its mouth's angles, unwrapped across the turn.
      if (f >= s.main_faces && k > 0)
        out(f, 2 * k + 1) = out(f, 1) + std::remainder(out(f, 2 * k + 1) - out(f, 1), 1.0);
    }
  }
  return out;
}

absl::StatusOr<AnnulusMap> BuildAnnulusMap(const Region& region, const MapOptions& options) {
  return AnnulusMap::Build(region, options);
}

}  // namespace covplan
