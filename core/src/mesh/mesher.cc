#include "covplan/mesh/mesher.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <list>
#include <unordered_map>

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Delaunay_mesh_face_base_2.h>
#include <CGAL/Delaunay_mesh_size_criteria_2.h>
#include <CGAL/Delaunay_mesh_vertex_base_2.h>
#include <CGAL/Delaunay_mesher_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace covplan {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Delaunay_mesh_vertex_base_2<Kernel>;
using Fb = CGAL::Delaunay_mesh_face_base_2<Kernel>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using Cdt = CGAL::Constrained_Delaunay_triangulation_2<Kernel, Tds, CGAL::Exact_predicates_tag>;
using Point = Kernel::Point_2;

// The local edge-length bound: h0 everywhere except near the re-entrant corners of the region,
// where the harmonic functions the map is made of behave like d^(pi/omega) (d the distance to a
// corner of interior angle omega > pi). A uniform mesh then converges only like h^(2 pi/omega) in
// the energy (h^(4/3) at a rack's corner: the slit radii fell 2.5-fold per fourfold refinement);
// a mesh graded as h0 (d/R)^gamma, gamma > 1 - pi/omega, restores the h^2 rate (Babuska's
// grading) for a bounded number of extra vertices.
class SizeField {
 public:
  // Grades about every corner of `ring` (the region on its left) whose interior angle exceeds
  // kGradedAngle, within half its shorter edge.
  void AddCorners(const Ring& ring) {
    const Eigen::Index n = ring.rows();
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Vector2d prev = ring.row((i + n - 1) % n).transpose(), p = ring.row(i).transpose(),
                            next = ring.row((i + 1) % n).transpose();
      const Eigen::Vector2d a = p - prev, b = next - p;
      const double turn = std::atan2(Cross(a, b), a.dot(b));  // > 0 turning left
      const double omega = M_PI - turn;                       // the interior angle
      if (omega < kGradedAngle) continue;
      corners_.push_back(
          {p, kRadiusFraction * std::min(a.norm(), b.norm()), omega, 1.0 - kGradingMargin * M_PI / omega});
    }
  }

  // The edge-length bound away from the corners, metres; the graded neighbourhoods reach
  // kRadiusEdges x h0 at most.
  void SetBase(double h0) {
    h0_ = h0;
    cell_ = kRadiusEdges * h0;
    buckets_.clear();
    for (size_t k = 0; k < corners_.size(); ++k) {
      Corner& c = corners_[k];
      c.radius = std::min(c.reach, kRadiusEdges * h0);
      // Only corners whose neighbourhood is above the mesh's edges grade it.
      if (c.radius > h0) buckets_[Key(Cell(c.where.x()), Cell(c.where.y()))].push_back(static_cast<int>(k));
    }
  }

  // The edge-length bound at `x`, metres. Looks only at the corners of the 3 x 3 cells of side
  // 6 h0 about x (no neighbourhood reaches farther), so that a fence of many graded corners costs
  // no more per triangle than one of a few (measured: a comb of 333 teeth, 666 graded corners, at
  // 200k vertices: 1.29 s of meshing, 2.69 s with every corner looked at).
  double operator()(const Eigen::Vector2d& x) const {
    double h = h0_;
    const int64_t cx = Cell(x.x()), cy = Cell(x.y());
    for (int64_t i = cx - 1; i <= cx + 1; ++i) {
      for (int64_t j = cy - 1; j <= cy + 1; ++j) {
        const auto it = buckets_.find(Key(i, j));
        if (it == buckets_.end()) continue;
        for (int k : it->second) {
          const Corner& c = corners_[k];
          const double d = (x - c.where).norm();
          if (d < c.radius) h = std::min(h, h0_ * std::max(std::pow(d / c.radius, c.exponent), kFloor));
        }
      }
    }
    return h;
  }

  // The vertices the grading adds to a mesh of `density` vertices per unit area at h0: the
  // density goes as h^-2, so a corner's sector of angle omega and radius R adds
  // density x omega R^2 (1 / (2 - 2 gamma) - 1 / 2) (overlaps and the floor neglected).
  double ExtraVertices(double density) const {
    double extra = 0;
    for (const Corner& c : corners_) {
      if (c.radius > h0_) extra += density * c.omega * c.radius * c.radius * (0.5 / (1 - c.exponent) - 0.5);
    }
    return extra;
  }

 private:
  struct Corner {
    Eigen::Vector2d where;
    double reach;  // half the corner's shorter edge
    double omega;  // the interior angle
    double exponent;
    double radius = 0;
  };
  // Corners flatter than this have exponents pi/omega near 1: the uniform mesh's rate is nearly
  // kept, and grading the many corners of a polygonised circle would only add vertices.
  static constexpr double kGradedAngle = 1.25 * M_PI;
  static constexpr double kRadiusFraction = 0.5;
  static constexpr double kRadiusEdges = 6;
  // gamma = 1 - kGradingMargin * pi / omega: strictly above the bound 1 - pi/omega.
  static constexpr double kGradingMargin = 0.8;
  static constexpr double kFloor = 1e-3;  // never below h0 / 1000 (termination whatever the input)

  int64_t Cell(double v) const { return static_cast<int64_t>(std::floor(v / cell_)); }
  static uint64_t Key(int64_t i, int64_t j) {
    return static_cast<uint64_t>(i) * 0x9E3779B97F4A7C15ull ^ static_cast<uint64_t>(j);
  }

  double h0_ = 0;
  double cell_ = 1;
  std::vector<Corner> corners_;
  std::unordered_map<uint64_t, std::vector<int>> buckets_;  // active corners by cell
};

