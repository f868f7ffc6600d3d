#include "coverage/bar_preimage.h"

#include <algorithm>
#include <cmath>

#include "covplan/coverage/length_metric.h"
#include "covplan/geometry/region.h"

namespace covplan {
namespace {

constexpr double kTwoPi = 2 * M_PI;

}  // namespace

int BarPreimage::SlitSide(int face, int edge) const {
  // The face is on the left of its edge a -> b: inside the slit's circle when a -> b runs
  // counter-clockwise about the origin.
  const Eigen::Vector2d a = image_.row(faces_(face, edge)), b = image_.row(faces_(face, (edge + 1) % 3));
  return Cross(a, b) > 0 ? -1 : 1;
}

BarPreimage::BarPreimage(const AnnulusMap& map) {
  const TriMesh mesh = map.WorldMesh();
  world_ = mesh.V;
  image_ = map.AnnulusVertices();
  faces_ = mesh.F;
  sweep_ = map.SweepCoordinates();
  face_part_.resize(faces_.rows());
  for (Eigen::Index f = 0; f < faces_.rows(); ++f) face_part_[f] = map.FacePart(static_cast<int>(f));
  neighbours_ = *FaceNeighbors(faces_);  // the map's mesh is a manifold
  for (int f = 0; f < map.main_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = faces_(f, k), b = faces_(f, (k + 1) % 3);
      edges_.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(edges_.begin(), edges_.end());
  edges_.erase(std::unique(edges_.begin(), edges_.end()), edges_.end());
  // The grid: about two edges per cell.
  grid_n_ = std::max(1, static_cast<int>(std::sqrt(edges_.size() / 2.0)));
  grid_cell_ = 2.0 / grid_n_;
  auto cell_of = [&](double x) { return std::clamp(static_cast<int>((x + 1) / grid_cell_), 0, grid_n_ - 1); };
  std::vector<std::vector<int>> cells(static_cast<size_t>(grid_n_) * grid_n_);
  for (size_t e = 0; e < edges_.size(); ++e) {
    const Eigen::Vector2d a = image_.row(edges_[e].first), b = image_.row(edges_[e].second);
    for (int iy = cell_of(std::min(a.y(), b.y())); iy <= cell_of(std::max(a.y(), b.y())); ++iy) {
      for (int ix = cell_of(std::min(a.x(), b.x())); ix <= cell_of(std::max(a.x(), b.x())); ++ix) {
        cells[static_cast<size_t>(iy) * grid_n_ + ix].push_back(static_cast<int>(e));
      }
    }
  }
  grid_start_.assign(cells.size() + 1, 0);
  for (size_t c = 0; c < cells.size(); ++c) {
    grid_start_[c + 1] = grid_start_[c] + static_cast<int>(cells[c].size());
    grid_edges_.insert(grid_edges_.end(), cells[c].begin(), cells[c].end());
  }
  const double r0 = map.inner_radius();
  std::vector<char> seen(image_.rows(), 0);
  for (int f = 0; f < map.main_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = faces_(f, k);
      if (seen[v]) continue;
      seen[v] = 1;
      if (std::abs(image_.row(v).norm() - r0) <= 1e-9 * r0)
        inner_.emplace_back(WrapAngle(std::atan2(image_(v, 1), image_(v, 0))), v);
    }
  }
  std::sort(inner_.begin(), inner_.end());
  // The chart's boundary edges on the inner circle (a narrow part's mouth on it included) and on
  // each slit, with the side of the slit their face is on.
  main_faces_ = map.main_faces();
  labels_ = map.BoundaryLabels();
  slit_edges_.assign(map.slits().size(), {});
  for (int f = 0; f < main_faces_; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int g = neighbours_(f, k);
      if (g >= 0 && g < main_faces_) continue;
      const int a = faces_(f, k), b = faces_(f, (k + 1) % 3);
      const bool on_inner =
          std::abs(image_.row(a).norm() - r0) <= 1e-9 * r0 && std::abs(image_.row(b).norm() - r0) <= 1e-9 * r0;
      if (on_inner) {
        inner_edges_.push_back({f, k, 0});
      } else if (labels_[a] == labels_[b] && IsSlitLabel(labels_[a])) {
        slit_edges_[labels_[a] - kFirstSlit].push_back({f, k, SlitSide(f, k)});
      }
    }
  }
  edge_slit_.assign(edges_.size(), {-1, 0});
  for (size_t k = 0; k < slit_edges_.size(); ++k) {
    for (const BoundaryEdge& be : slit_edges_[k]) {
      const int a = faces_(be.face, be.edge), b = faces_(be.face, (be.edge + 1) % 3);
      const std::pair<int, int> key(std::min(a, b), std::max(a, b));
      const auto it = std::lower_bound(edges_.begin(), edges_.end(), key);
      if (it != edges_.end() && *it == key) edge_slit_[it - edges_.begin()] = {static_cast<int>(k), be.side};
    }
  }
  for (const NarrowPart& p : map.narrow_parts()) {
    Part part;
    part.ring = p.ring;
    part.start = p.angle_start;
    part.span = p.angle_end - p.angle_start;
    parts_.push_back(part);
  }
  for (Eigen::Index f = map.main_faces(); f < faces_.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int g = neighbours_(f, k);
      if (g >= 0 && g < map.main_faces()) parts_[face_part_[f]].mouth.push_back({static_cast<int>(f), k});
    }
  }
}

