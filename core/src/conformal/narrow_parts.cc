#include "conformal/narrow_parts.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <queue>
#include <unordered_map>
#include <unordered_set>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "covplan/conformal/cotan_laplacian.h"
#include "covplan/linalg/sparse_cholesky.h"

namespace covplan {
namespace {

uint64_t EdgeKey(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<uint64_t>(a) << 32) | static_cast<uint32_t>(b);
}

Eigen::Vector2d FaceCentroid(const TriMesh& mesh, int f) {
  return (mesh.V.row(mesh.F(f, 0)) + mesh.V.row(mesh.F(f, 1)) + mesh.V.row(mesh.F(f, 2))).transpose() / 3;
}

// What a boundary label names in a message.
std::string RingName(int label) {
  return label == kOuter ? "the fence" : label == kInner ? "the centre obstacle" : "another obstacle";
}

std::string Place(const Similarity& frame, const Eigen::Vector2d& canonical) {
  const Eigen::Vector2d p = frame.ApplyInverse(canonical);
  return absl::StrCat("(", std::round(p.x() * 100) / 100, ", ", std::round(p.y() * 100) / 100, ")");
}

// Vertex -> neighbouring vertices, in CSR form.
struct VertexGraph {
  std::vector<int> start, next;
  VertexGraph(const Eigen::MatrixX3i& F, int nv) : start(nv + 1, 0) {
    std::vector<std::pair<int, int>> half;
    half.reserve(6 * F.rows());
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const int a = F(f, k), b = F(f, (k + 1) % 3);
        half.emplace_back(a, b);
        half.emplace_back(b, a);
      }
    }
    std::sort(half.begin(), half.end());
    half.erase(std::unique(half.begin(), half.end()), half.end());
    next.reserve(half.size());
    for (const auto& [a, b] : half) {
      ++start[a + 1];
      next.push_back(b);
    }
    for (int v = 0; v < nv; ++v) start[v + 1] += start[v];
  }
};

// Shortest path (edge lengths) from a to b whose inner vertices are all allowed.
std::vector<int> ShortestPath(const TriMesh& mesh, const VertexGraph& graph, int a, int b,
                              const std::vector<char>& allowed) {
  const int nv = static_cast<int>(mesh.V.rows());
  std::vector<double> dist(nv, std::numeric_limits<double>::infinity());
  std::vector<int> parent(nv, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  dist[a] = 0;
  queue.emplace(0.0, a);
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > dist[v]) continue;
    if (v == b) break;
    for (int i = graph.start[v]; i < graph.start[v + 1]; ++i) {
      const int w = graph.next[i];
      if (w != b && !allowed[w]) continue;
      const double nd = d + (mesh.V.row(w) - mesh.V.row(v)).norm();
      if (nd < dist[w]) {
        dist[w] = nd;
        parent[w] = v;
        queue.emplace(nd, w);
      }
    }
  }
  std::vector<int> path;
  if (parent[b] < 0) return path;
  for (int v = b; v >= 0; v = parent[v]) path.push_back(v);
  std::reverse(path.begin(), path.end());
  return path;
}