// CGAL's size criteria with the size bound read from a SizeField at the triangle's centroid.
class GradedCriteria : public CGAL::Delaunay_mesh_criteria_2<Cdt> {
 public:
  using Base = CGAL::Delaunay_mesh_criteria_2<Cdt>;
  using Quality = CGAL::Delaunay_mesh_size_criteria_2<Cdt>::Quality;

  GradedCriteria(double aspect_bound, const SizeField* field) : Base(aspect_bound), field_(field) {}

  class Is_bad : public Base::Is_bad {
   public:
    Is_bad(double aspect_bound, const SizeField* field, const Kernel& traits)
        : Base::Is_bad(aspect_bound, traits), field_(field) {}

    CGAL::Mesh_2::Face_badness operator()(const Quality q) const {
      if (q.size() > 1) return CGAL::Mesh_2::IMPERATIVELY_BAD;
      return q.sine() < this->B ? CGAL::Mesh_2::BAD : CGAL::Mesh_2::NOT_BAD;
    }

    CGAL::Mesh_2::Face_badness operator()(const Cdt::Face_handle& fh, Quality& q) const {
      const Point& pa = fh->vertex(0)->point();
      const Point& pb = fh->vertex(1)->point();
      const Point& pc = fh->vertex(2)->point();
      double e[3] = {CGAL::squared_distance(pb, pc), CGAL::squared_distance(pc, pa), CGAL::squared_distance(pa, pb)};
      std::sort(e, e + 3);
      const Eigen::Vector2d centroid((pa.x() + pb.x() + pc.x()) / 3, (pa.y() + pb.y() + pc.y()) / 3);
      const double h = (*field_)(centroid);
      q.second = e[2] / (h * h);
      if (q.size() > 1) {
        q.first = 1;  // the sine is not needed
        return CGAL::Mesh_2::IMPERATIVELY_BAD;
      }
      const double area = 2 * CGAL::area(pa, pb, pc);
      q.first = area * area / (e[2] * e[1]);  // the squared sine of the smallest angle
      return q.sine() < this->B ? CGAL::Mesh_2::BAD : CGAL::Mesh_2::NOT_BAD;
    }

   private:
    const SizeField* field_;
  };

