#include "covplan/mesh/tri_mesh.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <map>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace covplan {
namespace {

uint64_t Key(int a, int b) { return (static_cast<uint64_t>(a) << 32) | static_cast<uint32_t>(b); }

absl::Status CheckElements(const TriMesh& mesh) {
  const int nv = static_cast<int>(mesh.V.rows());
  const int nf = static_cast<int>(mesh.F.rows());
  if (nf == 0) return absl::InvalidArgumentError("mesh has no faces");
  if (!mesh.V.allFinite()) {
    for (int v = 0; v < nv; ++v) {
      if (!mesh.V.row(v).allFinite()) {
        return absl::InvalidArgumentError(absl::StrCat("vertex ", v, " has a non-finite coordinate"));
      }
    }
  }
  std::vector<char> used(nv, 0);
  std::vector<std::pair<std::array<int, 3>, int>> sorted_faces;  // sorted corners, face
  sorted_faces.reserve(nf);
  const double diag = (mesh.V.colwise().maxCoeff() - mesh.V.colwise().minCoeff()).norm();
  for (int f = 0; f < nf; ++f) {
    std::array<int, 3> t = {mesh.F(f, 0), mesh.F(f, 1), mesh.F(f, 2)};
    for (int k = 0; k < 3; ++k) {
      if (t[k] < 0 || t[k] >= nv) {
        return absl::InvalidArgumentError(
            absl::StrCat("face ", f, " refers to vertex ", t[k], ", outside 0..", nv - 1));
      }
      used[t[k]] = 1;
    }
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      return absl::InvalidArgumentError(absl::StrCat("face ", f, " is degenerate: a repeated vertex"));
    }
    if (std::abs(TwiceSignedArea(mesh, f)) <= 1e-14 * diag * diag) {
      return absl::InvalidArgumentError(absl::StrCat("face ", f, " is degenerate: zero area"));
    }
    std::sort(t.begin(), t.end());
    sorted_faces.emplace_back(t, f);
  }
  std::sort(sorted_faces.begin(), sorted_faces.end());
  for (size_t i = 1; i < sorted_faces.size(); ++i) {
    if (sorted_faces[i].first == sorted_faces[i - 1].first) {
      return absl::InvalidArgumentError(
          absl::StrCat("face ", sorted_faces[i].second, " duplicates face ", sorted_faces[i - 1].second));
    }
  }
  for (int v = 0; v < nv; ++v) {
    if (!used[v]) return absl::InvalidArgumentError(absl::StrCat("vertex ", v, " is not used by any face"));
  }
  return absl::OkStatus();
}

}  // namespace

VertexFaces::VertexFaces(const Eigen::MatrixX3i& F, int nv) : start(nv + 1, 0), faces(3 * F.rows()) {
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) ++start[F(f, k) + 1];
  for (int v = 0; v < nv; ++v) start[v + 1] += start[v];
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) faces[fill[F(f, k)]++] = static_cast<int>(f);
}

// Sort-based, no hashing.
absl::StatusOr<Eigen::MatrixX3i> FaceNeighbors(const Eigen::MatrixX3i& F) {
  struct Entry {
    uint64_t key;
    int face, edge;
  };
  std::vector<Entry> entries;
  entries.reserve(3 * F.rows());
  for (int f = 0; f < F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      entries.push_back({Key(std::min(a, b), std::max(a, b)), f, k});
    }
  }
  std::sort(entries.begin(), entries.end(), [](const Entry& x, const Entry& y) { return x.key < y.key; });
  Eigen::MatrixX3i nbr = Eigen::MatrixX3i::Constant(F.rows(), 3, -1);
  for (size_t i = 0; i < entries.size();) {
    size_t j = i;
    while (j < entries.size() && entries[j].key == entries[i].key) ++j;
    if (j - i > 2) {
      return absl::InvalidArgumentError(absl::StrCat("edge (", entries[i].key >> 32, ", ", entries[i].key & 0xffffffffu,
                                                     ") is shared by ", j - i, " faces: the mesh is not a manifold"));
    }
    if (j - i == 2) {
      nbr(entries[i].face, entries[i].edge) = entries[i + 1].face;
      nbr(entries[i + 1].face, entries[i + 1].edge) = entries[i].face;
    }
    i = j;
  }
  return nbr;
}