// The part `in` marks (cut.faces lists it) must be a disk whose boundary is one path of interior
// edges (the mouth) and one of ring edges (the chain) with the same two ends; sets cut.mouth and
// cut.chain, both from the same end a to the other end b.
absl::Status Outline(const TriMesh& mesh, const Eigen::MatrixX3i& nbr, const std::vector<int>& label,
                     const std::vector<char>& in, NarrowCut& cut) {
  std::unordered_map<int, std::vector<int>> mouth_next, chain_next;
  std::unordered_set<uint64_t> edges;
  std::unordered_set<int> vertices;
  for (int f : cut.faces) {
    for (int e = 0; e < 3; ++e) {
      const int x = mesh.F(f, e), y = mesh.F(f, (e + 1) % 3), g = nbr(f, e);
      edges.insert(EdgeKey(x, y));
      vertices.insert(x);
      if (g >= 0 && in[g]) continue;
      auto& next = g < 0 ? chain_next : mouth_next;
      next[x].push_back(y);
      next[y].push_back(x);
    }
  }
  if (static_cast<long>(vertices.size()) - static_cast<long>(edges.size()) + static_cast<long>(cut.faces.size()) != 1) {
    return absl::FailedPreconditionError(absl::StrCat("it is not a disk (", vertices.size(), " vertices, ",
                                                      edges.size(), " edges, ", cut.faces.size(), " faces)"));
  }
  // The path from `from` to `to` along `next`, which must be a simple path through all its vertices.
  auto walk = [](std::unordered_map<int, std::vector<int>>& next, int from, int to, std::vector<int>& path) {
    path.assign(1, from);
    for (int prev = -1, v = from; v != to;) {
      const std::vector<int>& n = next[v];
      int step = -1;
      for (int w : n) {
        if (w != prev) step = w;
      }
      if (step < 0 || n.size() > 2 || path.size() >= next.size()) return false;
      prev = v;
      v = step;
      path.push_back(v);
    }
    return path.size() == next.size();
  };
  std::vector<int> ends;
  for (const auto& [v, n] : mouth_next) {
    if (n.size() == 1) ends.push_back(v);
    if (n.size() > 2) return absl::FailedPreconditionError("its mouth is pinched");
  }
  if (ends.size() != 2) return absl::FailedPreconditionError("its mouth is not one path");
  for (int v : ends) {
    if (label[v] == kInterior || chain_next[v].size() != 1)
      return absl::FailedPreconditionError("its mouth does not end on the ring");
  }
  std::vector<int> mouth, chain;
  if (!walk(mouth_next, ends[0], ends[1], mouth)) return absl::FailedPreconditionError("its mouth is not one path");
  if (!walk(chain_next, ends[0], ends[1], chain)) {
    return absl::FailedPreconditionError("its boundary along the ring is not one path");
  }
  for (int v : mouth) {
    if (label[v] != kInterior && v != ends[0] && v != ends[1])
      return absl::FailedPreconditionError("its mouth touches the ring");
  }
  cut.mouth = std::move(mouth);
  cut.chain = std::move(chain);
  return absl::OkStatus();
}

// Grows the part until the rest meets its mouth well: no corner of the rest at a mouth vertex
// sharper than 90 degrees, and no triangle of the rest with all three vertices on its future
// boundary (an ear the map would have to split). A sharp corner crowds the chart's map there like
// a bay (scale ~ r^(pi/angle - 1)) and the discrete map can fold beside it. Keeps the last valid
// outline; stops when a step would make the part other than a disk.
void Tidy(const TriMesh& mesh, const Eigen::MatrixX3i& nbr, const std::vector<int>& label, const VertexFaces& faces_of,
          const std::vector<int>& part_of, std::vector<char>& in, NarrowCut& cut) {
  auto angle_at = [&](int f, int v) {
    const int c = CornerOf(mesh.F, f, v);
    const Eigen::Vector2d a = mesh.V.row(mesh.F(f, (c + 1) % 3)) - mesh.V.row(v);
    const Eigen::Vector2d b = mesh.V.row(mesh.F(f, (c + 2) % 3)) - mesh.V.row(v);
    return std::atan2(std::abs(Cross(a, b)), a.dot(b));
  };
  for (int round = 0; round < 64; ++round) {
    std::unordered_set<int> on_mouth(cut.mouth.begin(), cut.mouth.end());
    std::unordered_set<int> on_chain(cut.chain.begin(), cut.chain.end());
    auto future_boundary = [&](int v) { return on_mouth.count(v) || (label[v] != kInterior && !on_chain.count(v)); };
    std::vector<int> grow;
    for (int v : cut.mouth) {
      double rest = 0;
      for (int i = faces_of.start[v]; i < faces_of.start[v + 1]; ++i) {
        const int f = faces_of.faces[i];
        if (!in[f]) rest += angle_at(f, v);
      }
      if (rest > 0 && rest < 0.5 * M_PI) {
        for (int i = faces_of.start[v]; i < faces_of.start[v + 1]; ++i) {
          if (!in[faces_of.faces[i]]) grow.push_back(faces_of.faces[i]);
        }
      }
      for (int i = faces_of.start[v]; i < faces_of.start[v + 1]; ++i) {
        const int f = faces_of.faces[i];
        if (in[f]) continue;
        if (future_boundary(mesh.F(f, 0)) && future_boundary(mesh.F(f, 1)) && future_boundary(mesh.F(f, 2))) {
          grow.push_back(f);
        }
      }
    }
    std::sort(grow.begin(), grow.end());
    grow.erase(std::unique(grow.begin(), grow.end()), grow.end());
    if (grow.empty()) return;
    NarrowCut next = cut;
    std::vector<char> next_in = in;
    for (int f : grow) {
      if (part_of[f] >= 0) return;
      next_in[f] = 1;
      next.faces.push_back(f);
    }
    if (!Outline(mesh, nbr, label, next_in, next).ok()) return;
    cut = std::move(next);
    in = std::move(next_in);
  }
}

}  // namespace