  Is_bad is_bad_object() const { return Is_bad(this->bound(), field_, this->traits); }

 private:
  const SizeField* field_;
};

using Mesher = CGAL::Delaunay_mesher_2<Cdt, GradedCriteria>;

void InsertRing(Cdt& cdt, const Ring& ring) {
  std::vector<Point> points;
  points.reserve(ring.rows());
  for (Eigen::Index i = 0; i < ring.rows(); ++i) points.emplace_back(ring(i, 0), ring(i, 1));
  cdt.insert_constraint(points.begin(), points.end(), /*close=*/true);
}

// A point strictly inside the hole: the centroid of a face of the constrained triangulation of
// the rings that lies inside the interior ring (faces never straddle a constraint).
Point HoleSeed(const Cdt& cdt, const Ring& hole) {
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
    const Point c = CGAL::centroid(f->vertex(0)->point(), f->vertex(1)->point(), f->vertex(2)->point());
    if (PointInRing(hole, Eigen::Vector2d(c.x(), c.y()))) return c;
  }
  return Point(hole(0, 0), hole(0, 1));  // unreachable for a valid region
}

// Longest-edge bound giving about `target` vertices: equilateral triangles of edge l number
// 2N = A / (sqrt(3)/4 l^2); CGAL's bound caps the longest edge, so scale up by kEdgeRatio
// (measured: refined meshes have mean edge about 1/kEdgeRatio of the bound).
constexpr double kEdgeRatio = 1.48;

double SizeBound(double area, double target) { return kEdgeRatio * std::sqrt(2.0 * area / (std::sqrt(3.0) * target)); }

// The grading costs about half as many vertices again as SizeField::ExtraVertices counts: the
// angle bound keeps sizes from jumping, so the mesh coarsens only gradually past each graded
// neighbourhood (measured, slit_map_bench: with the count alone the warehouse came out 16 % over
// its target at 25k vertices and 7.6 % at 100k; with this factor 6 % and 0.4 %, the campus -5 %
// and -1 %).
constexpr double kGradingOvershoot = 1.5;

// The vertices per unit area of a uniform mesh under the bound: SizeBound's inverse.
double VertexDensity(double bound) { return 2.0 * kEdgeRatio * kEdgeRatio / (std::sqrt(3.0) * bound * bound); }

TriMesh Extract(const Cdt& cdt) {
  std::unordered_map<Cdt::Vertex_handle, int> index;
  std::vector<Eigen::RowVector2d> vertices;
  std::vector<Eigen::RowVector3i> faces;
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
    if (!f->is_in_domain()) continue;
    Eigen::RowVector3i t;
    for (int k = 0; k < 3; ++k) {
      auto [it, inserted] = index.try_emplace(f->vertex(k), static_cast<int>(vertices.size()));
      if (inserted) vertices.emplace_back(f->vertex(k)->point().x(), f->vertex(k)->point().y());
      t[k] = it->second;
    }
    faces.push_back(t);
  }
  TriMesh mesh;
  mesh.V.resize(vertices.size(), 2);
  for (size_t i = 0; i < vertices.size(); ++i) mesh.V.row(i) = vertices[i];
  mesh.F.resize(faces.size(), 3);
  for (size_t i = 0; i < faces.size(); ++i) mesh.F.row(i) = faces[i];
  return mesh;
}