namespace {

// The edge of face g that joins a and b.
int EdgeOf(const Eigen::MatrixX3i& F, int g, int a, int b) {
  for (int k = 0; k < 3; ++k) {
    const int x = F(g, k), y = F(g, (k + 1) % 3);
    if ((x == a && y == b) || (x == b && y == a)) return k;
  }
  return -1;
}

// Makes neighbouring faces agree in orientation (flipping by breadth-first search), counts
// components, and fails on a non-orientable mesh. Flipping a face swaps corners 1 and 2, which
// permutes its edges: edge 0 <-> edge 2, edge 1 stays; `nbr` is updated to match.
absl::Status OrientConsistently(TriMesh& mesh, Eigen::MatrixX3i& nbr) {
  const int nf = static_cast<int>(mesh.F.rows());
  std::vector<char> seen(nf, 0);
  std::deque<int> queue = {0};
  seen[0] = 1;
  int reached = 1;
  while (!queue.empty()) {
    const int f = queue.front();
    queue.pop_front();
    for (int k = 0; k < 3; ++k) {
      const int g = nbr(f, k);
      if (g < 0) continue;
      const int a = mesh.F(f, k), b = mesh.F(f, (k + 1) % 3);
      const int e = EdgeOf(mesh.F, g, a, b);
      const bool agrees = mesh.F(g, e) == b;  // g must run the shared edge from b to a
      if (seen[g]) {
        if (!agrees) {
          return absl::InvalidArgumentError(
              absl::StrCat("faces ", f, " and ", g, " cannot be oriented consistently: the mesh is not orientable"));
        }
        continue;
      }
      if (!agrees) {
        std::swap(mesh.F(g, 1), mesh.F(g, 2));
        std::swap(nbr(g, 0), nbr(g, 2));
      }
      seen[g] = 1;
      ++reached;
      queue.push_back(g);
    }
  }
  if (reached != nf) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh is not connected: ", nf - reached, " of ", nf, " faces are apart from face 0"));
  }
  return absl::OkStatus();
}

double LoopArea(const TriMesh& mesh, const std::vector<int>& loop) {
  const Eigen::RowVector2d o = mesh.V.row(loop[0]);
  double twice = 0.0;
  for (size_t i = 1; i + 1 < loop.size(); ++i) {
    const Eigen::RowVector2d a = mesh.V.row(loop[i]) - o, b = mesh.V.row(loop[i + 1]) - o;
    twice += a.x() * b.y() - a.y() * b.x();
  }
  return 0.5 * twice;
}

// Walks the fan of every vertex to make sure it is one disk or half-disk.
absl::Status CheckVertexFans(const TriMesh& mesh, const Eigen::MatrixX3i& nbr) {
  const int nv = static_cast<int>(mesh.V.rows());
  std::vector<int> degree(nv, 0);
  std::vector<int> start(nv, -1);  // face to start the walk from
  for (int f = 0; f < mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.F(f, k);
      ++degree[v];
      // Boundary vertices start at the face whose outgoing edge (edge k) is on the boundary.
      if (start[v] < 0 || nbr(f, k) < 0) start[v] = f;
    }
  }
  for (int v = 0; v < nv; ++v) {
    int f = start[v], count = 0;
    while (true) {
      ++count;
      // The next face counter-clockwise about v lies across the edge (prev, v).
      const int g = nbr(f, (CornerOf(mesh.F, f, v) + 2) % 3);
      if (g < 0 || g == start[v] || count > degree[v]) break;
      f = g;
    }
    if (count != degree[v]) {
      return absl::InvalidArgumentError(
          absl::StrCat("vertex ", v, " is not manifold: its faces form more than one fan"));
    }
  }
  return absl::OkStatus();
}

}  // namespace

int CornerOf(const Eigen::MatrixX3i& F, int f, int v) { return F(f, 0) == v ? 0 : (F(f, 1) == v ? 1 : 2); }

double TwiceSignedArea(const TriMesh& mesh, int f) {
  const Eigen::RowVector2d a = mesh.V.row(mesh.F(f, 0));
  const Eigen::RowVector2d b = mesh.V.row(mesh.F(f, 1)) - a, c = mesh.V.row(mesh.F(f, 2)) - a;
  return b.x() * c.y() - b.y() * c.x();
}