Eigen::VectorXd ScaleFactors(const TriMesh& mesh, const AnnulusTopology& topology, const Eigen::MatrixX2d& image) {
  double perimeter = 0;
  const std::vector<int>& loop = topology.outer_loop;
  for (size_t i = 0; i < loop.size(); ++i) {
    perimeter += (mesh.V.row(loop[(i + 1) % loop.size()]) - mesh.V.row(loop[i])).norm();
  }
  const double reference = perimeter / (2 * M_PI);
  Eigen::VectorXd scale(mesh.F.rows());
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    // Differences from the first corner: an image a millionth of its distance from the origin
    // keeps its digits.
    const Eigen::Vector2d w0 = image.row(mesh.F(f, 0));
    const Eigen::Vector2d d1 = image.row(mesh.F(f, 1)).transpose() - w0, d2 = image.row(mesh.F(f, 2)).transpose() - w0;
    const double twice_image = d1.x() * d2.y() - d1.y() * d2.x();
    const double twice_world = TwiceSignedArea(mesh, static_cast<int>(f));
    scale[f] = twice_image > 0 && twice_world > 0 ? std::sqrt(twice_image / twice_world) * reference : 0.0;
  }
  return scale;
}

absl::StatusOr<std::vector<NarrowCut>> FindNarrowParts(const TriMesh& mesh, const AnnulusTopology& topology,
                                                       const Eigen::MatrixX2d& image, double threshold,
                                                       const Similarity& frame) {
  const int nf = static_cast<int>(mesh.F.rows());
  const int nv = static_cast<int>(mesh.V.rows());
  const Eigen::VectorXd scale = ScaleFactors(mesh, topology, image);
  std::vector<char> crowded(nf, 0);
  bool any = false;
  for (int f = 0; f < nf; ++f) any |= (crowded[f] = scale[f] < threshold) != 0;
  std::vector<NarrowCut> cuts;
  if (!any) return cuts;

  absl::StatusOr<Eigen::MatrixX3i> nbr = FaceNeighbors(mesh.F);
  if (!nbr.ok()) return nbr.status();
  const std::vector<int>& label = topology.boundary_label;
  std::vector<int> loop_position(nv, -1);
  for (const std::vector<int>* loop : {&topology.outer_loop, &topology.inner_loop}) {
    for (size_t i = 0; i < loop->size(); ++i) loop_position[(*loop)[i]] = static_cast<int>(i);
  }
  const VertexGraph graph(mesh.F, nv);
  const VertexFaces faces_of(mesh.F, nv);
  std::vector<char> interior(nv);
  for (int v = 0; v < nv; ++v) interior[v] = label[v] == kInterior;
  std::vector<int> part_of(nf, -1);

  std::vector<char> seen(nf, 0);
  for (int seed = 0; seed < nf; ++seed) {
    if (!crowded[seed] || seen[seed]) continue;
    // The connected crowded set around `seed`.
    std::vector<int> component;
    std::deque<int> queue = {seed};
    seen[seed] = 1;
    while (!queue.empty()) {
      const int f = queue.front();
      queue.pop_front();
      component.push_back(f);
      for (int k = 0; k < 3; ++k) {
        const int g = (*nbr)(f, k);
        if (g >= 0 && crowded[g] && !seen[g]) {
          seen[g] = 1;
          queue.push_back(g);
        }
      }
    }
    if (std::any_of(component.begin(), component.end(), [&](int f) { return part_of[f] >= 0; })) {
      continue;  // inside a bay found before
    }
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    for (int f : component) centre += FaceCentroid(mesh, f) / static_cast<double>(component.size());
    const std::string where = Place(frame, centre);

    std::vector<int> positions;
    int ring = kInterior;
    for (int f : component) {
      for (int k = 0; k < 3; ++k) {
        const int v = mesh.F(f, k);
        if (label[v] == kInterior) continue;
        if (ring != kInterior && label[v] != ring) {
          return absl::InvalidArgumentError(absl::StrCat(
              "region: the passage near ", where, " is so narrow between ", RingName(ring), " and ", RingName(label[v]),
              " that the map crowds it past double precision; widen it or move the obstacle"));
        }
        ring = label[v];
        positions.push_back(loop_position[v]);
      }
    }
    if (ring == kInterior) {
      return absl::InternalError(absl::StrCat("map: the image crowds an area near ", where, " off both boundaries"));
    }
    if (IsSlitLabel(ring) && std::all_of(component.begin(), component.end(), [&](int f) { return scale[f] == 0; })) {
      // Folded, not crowded: a triangle at a slit's tip whose image the discrete map turned over
      // (the known limit, let through as one affine piece). A crowded bay has faces of small
      // positive scale about any flat ones.
      continue;
    }
    if (IsSlitLabel(ring)) {
      // A further obstacle's bay would be swept onto its slit, which is two-sided: the bars that
      // meet the slit would have to enter the bay from one side and leave it from the other. The
      // centre obstacle's bays are swept onto the inner circle instead, so that obstacle can have one.
      return absl::InvalidArgumentError(
          absl::StrCat("region: the bay of an obstacle near ", where,
                       " is so deep that the map crowds it past double precision; a deep bay can only be "
                       "mapped in the fence or in the centre obstacle: name that obstacle the centre "
                       "(\"properties\": {\"centre\": [x, y]}, a point inside it), or widen the bay"));
    }
    const std::vector<int>& loop = ring == kOuter ? topology.outer_loop : topology.inner_loop;
    const int n = static_cast<int>(loop.size());
    std::sort(positions.begin(), positions.end());
    positions.erase(std::unique(positions.begin(), positions.end()), positions.end());
    // The run along the ring: everything but the largest gap between the marked positions.
    const int k = static_cast<int>(positions.size());
    int first = positions[0], last = positions[k - 1], widest = positions[0] + n - positions[k - 1];
    for (int i = 0; i + 1 < k; ++i) {
      if (positions[i + 1] - positions[i] > widest) {
        widest = positions[i + 1] - positions[i];
        first = positions[i + 1];
        last = positions[i];
      }
    }
    const int run = ((last - first) % n + n) % n + 1;
    if (run + 4 > n) {  // at least one vertex on each side beyond the run, and the rest of the ring
      return absl::InvalidArgumentError(absl::StrCat("region: the map crowds nearly the whole ",
                                                     ring == kOuter ? "fence" : "obstacle", " (near ", where,
                                                     ") past double precision"));
    }
    // The mouth runs across the bay on the near side of the crowded set, between ring vertices a
    // few steps beyond its run, and through no vertex inside the set, so that the set lies wholly
    // beyond it. Wider margins are tried when the mesh gives no such path.
    std::vector<char> allowed = interior;
    for (int f : component) {
      for (int c = 0; c < 3; ++c) allowed[mesh.F(f, c)] = 0;
    }
    NarrowCut cut;
    std::vector<char> in;
    absl::Status failure = absl::FailedPreconditionError("no mouth through the mesh");
    for (int margin : {1, 2, 4, 8}) {
      if (run + 2 * margin + 2 > n) break;
      cut = NarrowCut();
      cut.ring = ring;
      for (int i = -margin; i < run + margin; ++i) cut.chain.push_back(loop[((first + i) % n + n) % n]);
      cut.mouth = ShortestPath(mesh, graph, cut.chain.front(), cut.chain.back(), allowed);
      if (cut.mouth.size() < 2) continue;
      std::unordered_set<uint64_t> mouth_edges;
      for (size_t i = 0; i + 1 < cut.mouth.size(); ++i) mouth_edges.insert(EdgeKey(cut.mouth[i], cut.mouth[i + 1]));
      // The part: every face reached from the crowded set without crossing the mouth.
      in.assign(nf, 0);
      queue.assign(component.begin(), component.end());
      for (int f : component) in[f] = 1;
      while (!queue.empty()) {
        const int f = queue.front();
        queue.pop_front();
        cut.faces.push_back(f);
        for (int e = 0; e < 3; ++e) {
          const int g = (*nbr)(f, e);
          if (g < 0 || in[g] || mouth_edges.count(EdgeKey(mesh.F(f, e), mesh.F(f, (e + 1) % 3)))) continue;
          in[g] = 1;
          queue.push_back(g);
        }
      }
      failure = Outline(mesh, *nbr, label, in, cut);
      if (failure.ok()) break;
    }
    if (!failure.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("region: the narrow part near ", where, " cannot be cut off: ", failure.message()));
    }
    for (int f : cut.faces) {
      if (part_of[f] >= 0) {
        return absl::InvalidArgumentError(absl::StrCat("region: two narrow parts near ", where, " overlap"));
      }
    }
    Tidy(mesh, *nbr, label, faces_of, part_of, in, cut);
    for (int f : cut.faces) part_of[f] = static_cast<int>(cuts.size());
    cuts.push_back(std::move(cut));
  }
  return cuts;
}