// The narrowest gap between the two rings (a vertex of one to an edge of the other), metres, and
// where it is. For the error of a region whose geometry forces a mesh past its bound.
double NarrowestGap(const Region& region, Eigen::Vector2d* where) {
  double best = std::numeric_limits<double>::infinity();
  auto scan = [&](const Eigen::MatrixX2d& points, const Eigen::MatrixX2d& ring) {
    const Eigen::Index n = ring.rows();
    for (Eigen::Index i = 0; i < points.rows(); ++i) {
      const Eigen::Vector2d p = points.row(i).transpose();
      for (Eigen::Index k = 0; k < n; ++k) {
        const Eigen::Vector2d a = ring.row(k).transpose(), b = ring.row((k + 1) % n).transpose();
        const Eigen::Vector2d ab = b - a;
        const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0);
        const Eigen::Vector2d q = a + t * ab;
        const double d = (p - q).norm();
        if (d < best) best = d, *where = 0.5 * (p + q);
      }
    }
  };
  // Between each obstacle and the fence, and between every two obstacles.
  const std::vector<const Ring*> holes = HoleRings(region);
  for (size_t i = 0; i < holes.size(); ++i) {
    scan(*holes[i], region.outer);
    scan(region.outer, *holes[i]);
    for (size_t j = 0; j < holes.size(); ++j) {
      if (j != i) scan(*holes[i], *holes[j]);
    }
  }
  return best;
}

absl::StatusOr<TriMesh> Refine(const Region& region, double min_angle_degrees, const SizeField& field, int64_t cap,
                               int target_vertices, const Similarity& frame) {
  Cdt cdt;
  InsertRing(cdt, region.outer);
  std::list<Point> seeds;
  for (const Ring* hole : HoleRings(region)) InsertRing(cdt, *hole);
  for (const Ring* hole : HoleRings(region)) seeds.push_back(HoleSeed(cdt, *hole));
  const double s = std::sin(min_angle_degrees * M_PI / 180.0);
  Mesher mesher(cdt, GradedCriteria(s * s, &field));
  mesher.set_seeds(seeds.begin(), seeds.end(), /*mark=*/false);
  mesher.init();
  // Point by point, so a region whose geometry forces far more vertices than asked for (a gap
  // much narrower than the mesh's edges) stops at the bound instead of exhausting the machine.
  for (int64_t step = 1; !mesher.is_refinement_done(); ++step) {
    mesher.try_one_step_refine_mesh();
    if (step % 1024 == 0 && static_cast<int64_t>(cdt.number_of_vertices()) > cap) {
      Eigen::Vector2d where = Eigen::Vector2d::Zero();
      // In the metres of the site, whatever frame it was meshed in.
      const double gap = NarrowestGap(region, &where) / frame.scale;
      where = frame.ApplyInverse(where);
      return absl::InvalidArgumentError(absl::StrCat("region: meshing it for target_vertices ", target_vertices,
                                                     " needs more than ", cap, " vertices; its narrowest gap is ", gap,
                                                     " m, between boundaries near (", where.x(), ", ", where.y(),
                                                     "): widen the gap or simplify the rings"));
    }
  }
  return Extract(cdt);
}

// Splits every triangle into four similar ones at its edge midpoints: angles are kept exactly and
// boundary midpoints stay on the (straight) input edges.
TriMesh Subdivide(const TriMesh& mesh) {
  const int nv = static_cast<int>(mesh.V.rows());
  struct Edge {
    uint64_t key;
    int face, corner;
  };
  std::vector<Edge> edges;
  edges.reserve(3 * mesh.F.rows());
  for (int f = 0; f < mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const uint64_t a = mesh.F(f, k), b = mesh.F(f, (k + 1) % 3);
      edges.push_back({std::min(a, b) << 32 | std::max(a, b), f, k});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const Edge& x, const Edge& y) { return x.key < y.key; });
  Eigen::MatrixX3i mid(mesh.F.rows(), 3);  // midpoint vertex of edge k (corner k -> k+1)
  std::vector<Eigen::RowVector2d> points;
  for (size_t i = 0; i < edges.size(); ++i) {
    if (i == 0 || edges[i].key != edges[i - 1].key) {
      const int a = static_cast<int>(edges[i].key >> 32), b = static_cast<int>(edges[i].key & 0xffffffffu);
      points.push_back(0.5 * (mesh.V.row(a) + mesh.V.row(b)));
    }
    mid(edges[i].face, edges[i].corner) = nv + static_cast<int>(points.size()) - 1;
  }
  TriMesh out;
  out.V.resize(nv + points.size(), 2);
  out.V.topRows(nv) = mesh.V;
  for (size_t i = 0; i < points.size(); ++i) out.V.row(nv + i) = points[i];
  out.F.resize(4 * mesh.F.rows(), 3);
  for (int f = 0; f < mesh.F.rows(); ++f) {
    const int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
    const int ab = mid(f, 0), bc = mid(f, 1), ca = mid(f, 2);
    out.F.row(4 * f) << a, ab, ca;
    out.F.row(4 * f + 1) << ab, b, bc;
    out.F.row(4 * f + 2) << ca, bc, c;
    out.F.row(4 * f + 3) << ab, bc, ca;
  }
  return out;
}