std::vector<Eigen::Vector2d> BarPreimage::LevelLine(int k, double level) const {
  std::vector<Eigen::Vector2d> out;
  const Part& part = parts_[k];
  // A vertex at the level counts as above it, so every face the line passes has two crossed edges.
  auto above = [&](int v) { return sweep_[v] >= level; };
  auto crossing = [&](int a, int b) {
    const double t = (level - sweep_[a]) / (sweep_[b] - sweep_[a]);
    return Eigen::Vector2d((world_.row(a) + t * (world_.row(b) - world_.row(a))).transpose());
  };
  int face = -1, entry = -1;
  for (const Part::MouthEdge& m : part.mouth) {
    const int a = faces_(m.face, m.edge), b = faces_(m.face, (m.edge + 1) % 3);
    if (above(a) == above(b)) continue;
    out.push_back(crossing(a, b));
    face = m.face;
    entry = m.edge;
    break;
  }
  for (size_t steps = 0; face >= 0 && steps < static_cast<size_t>(faces_.rows()); ++steps) {
    int exit = -1;
    for (int e = 0; e < 3; ++e) {
      if (e != entry && above(faces_(face, e)) != above(faces_(face, (e + 1) % 3))) exit = e;
    }
    if (exit < 0) break;
    const int a = faces_(face, exit), b = faces_(face, (exit + 1) % 3);
    out.push_back(crossing(a, b));
    const int next = neighbours_(face, exit);
    if (next < 0 || face_part_[next] != k) break;  // the far boundary (or, in rounding, the mouth)
    entry = -1;
    for (int e = 0; e < 3; ++e) {
      if (neighbours_(next, e) == face) entry = e;
    }
    face = next;
  }
  return out;
}