absl::StatusOr<Eigen::VectorXd> SolveSweep(const TriMesh& mesh, const std::vector<int>& faces,
                                           const Eigen::VectorXd& boundary) {
  const int nv = static_cast<int>(mesh.V.rows());
  Eigen::MatrixX3i F(faces.size(), 3);
  for (size_t i = 0; i < faces.size(); ++i) F.row(i) = mesh.F.row(faces[i]);
  std::vector<char> unknown(nv, 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) unknown[F(f, k)] = std::isnan(boundary[F(f, k)]);
  }
  Eigen::VectorXd out = boundary;
  if (std::find(unknown.begin(), unknown.end(), 1) == unknown.end()) return out;
  const CotanWeights w = ComputeCotanWeights(mesh.V, F);
  std::vector<int> index;
  const Eigen::SparseMatrix<double> K = Restrict(StiffnessMatrix(w, F, nv), unknown, index);
  absl::StatusOr<SparseCholesky> chol = SparseCholesky::Factorize(K);
  if (!chol.ok()) return absl::InternalError(absl::StrCat("narrow part sweep: ", chol.status().message()));
  Eigen::MatrixXd g = boundary;
  for (int v = 0; v < nv; ++v) {
    if (std::isnan(g(v, 0))) g(v, 0) = 0;
  }
  const Eigen::VectorXd s = chol->Solve(DirichletRhs(w, F, index, static_cast<int>(K.rows()), g));
  for (int v = 0; v < nv; ++v) {
    if (index[v] >= 0) out[v] = s[index[v]];
  }
  return out;
}

}  // namespace covplan