// Above this many vertices, refinement is done at a quarter of the target and finished by one
// midpoint subdivision: CGAL's insertion order is cache-unfriendly at that size (measured, square
// frame at 1M vertices: 15.7 s direct, 2.4 to 2.9 s by a quarter-size refinement and subdivision).
constexpr int kDirectRefinementLimit = 300000;

// The most vertices a refinement may reach for a target: the boundary and awkward shapes make
// refinement overshoot (the retry below corrects that), but not by a factor of 8.
int64_t VertexCap(double target, int boundary) {
  return std::max<int64_t>(static_cast<int64_t>(8 * target) + 4 * boundary, 20000);
}

}  // namespace

absl::StatusOr<TriMesh> MeshRegion(const Region& region, const MeshOptions& options) {
  return MeshRegion(region, options, Similarity{});
}

absl::StatusOr<TriMesh> MeshRegion(const Region& region, const MeshOptions& options, const Similarity& frame) {
  if (options.target_vertices < 16 || options.target_vertices > 20'000'000) {
    return absl::InvalidArgumentError(
        absl::StrCat("vertices: ", options.target_vertices, " is outside the supported range 16..20000000"));
  }
  if (!(options.min_angle_degrees > 0 && options.min_angle_degrees <= 30)) {
    return absl::InvalidArgumentError(
        absl::StrCat("min_angle: ", options.min_angle_degrees, " degrees is outside (0, 30]"));
  }
  const double area = RegionArea(region);
  const bool subdivide = options.target_vertices > kDirectRefinementLimit;
  const double target = subdivide ? options.target_vertices / 4.0 : options.target_vertices;
  SizeField field;
  field.AddCorners(region.outer);
  int boundary = static_cast<int>(region.outer.rows());
  for (const Ring* hole : HoleRings(region)) {
    field.AddCorners(*hole);
    boundary += static_cast<int>(hole->rows());
  }
  // The grading's vertices come out of the target: the bound away from the corners is chosen for
  // what they leave (a fixed point: the graded neighbourhoods scale with the bound).
  double bound = SizeBound(area, target);
  for (int round = 0; round < 4; ++round) {
    field.SetBase(bound);
    const double extra = kGradingOvershoot * field.ExtraVertices(VertexDensity(bound));
    bound = SizeBound(area, std::max(target - extra, 0.25 * target));
  }
  field.SetBase(bound);
  const int64_t cap = VertexCap(target, boundary);
  absl::StatusOr<TriMesh> mesh = Refine(region, options.min_angle_degrees, field, cap, options.target_vertices, frame);
  if (!mesh.ok()) return mesh.status();
  // One correction when the region's shape made the estimate far off (thin parts, many corners),
  // unless the boundary alone already needs more vertices than asked for.
  const double ratio = static_cast<double>(mesh->V.rows()) / target;
  if ((ratio < 0.8 || ratio > 1.25) && boundary < 0.5 * target) {
    bound *= std::sqrt(ratio);
    field.SetBase(bound);
    mesh = Refine(region, options.min_angle_degrees, field, cap, options.target_vertices, frame);
    if (!mesh.ok()) return mesh.status();
  }
  return subdivide ? Subdivide(*mesh) : *std::move(mesh);
}

}  // namespace covplan