std::vector<Eigen::MatrixX2d> BarPreimage::Ray(double angle) const {
  const Eigen::Vector2d u(std::cos(angle), std::sin(angle));
  // Every vertex is on one side of the ray's line (one on it counts as left), so a face the line
  // passes has exactly two edges with ends on both sides: the walk enters by one, leaves by the
  // other, and its crossings are the ray's, exact for the piecewise-linear map.
  auto left = [&](int v) { return Cross(u, image_.row(v).transpose()) >= 0; };
  auto mixed = [&](int a, int b) { return left(a) != left(b); };
  auto along = [&](int a, int b) {  // where the line crosses edge a -> b, 0 at a
    const double ca = Cross(u, image_.row(a).transpose()), cb = Cross(u, image_.row(b).transpose());
    return ca == cb ? 0.0 : ca / (ca - cb);
  };
  auto crossing = [&](int a, int b) {
    const double t = along(a, b);
    return Eigen::Vector2d(((1 - t) * world_.row(a) + t * world_.row(b)).transpose());
  };
  auto ahead = [&](int a, int b) {  // the edge's crossing is on the ray, not behind the origin
    const double t = along(a, b);
    return ((1 - t) * image_.row(a) + t * image_.row(b)).dot(u.transpose()) > 0;
  };
  std::vector<std::vector<Eigen::Vector2d>> pieces(1);
  auto add = [&](const Eigen::Vector2d& p) {
    std::vector<Eigen::Vector2d>& piece = pieces.back();
    if (piece.empty() || (piece.back() - p).norm() > 1e-12 * (1 + p.norm())) piece.push_back(p);
  };
  // The start: the edge of the inner circle (or of a narrow part's mouth on it) the ray leaves.
  int face = -1, entry = -1;
  for (const BoundaryEdge& e : inner_edges_) {
    const int a = faces_(e.face, e.edge), b = faces_(e.face, (e.edge + 1) % 3);
    if (mixed(a, b) && ahead(a, b)) {
      face = e.face, entry = e.edge;
      add(crossing(a, b));
      break;
    }
  }
  for (size_t steps = 0; face >= 0 && steps < 4 * static_cast<size_t>(faces_.rows()); ++steps) {
    int exit = -1;
    for (int e = 0; e < 3; ++e) {
      if (e != entry && mixed(faces_(face, e), faces_(face, (e + 1) % 3))) exit = e;
    }
    if (exit < 0) break;
    const int a = faces_(face, exit), b = faces_(face, (exit + 1) % 3);
    add(crossing(a, b));
    const int next = neighbours_(face, exit);
    if (next >= 0 && next < main_faces_) {
      entry = -1;
      for (int e = 0; e < 3; ++e) {
        if (neighbours_(next, e) == face) entry = e;
      }
      face = next;
      continue;
    }
    // A boundary of the chart: the fence (or a mouth on it) ends the ray; a slit ends this piece,
    // and the ray goes on from the slit's other side, on the obstacle's far side in the world.
    const int label = labels_[a] == labels_[b] ? labels_[a] : kInterior;
    const int side = SlitSide(face, exit);
    face = -1;
    if (!IsSlitLabel(label)) break;
    for (const BoundaryEdge& e : slit_edges_[label - kFirstSlit]) {
      if (e.side == side) continue;
      const int p = faces_(e.face, e.edge), q = faces_(e.face, (e.edge + 1) % 3);
      if (mixed(p, q) && ahead(p, q)) {
        pieces.emplace_back();
        add(crossing(p, q));
        face = e.face, entry = e.edge;
        break;
      }
    }
  }
  // Through a narrow part whose mouth's arc holds the angle: its level line, from the mouth on.
  for (size_t k = 0; k < parts_.size(); ++k) {
    const Part& part = parts_[k];
    const double level = std::remainder(angle - part.start, kTwoPi) / part.span;
    if (!(level > 0 && level < 1)) continue;
    std::vector<Eigen::Vector2d> line = LevelLine(static_cast<int>(k), level);
    if (line.empty()) continue;
    if (part.ring == kOuter) {
      std::vector<Eigen::Vector2d>& points = pieces.back();
      if (!points.empty() && (points.back() - line.front()).norm() <= 1e-9 * (1 + line.front().norm()))
        points.pop_back();
      points.insert(points.end(), line.begin(), line.end());
    } else {
      std::vector<Eigen::Vector2d>& points = pieces.front();
      std::reverse(line.begin(), line.end());
      if (!points.empty() && (points.front() - line.back()).norm() <= 1e-9 * (1 + line.back().norm())) line.pop_back();
      points.insert(points.begin(), line.begin(), line.end());
    }
  }
  std::vector<Eigen::MatrixX2d> out;
  for (const std::vector<Eigen::Vector2d>& piece : pieces) {
    if (piece.size() < 2) continue;
    Eigen::MatrixX2d m(piece.size(), 2);
    for (size_t i = 0; i < piece.size(); ++i) m.row(i) = piece[i].transpose();
    out.push_back(std::move(m));
  }
  return out;
}