absl::StatusOr<AnnulusTopology> AnalyzeAnnulus(TriMesh& mesh, const Ring* centre) {
  if (absl::Status s = CheckElements(mesh); !s.ok()) return s;
  absl::StatusOr<Eigen::MatrixX3i> nbr = FaceNeighbors(mesh.F);
  if (!nbr.ok()) return nbr.status();
  if (absl::Status s = OrientConsistently(mesh, *nbr); !s.ok()) return s;

  const int nv = static_cast<int>(mesh.V.rows());
  const int nf = static_cast<int>(mesh.F.rows());
  double total = 0.0;
  for (int f = 0; f < nf; ++f) total += TwiceSignedArea(mesh, f);
  if (total < 0) {
    mesh.F.col(1).swap(mesh.F.col(2));
    nbr->col(0).swap(nbr->col(2));
  }
  double abs_total = 0.0;
  for (int f = 0; f < nf; ++f) {
    const double a = TwiceSignedArea(mesh, f);
    if (a <= 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("face ", f, " is inverted relative to its neighbours: the mesh folds over itself"));
    }
    abs_total += a;
  }

  // Boundary edges have no neighbour; with faces counter-clockwise the region is on their left.
  std::vector<int> boundary_next(nv, -1);
  for (int f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      if ((*nbr)(f, k) >= 0) continue;
      const int a = mesh.F(f, k), b = mesh.F(f, (k + 1) % 3);
      if (boundary_next[a] >= 0) {
        return absl::InvalidArgumentError(
            absl::StrCat("vertex ", a, " is not manifold: two boundary loops pass through it"));
      }
      boundary_next[a] = b;
    }
  }
  if (absl::Status s = CheckVertexFans(mesh, *nbr); !s.ok()) return s;

  std::vector<std::vector<int>> loops;
  std::vector<char> visited(nv, 0);
  for (int v = 0; v < nv; ++v) {
    if (boundary_next[v] < 0 || visited[v]) continue;
    std::vector<int> loop;
    for (int u = v; !visited[u]; u = boundary_next[u]) {
      visited[u] = 1;
      loop.push_back(u);
    }
    loops.push_back(std::move(loop));
  }
  const size_t n_edges = (3 * static_cast<size_t>(nf) +
                          [&] {
                            size_t b = 0;
                            for (const auto& l : loops) b += l.size();
                            return b;
                          }()) /
                         2;
  const long euler = static_cast<long>(nv) - static_cast<long>(n_edges) + nf;
  if (loops.size() < 2) {
    return absl::InvalidArgumentError(absl::StrCat("mesh has ", loops.size(), " boundary loop",
                                                   loops.size() == 1 ? "" : "s",
                                                   ": an annulus has 2 (a region with m further obstacles 2 + m)"));
  }
  const long expected_euler = 2 - static_cast<long>(loops.size());
  if (euler != expected_euler) {
    return absl::InvalidArgumentError(absl::StrCat("mesh has Euler characteristic ", euler, ": a region with ",
                                                   loops.size(), " boundary loops has ", expected_euler,
                                                   " (the mesh has handles)"));
  }
  // One loop runs counter-clockwise (the outer one), every other clockwise; the largest of those
  // is the centre obstacle, as MakeRegion picks it.
  std::vector<double> area(loops.size());
  int outer = -1, inner = -1, counter = 0;
  for (size_t i = 0; i < loops.size(); ++i) {
    area[i] = LoopArea(mesh, loops[i]);
    if (area[i] > 0) {
      outer = static_cast<int>(i);
      ++counter;
    } else if (inner < 0 || -area[i] > -area[inner]) {
      inner = static_cast<int>(i);
    }
  }
  if (counter != 1 || inner < 0) {
    return absl::InvalidArgumentError("mesh boundary loops do not nest: it is not a planar annulus");
  }
  if (centre != nullptr && centre->rows() > 0) {
    // The loop that comes nearest the ring at any of 16 vertices spread along it: a loop with a
    // narrow part cut off runs partly along the part's mouth, away from the ring, but the rest of
    // it (all but a run of its vertices) still lies on the ring.
    double best = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < loops.size(); ++i) {
      if (area[i] > 0) continue;
      const size_t stride = std::max<size_t>(1, loops[i].size() / 16);
      for (size_t k = 0; k < loops[i].size(); k += stride) {
        const double d = DistanceToRing(*centre, mesh.V.row(loops[i][k]).transpose());
        if (d < best) best = d, inner = static_cast<int>(i);
      }
    }
  }
  AnnulusTopology topo;
  topo.outer_loop = loops[outer];
  topo.inner_loop = loops[inner];
  double enclosed = std::abs(area[outer]);
  for (size_t i = 0; i < loops.size(); ++i) {
    if (static_cast<int>(i) == outer) continue;
    enclosed -= std::abs(area[i]);
    if (static_cast<int>(i) != inner) topo.slit_loops.push_back(loops[i]);
  }
  // The further loops in a fixed order (by their lowest, then leftmost vertex), as a region lists
  // its obstacles, so that the order of the mesh's vertices does not decide their indices.
  auto lowest = [&](const std::vector<int>& loop) {
    Eigen::Vector2d best = mesh.V.row(loop[0]);
    for (int v : loop) {
      const Eigen::Vector2d p = mesh.V.row(v);
      if (p.y() < best.y() || (p.y() == best.y() && p.x() < best.x())) best = p;
    }
    return best;
  };
  std::stable_sort(topo.slit_loops.begin(), topo.slit_loops.end(), [&](const auto& a, const auto& b) {
    const Eigen::Vector2d la = lowest(a), lb = lowest(b);
    return la.y() != lb.y() ? la.y() < lb.y() : la.x() < lb.x();
  });
  if (std::abs(2.0 * enclosed - abs_total) > 1e-9 * abs_total) {
    return absl::InvalidArgumentError("mesh triangles overlap: their areas add up to more than the annulus they bound");
  }
  topo.boundary_label.assign(nv, kInterior);
  for (int v : topo.inner_loop) topo.boundary_label[v] = kInner;
  for (int v : topo.outer_loop) topo.boundary_label[v] = kOuter;
  for (size_t k = 0; k < topo.slit_loops.size(); ++k) {
    for (int v : topo.slit_loops[k]) topo.boundary_label[v] = SlitLabel(static_cast<int>(k));
  }
  return topo;
}