std::vector<Eigen::Vector2d> BarPreimage::InnerArc(double from, double to) const {
  std::vector<Eigen::Vector2d> out;
  if (inner_.empty() || from == to) return out;
  const bool forward = to > from;
  const double lo = forward ? from : to, span = std::abs(to - from);
  // Vertices at angle lo + t, 0 < t < span, taken round the turn as often as the arc goes.
  std::vector<std::pair<double, int>> hits;
  for (const auto& [angle, v] : inner_) {
    for (double t = WrapAngle(angle - lo); t < span; t += kTwoPi) {
      if (t > 0) hits.emplace_back(t, v);
    }
  }
  std::sort(hits.begin(), hits.end());
  if (!forward) std::reverse(hits.begin(), hits.end());
  for (const auto& [t, v] : hits) out.push_back(world_.row(v).transpose());
  return out;
}

std::vector<BarPreimage::Crossing> BarPreimage::Crossings(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
  struct Hit {
    double s;
    Eigen::Vector2d world;
    int edge;
  };
  std::vector<Hit> hits;
  const Eigen::Vector2d ab = b - a;
  if (!(ab.norm() > 0)) return {};
  auto cell_of = [&](double x) { return std::clamp(static_cast<int>((x + 1) / grid_cell_), 0, grid_n_ - 1); };
  // The edges of the grid cells the segment's bounding box covers; an edge in several cells is
  // found more than once, its crossings coincide and go below.
  for (int iy = cell_of(std::min(a.y(), b.y())); iy <= cell_of(std::max(a.y(), b.y())); ++iy) {
    for (int ix = cell_of(std::min(a.x(), b.x())); ix <= cell_of(std::max(a.x(), b.x())); ++ix) {
      const size_t c = static_cast<size_t>(iy) * grid_n_ + ix;
      for (int k = grid_start_[c]; k < grid_start_[c + 1]; ++k) {
        const auto [p, q] = edges_[grid_edges_[k]];
        const Eigen::Vector2d pa = image_.row(p), pq = image_.row(q).transpose() - pa;
        const double denom = Cross(ab, pq);
        if (denom == 0) continue;
        const Eigen::Vector2d d = pa - a;
        const double s = Cross(d, pq) / denom;  // along a -> b
        const double t = Cross(d, ab) / denom;  // along the edge
        if (!(s > 0 && s < 1 && t >= 0 && t <= 1)) continue;
        hits.push_back({s, ((1 - t) * world_.row(p) + t * world_.row(q)).transpose(), grid_edges_[k]});
      }
    }
  }
  std::sort(hits.begin(), hits.end(), [](const Hit& x, const Hit& y) { return x.s < y.s; });
  // An edge found in several cells, or two edges met at their shared vertex: one point.
  std::vector<Hit> kept;
  for (const Hit& h : hits) {
    if (!kept.empty() && h.s - kept.back().s <= 1e-12 &&
        (h.edge == kept.back().edge || edge_slit_[h.edge].first < 0 || edge_slit_[kept.back().edge].first < 0)) {
      continue;
    }
    kept.push_back(h);
  }
  // A slit's two sides are chords of the same arc, so their crossings lie a sagitta apart in
  // either order: the side the segment comes from goes first (inside the circle when it runs
  // outwards).
  std::vector<Crossing> out;
  for (size_t i = 0; i < kept.size(); ++i) {
    const auto [slit, side] = edge_slit_[kept[i].edge];
    if (slit >= 0 && i + 1 < kept.size() && edge_slit_[kept[i + 1].edge].first == slit &&
        edge_slit_[kept[i + 1].edge].second == -side) {
      const Eigen::Vector2d at = a + kept[i].s * ab;
      const int first_side = at.dot(ab) > 0 ? -1 : 1;
      const Hit& near = side == first_side ? kept[i] : kept[i + 1];
      const Hit& far = side == first_side ? kept[i + 1] : kept[i];
      out.push_back({near.world, false});
      out.push_back({far.world, true});
      ++i;
      continue;
    }
    out.push_back({kept[i].world, false});
  }
  return out;
}

}  // namespace covplan