int SplitBoundaryTriangles(TriMesh& mesh, AnnulusTopology& topo) {
  const auto& label = topo.boundary_label;
  std::vector<int> targets;
  for (int f = 0; f < mesh.F.rows(); ++f) {
    const int l = label[mesh.F(f, 0)];
    if (l != kInterior && label[mesh.F(f, 1)] == l && label[mesh.F(f, 2)] == l) targets.push_back(f);
  }
  if (targets.empty()) return 0;
  // Only the neighbours of the targets are needed; an earlier split may have replaced one, in
  // which case it is found again among the faces it was split into.
  const Eigen::MatrixX3i nbr = *FaceNeighbors(mesh.F);
  const int nv0 = static_cast<int>(mesh.V.rows());
  std::vector<Eigen::RowVector2d> new_vertices;
  std::vector<Eigen::RowVector3i> faces(mesh.F.rows());
  for (int f = 0; f < mesh.F.rows(); ++f) faces[f] = mesh.F.row(f);
  std::vector<int> appended;  // faces added by splits
  auto add_face = [&](const Eigen::RowVector3i& t) {
    appended.push_back(static_cast<int>(faces.size()));
    faces.push_back(t);
  };
  auto add_vertex = [&](const Eigen::RowVector2d& p) {
    new_vertices.push_back(p);
    return nv0 + static_cast<int>(new_vertices.size()) - 1;
  };
  auto position = [&](int v) -> Eigen::RowVector2d {
    return v < nv0 ? Eigen::RowVector2d(mesh.V.row(v)) : new_vertices[v - nv0];
  };
  auto has_directed = [&](int g, int a, int b) {
    for (int k = 0; k < 3; ++k)
      if (faces[g][k] == a && faces[g][(k + 1) % 3] == b) return true;
    return false;
  };
  auto label_of = [&](int v) { return v < nv0 ? label[v] : kInterior; };

  for (int f : targets) {
    const Eigen::RowVector3i t = faces[f];
    // An earlier split may already have given this face a new interior vertex.
    if (label_of(t[0]) == kInterior || label_of(t[1]) != label_of(t[0]) || label_of(t[2]) != label_of(t[0])) {
      continue;
    }
    int interior_edges = 0, k_interior = -1;
    for (int k = 0; k < 3; ++k) {
      if (nbr(f, k) >= 0) {
        ++interior_edges;
        k_interior = k;
      }
    }
    if (interior_edges == 1) {
      // Ear: split the interior edge (x0 -> x1) and the neighbour across it.
      const int x0 = t[k_interior], x1 = t[(k_interior + 1) % 3], x2 = t[(k_interior + 2) % 3];
      int g = nbr(f, k_interior);
      if (!has_directed(g, x1, x0)) {
        g = -1;
        for (int h : appended)
          if (has_directed(h, x1, x0)) g = h;
        if (g < 0) continue;  // unreachable: the edge is interior
      }
      const Eigen::RowVector3i s = faces[g];
      int y = -1;
      for (int k = 0; k < 3; ++k)
        if (s[k] != x0 && s[k] != x1) y = s[k];
      const int m = add_vertex(0.5 * (position(x0) + position(x1)));
      faces[f] = Eigen::RowVector3i(x0, m, x2);
      add_face(Eigen::RowVector3i(m, x1, x2));
      faces[g] = Eigen::RowVector3i(x1, m, y);
      add_face(Eigen::RowVector3i(m, x0, y));
    } else {
      const int c = add_vertex((position(t[0]) + position(t[1]) + position(t[2])) / 3.0);
      faces[f] = Eigen::RowVector3i(t[0], t[1], c);
      add_face(Eigen::RowVector3i(t[1], t[2], c));
      add_face(Eigen::RowVector3i(t[2], t[0], c));
    }
  }
  mesh.V.conservativeResize(nv0 + new_vertices.size(), 2);
  for (size_t i = 0; i < new_vertices.size(); ++i) mesh.V.row(nv0 + i) = new_vertices[i];
  mesh.F.resize(faces.size(), 3);
  for (size_t f = 0; f < faces.size(); ++f) mesh.F.row(f) = faces[f];
  topo.boundary_label.resize(mesh.V.rows(), kInterior);
  return static_cast<int>(targets.size());
}

}  // namespace covplan
