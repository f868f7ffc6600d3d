#include "covplan/coverage/pushed_mass.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace covplan {
namespace {

constexpr double kTwoPi = 2 * M_PI;
// A cumulative bin with more elements ending inside it than this is halved.
constexpr size_t kMaxPartialEntries = 48;

Eigen::Vector2d Direction(double angle) { return {std::cos(angle), std::sin(angle)}; }

// A convex polygon in an element's reference coordinates: the triangle cut by up to two lines.
struct Piece {
  std::array<Eigen::Vector2d, 6> v;
  int n = 0;
};

Piece ReferenceTriangle() {
  Piece p;
  p.n = 3;
  p.v[0] = {0, 0};
  p.v[1] = {1, 0};
  p.v[2] = {0, 1};
  return p;
}

// Keeps the part where side * (c0 + c1 l1 + c2 l2) <= 0.
Piece Clip(const Piece& in, double c0, double c1, double c2, double side) {
  Piece out;
  std::array<double, 6> g;
  int kept = 0;
  for (int i = 0; i < in.n; ++i) {
    g[i] = side * (c0 + c1 * in.v[i].x() + c2 * in.v[i].y());
    kept += g[i] <= 0;
  }
  if (kept == in.n) return in;
  if (kept == 0) {
    bool touches = false;  // a vertex exactly on the line keeps a sliver of no area: none
    for (int i = 0; i < in.n; ++i) touches |= g[i] == 0;
    if (!touches) return out;
  }
  for (int i = 0; i < in.n; ++i) {
    const int j = (i + 1) % in.n;
    if (g[i] <= 0) out.v[out.n++] = in.v[i];
    if ((g[i] < 0 && g[j] > 0) || (g[i] > 0 && g[j] < 0)) {
      out.v[out.n++] = in.v[i] + (g[i] / (g[i] - g[j])) * (in.v[j] - in.v[i]);
    }
  }
  return out;
}

// How an element's points get their annulus angle.
enum class SweepKind : uint8_t {
  kImage,   // by their image in Xi: a ray cuts the element along a straight line
  kLinear,  // by an angle linear on the element: a narrow part's sweep, or a flat image's angles
};

struct SweepElement {
  SweepKind kind = SweepKind::kImage;
  int part = -1;  // narrow part, or -1 in the conformal chart
  // Radial shell of the cells its pieces go to: one per element, never per piece, so that a
  // bin's cells cut by a bar are the whole cells' sub-populations key by key (Split subtracts).
  int shell = 0;
  double lo = 0, width = 0;       // unwrapped angular span [lo, lo + width], lo in [0, 2 pi)
  double wrap_base = 0;           // mass below 2 pi (the whole mass unless the span passes it)
  Eigen::Vector2d o, e1, e2;      // kImage: image corners o, o + e1, o + e2
  double a0 = 0, a1 = 0, a2 = 0;  // kLinear: angle(l) = a0 + a1 l1 + a2 l2, unwrapped like lo
  double radius = 1;              // kLinear: the radius of Xi its points go to
  Eigen::Vector2d x0, x1, x2;     // world(l) = x0 + x1 l1 + x2 l2
};

// Coefficients of the function whose sign tells which side of angle x (direction u) a point of s
// lies on (<= 0 below x), for x inside s's span (unwrapped like it).
std::array<double, 3> SideOf(const SweepElement& s, double x, const Eigen::Vector2d& u) {
  if (s.kind == SweepKind::kLinear) return {s.a0 - x, s.a1, s.a2};
  return {Cross(u, s.o), Cross(u, s.e1), Cross(u, s.e2)};
}

// The element's piece at unwrapped angles in [a, b] (its span shifted by `shift`); ua and ub are
// the directions of a and b (callers cutting many elements at the same angles compute them once).
Piece Wedge(const SweepElement& s, double shift, double a, double b, const Eigen::Vector2d& ua,
            const Eigen::Vector2d& ub) {
  Piece p = ReferenceTriangle();
  SweepElement t = s;
  t.a0 += shift;
  const double lo = s.lo + shift, hi = lo + s.width;
  if (a > lo) {
    const std::array<double, 3> c = SideOf(t, a, ua);
    p = Clip(p, c[0], c[1], c[2], -1.0);
  }
  if (b < hi && p.n >= 3) {
    const std::array<double, 3> c = SideOf(t, b, ub);
    p = Clip(p, c[0], c[1], c[2], 1.0);
  }
  return p;
}
Piece Wedge(const SweepElement& s, double shift, double a, double b) {
  return Wedge(s, shift, a, b, Direction(a), Direction(b));
}

// Running weighted statistics of a cell: mass, centres and spreads (merged by the parallel axis
// rule, which keeps the digits of a small spread far from the origin).
struct CellStats {
  double mass = 0;    // every piece, negative rounding included
  double weight = 0;  // the positive pieces, which carry the moments
  Eigen::Vector2d annulus = Eigen::Vector2d::Zero(), world = Eigen::Vector2d::Zero();
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
  double spread = 0;

  void Add(double m, const Eigen::Vector2d& w, double w_spread, const Eigen::Vector2d& x, const Eigen::Matrix2d& cov) {
    mass += m;
    if (!(m > 0)) return;
    const double total = weight + m, a = weight / total, b = m / total;
    const Eigen::Vector2d dw = w - annulus, dx = x - world;
    spread = a * spread + b * w_spread + a * b * dw.squaredNorm();
    covariance = a * covariance + b * cov + a * b * dx * dx.transpose();
    annulus += b * dw;
    world += b * dx;
    weight = total;
  }

  // This population with `part` (a sub-population of it) taken out.
  CellStats Without(const CellStats& part) const {
    CellStats rest;
    rest.mass = mass - part.mass;
    rest.weight = weight - part.weight;
    if (!(rest.weight > 1e-12 * weight)) {
      rest.weight = 0;
      if (std::abs(rest.mass) <= 1e-12 * std::abs(mass)) rest.mass = 0;
      return rest;
    }
    const double a = part.weight / weight, b = rest.weight / weight;
    rest.annulus = annulus + (a / b) * (annulus - part.annulus);
    rest.world = world + (a / b) * (world - part.world);
    const Eigen::Vector2d dpw = part.annulus - annulus, drw = rest.annulus - annulus;
    const Eigen::Vector2d dpx = part.world - world, drx = rest.world - world;
    rest.spread = std::max(0.0, (spread - a * (part.spread + dpw.squaredNorm())) / b - drw.squaredNorm());
    rest.covariance = (covariance - a * (part.covariance + dpx * dpx.transpose())) / b - drx * drx.transpose();
    return rest;
  }
};

}  // namespace

struct PushedMass::State {
  double r0 = 0, total = 0, error_bound = 0;
  int shells = 0;
  int parts = 0;
  std::vector<MassElement> elements;
  std::vector<SweepElement> sweep;
  // The cumulative table: bin edges (adaptive), the cumulative mass at each edge, and per bin the
  // elements that overlap it with their mass below its lower edge.
  std::vector<double> edges;
  std::vector<double> cdf;
  std::vector<int> entry_start;
  std::vector<std::pair<int, double>> entries;
  // Quadrature cells on equal bins, and the elements overlapping each of those bins.
  int cell_bins = 0;
  std::vector<MassNode> cells;
  std::vector<int> cell_start;
  std::vector<MassNode> summaries;
  std::vector<int> key_cell;  // per bin and (shell, part) key: the index of its cell, -1 if empty
  std::vector<int> bin_elements_start, bin_elements;

  // Mass of element i at unwrapped angles below x (direction u).
  double Below(int i, double x, const Eigen::Vector2d& u) const {
    const SweepElement& s = sweep[i];
    if (x <= s.lo) return 0;
    const double m = elements[i].mass;
    if (x >= s.lo + s.width) return m;
    const std::array<double, 3> c = SideOf(s, x, u);
    const Piece p = Clip(ReferenceTriangle(), c[0], c[1], c[2], 1.0);
    if (p.n < 3) return 0;
    return std::clamp(elements[i].IntegrateMass(p.v.data(), p.n), std::min(0.0, m), std::max(0.0, m));
  }
  double Below(int i, double x) const { return Below(i, x, Direction(x)); }
  // Mass of element i at angles in [0, theta) (direction u), theta in [0, 2 pi].
  double G(int i, double theta, const Eigen::Vector2d& u) const {
    return Below(i, theta, u) + Below(i, theta + kTwoPi, u) - sweep[i].wrap_base;
  }
  double G(int i, double theta) const { return G(i, theta, Direction(theta)); }

  // Calls visit(bin) for each bin of `edges` (a sorted partition of [0, 2 pi]) the span overlaps.
  template <class Visit>
  static void Overlaps(const std::vector<double>& edge, const SweepElement& s, Visit&& visit) {
    const int bins = static_cast<int>(edge.size()) - 1;
    auto range = [&](double a, double b) {
      if (!(b > 0) || !(a < kTwoPi)) return;
      int first = static_cast<int>(std::upper_bound(edge.begin(), edge.end(), std::max(a, 0.0)) - edge.begin()) - 1;
      first = std::clamp(first, 0, bins - 1);
      for (int k = first; k < bins && edge[k] < b; ++k) visit(k);
    };
    range(s.lo, s.lo + s.width);
    if (s.lo + s.width > kTwoPi) range(s.lo - kTwoPi, s.lo + s.width - kTwoPi);
  }

  // Cells of one bin, keyed by (shell, part): a flat array, parts after the chart.
  struct Cells {
    std::vector<CellStats> stats;
    int shells = 0;
    Cells(int shells_, int parts) : stats(static_cast<size_t>(shells_) * (parts + 1)), shells(shells_) {}
    CellStats& at(int shell, int part) { return stats[static_cast<size_t>(part + 1) * shells + shell]; }
  };
  Cells NewCells() const { return Cells(shells, parts); }

  // Adds piece p (in element i's reference coordinates, its span shifted by `shift`) to `out`.
  void AddPiece(int i, double shift, const Piece& p, Cells& out) const {
    if (p.n < 3) return;
    const SweepElement& s = sweep[i];
    const PieceMoments pm = elements[i].Integrate(p.v.data(), p.n);
    if (pm.mass == 0) return;
    Eigen::Matrix2d jx;
    jx << s.x1, s.x2;
    const Eigen::Vector2d world = s.x0 + jx * pm.mean;
    const Eigen::Matrix2d cov = jx * pm.covariance * jx.transpose();
    Eigen::Vector2d w;
    double spread = 0;
    if (s.kind == SweepKind::kImage) {
      Eigen::Matrix2d jw;
      jw << s.e1, s.e2;
      w = s.o + jw * pm.mean;
      spread = (jw * pm.covariance * jw.transpose()).trace();
    } else {
      const double angle = s.a0 + shift + s.a1 * pm.mean.x() + s.a2 * pm.mean.y();
      const Eigen::Vector2d grad(s.a1, s.a2);
      w = s.radius * Direction(angle);
      spread = s.radius * s.radius * grad.dot(pm.covariance * grad);
    }
    out.at(s.shell, s.part).Add(pm.mass, w, spread, world, cov);
  }
  // The piece of element i in the unwrapped wedge [a, b] (its span shifted by `shift`) to `out`.
  void AddPiece(int i, double shift, double a, double b, Cells& out) const {
    const SweepElement& s = sweep[i];
    const double lo = s.lo + shift;
    if (!(b > lo) || !(a < lo + s.width)) return;
    AddPiece(i, shift, Wedge(s, shift, a, b), out);
  }

  // Appends the non-empty cells as nodes; `whole` (one per key, or null) names each node's whole
  // cell.
  static void Emit(const std::vector<CellStats>& cells, double r0, std::vector<MassNode>& out, const int* whole) {
    for (size_t key = 0; key < cells.size(); ++key) {
      const CellStats& c = cells[key];
      if (c.mass == 0) continue;
      MassNode n;
      n.mass = c.mass;
      n.annulus = ClampToAnnulus(c.annulus, r0);  // a thin wedge's centre may sit inside the chord
      n.world = c.world;
      n.covariance = c.covariance;
      n.annulus_spread = c.spread;
      n.polar = MakePolarPoint(n.annulus, r0);
      n.cell = whole ? whole[key] : -1;
      out.push_back(n);
    }
  }
};

PushedMass::PushedMass(std::unique_ptr<State> state) : state_(std::move(state)) {}
PushedMass::PushedMass(PushedMass&&) noexcept = default;
PushedMass& PushedMass::operator=(PushedMass&&) noexcept = default;
PushedMass::~PushedMass() = default;

absl::StatusOr<PushedMass> PushedMass::Build(const AnnulusMap& map, const MassElements& elements,
                                             const PushedMassOptions& options) {
  if (options.cdf_bins < 8 || options.cell_bins < 8 || options.radial_shells < 1) {
    return absl::InvalidArgumentError("pushed mass: at least 8 bins and one shell");
  }
  const TriMesh world = map.WorldMesh();
  const Eigen::MatrixX2d& image = map.AnnulusVertices();
  const Eigen::VectorXd& sweep = map.SweepCoordinates();
  auto state = std::make_unique<State>();
  State& st = *state;
  st.r0 = map.inner_radius();
  st.shells = options.radial_shells;
  st.parts = static_cast<int>(map.narrow_parts().size());
  st.elements = elements.elements();
  st.error_bound = elements.error_bound();
  const int ne = static_cast<int>(st.elements.size());
  st.sweep.resize(ne);
  for (int i = 0; i < ne; ++i) {
    const MassElement& e = st.elements[i];
    if (e.face < 0 || e.face >= world.F.rows())
      return absl::InvalidArgumentError("pushed mass: element outside the mesh");
    SweepElement& s = st.sweep[i];
    const Eigen::Matrix<double, 3, 2>& c = e.corners;
    const int f = e.face;
    // The element's corners as offsets from the face's first vertex: a crowded image keeps its digits.
    auto offsets = [&](const Eigen::MatrixX2d& m) {
      const Eigen::Vector2d p0 = m.row(world.F(f, 0)), d1 = m.row(world.F(f, 1)).transpose() - p0,
                            d2 = m.row(world.F(f, 2)).transpose() - p0;
      std::array<Eigen::Vector2d, 3> d;
      for (int k = 0; k < 3; ++k) d[k] = c(k, 0) * d1 + c(k, 1) * d2;
      return d;
    };
    const std::array<Eigen::Vector2d, 3> dx = offsets(world.V);
    s.x0 = world.V.row(world.F(f, 0)).transpose() + dx[0];
    s.x1 = dx[1] - dx[0];
    s.x2 = dx[2] - dx[0];
    s.part = map.FacePart(f);
    std::array<double, 3> angle;
    if (s.part < 0) {
      const std::array<Eigen::Vector2d, 3> dw = offsets(image);
      s.o = image.row(world.F(f, 0)).transpose() + dw[0];
      s.e1 = dw[1] - dw[0];
      s.e2 = dw[2] - dw[0];
      const Eigen::Vector2d corner[3] = {s.o, s.o + s.e1, s.o + s.e2};
      for (int k = 0; k < 3; ++k) angle[k] = std::atan2(corner[k].y(), corner[k].x());
      for (int k = 1; k < 3; ++k) angle[k] = angle[0] + std::remainder(angle[k] - angle[0], kTwoPi);
      const double lo = std::min({angle[0], angle[1], angle[2]}), hi = std::max({angle[0], angle[1], angle[2]});
      if (!(Cross(s.e1, s.e2) > 0) || hi - lo >= M_PI) {
        // An image with no area in double precision: its mass goes along its angular interval.
        s.kind = SweepKind::kLinear;
        s.radius = (corner[0].norm() + corner[1].norm() + corner[2].norm()) / 3;
        s.a0 = angle[0];
        s.a1 = angle[1] - angle[0];
        s.a2 = angle[2] - angle[0];
      }
    } else {
      const NarrowPart& part = map.narrow_parts()[s.part];
      const double span = part.angle_end - part.angle_start;
      const double sv[3] = {sweep[world.F(f, 0)], sweep[world.F(f, 1)], sweep[world.F(f, 2)]};
      const double d1 = sv[1] - sv[0], d2 = sv[2] - sv[0];
      for (int k = 0; k < 3; ++k) angle[k] = part.angle_start + span * (sv[0] + c(k, 0) * d1 + c(k, 1) * d2);
      s.kind = SweepKind::kLinear;
      s.radius = part.ring == kOuter ? 1.0 : st.r0;
      s.a0 = angle[0];
      s.a1 = angle[1] - angle[0];
      s.a2 = angle[2] - angle[0];
    }
    const double lo = std::min({angle[0], angle[1], angle[2]}), hi = std::max({angle[0], angle[1], angle[2]});
    s.lo = WrapAngle(lo);
    s.width = hi - lo;
    s.a0 += s.lo - lo;  // kLinear: the same unwrapping as lo
    if (s.kind == SweepKind::kImage) {
      const double level = std::log(std::max((s.o + (s.e1 + s.e2) / 3).norm(), st.r0) / st.r0) / -std::log(st.r0);
      s.shell = std::clamp(static_cast<int>(level * st.shells), 0, st.shells - 1);
    } else {
      s.shell = s.radius >= 1 ? st.shells - 1 : 0;
    }
  }
  for (int i = 0; i < ne; ++i) {
    SweepElement& s = st.sweep[i];
    // G adds the mass below theta + 2 pi: the whole element unless its span passes 2 pi.
    s.wrap_base = s.lo + s.width > kTwoPi ? st.Below(i, kTwoPi) : st.elements[i].mass;
  }

  // The cumulative table: equal bins, halved where many elements meet.
  std::vector<std::vector<int>> lists(options.cdf_bins);
  {
    std::vector<double> uniform(options.cdf_bins + 1);
    for (int b = 0; b <= options.cdf_bins; ++b) uniform[b] = kTwoPi * b / options.cdf_bins;
    uniform.back() = kTwoPi;
    for (int i = 0; i < ne; ++i) State::Overlaps(uniform, st.sweep[i], [&](int k) { lists[k].push_back(i); });
    auto overlaps = [&](int i, double a, double b) {
      const SweepElement& s = st.sweep[i];
      return (s.lo < b && s.lo + s.width > a) ||
             (s.lo + s.width > kTwoPi && s.lo - kTwoPi < b && s.lo + s.width - kTwoPi > a);
    };
    auto covers = [&](int i, double a, double b) {
      const SweepElement& s = st.sweep[i];
      return (s.lo <= a && s.lo + s.width >= b) || (s.lo - kTwoPi <= a && s.lo + s.width - kTwoPi >= b);
    };
    st.edges.push_back(0);
    std::vector<std::vector<int>> final_lists;
    // A bin is halved while more than kMaxPartialEntries of its elements end inside it: those are
    // what halving sorts out (an element spanning the whole bin is in both halves anyway).
    auto refine = [&](auto&& self, double a, double b, std::vector<int> list, int depth) -> void {
      size_t partial = 0;
      for (int i : list) partial += !covers(i, a, b);
      if (partial > kMaxPartialEntries && depth < 40 && b - a > 1e-15) {
        const double m = 0.5 * (a + b);
        std::vector<int> left, right;
        for (int i : list) {
          if (overlaps(i, a, m)) left.push_back(i);
          if (overlaps(i, m, b)) right.push_back(i);
        }
        self(self, a, m, std::move(left), depth + 1);
        self(self, m, b, std::move(right), depth + 1);
        return;
      }
      st.edges.push_back(b);
      final_lists.push_back(std::move(list));
    };
    for (int k = 0; k < options.cdf_bins; ++k) refine(refine, uniform[k], uniform[k + 1], std::move(lists[k]), 0);
    st.edges.back() = kTwoPi;
    lists = std::move(final_lists);
  }
  const int bins = static_cast<int>(lists.size());
  st.entry_start.assign(bins + 1, 0);
  for (int b = 0; b < bins; ++b) st.entry_start[b + 1] = st.entry_start[b] + static_cast<int>(lists[b].size());
  st.entries.reserve(st.entry_start.back());
  st.cdf.assign(bins + 1, 0.0);
  long double running = 0;
  for (int b = 0; b < bins; ++b) {
    long double add = 0;
    for (int i : lists[b]) {
      const double below = st.G(i, st.edges[b]);
      st.entries.emplace_back(i, below);
      add += static_cast<long double>(st.G(i, st.edges[b + 1])) - below;
    }
    running += add;
    st.cdf[b + 1] = static_cast<double>(running);
  }
  st.total = st.cdf.back();
  if (!(st.total > 0) || !std::isfinite(st.total)) {
    return absl::InvalidArgumentError("density: total mass on the region is zero (the density vanishes there)");
  }

  // Quadrature cells on equal bins.
  st.cell_bins = options.cell_bins;
  const double width = kTwoPi / st.cell_bins;
  std::vector<double> cell_edges(st.cell_bins + 1);
  for (int b = 0; b <= st.cell_bins; ++b) cell_edges[b] = width * b;
  cell_edges.back() = kTwoPi;
  std::vector<std::vector<int>> in_bin(st.cell_bins);
  for (int i = 0; i < ne; ++i) State::Overlaps(cell_edges, st.sweep[i], [&](int k) { in_bin[k].push_back(i); });
  st.bin_elements_start.assign(st.cell_bins + 1, 0);
  st.cell_start.assign(st.cell_bins + 1, 0);
  for (int k = 0; k < st.cell_bins; ++k) {
    st.bin_elements_start[k + 1] = st.bin_elements_start[k] + static_cast<int>(in_bin[k].size());
    st.bin_elements.insert(st.bin_elements.end(), in_bin[k].begin(), in_bin[k].end());
    State::Cells cells = st.NewCells();
    for (int i : in_bin[k]) {
      st.AddPiece(i, 0.0, k * width, (k + 1) * width, cells);
      st.AddPiece(i, -kTwoPi, k * width, (k + 1) * width, cells);
    }
    const size_t keys = cells.stats.size();
    for (size_t key = 0; key < keys; ++key) {
      st.key_cell.push_back(cells.stats[key].mass == 0
                                ? -1
                                : static_cast<int>(st.cells.size()) +
                                      static_cast<int>(std::count_if(cells.stats.begin(), cells.stats.begin() + key,
                                                                     [](const CellStats& c) { return c.mass != 0; })));
    }
    State::Emit(cells.stats, st.r0, st.cells, &st.key_cell[k * keys]);
    st.cell_start[k + 1] = static_cast<int>(st.cells.size());
    CellStats merged;
    for (int c = st.cell_start[k]; c < st.cell_start[k + 1]; ++c) {
      const MassNode& n = st.cells[c];
      merged.Add(n.mass, n.annulus, n.annulus_spread, n.world, n.covariance);
    }
    std::vector<MassNode> one;
    State::Emit({merged}, st.r0, one, nullptr);
    st.summaries.push_back(one.empty() ? MassNode() : one[0]);
  }
  return PushedMass(std::move(state));
}

double PushedMass::total() const { return state_->total; }
double PushedMass::inner_radius() const { return state_->r0; }
double PushedMass::error_bound() const { return state_->error_bound; }
int PushedMass::cell_bins() const { return state_->cell_bins; }
double PushedMass::cell_bin_width() const { return kTwoPi / state_->cell_bins; }
const std::vector<MassNode>& PushedMass::cells() const { return state_->cells; }
const std::vector<int>& PushedMass::bin_start() const { return state_->cell_start; }
const std::vector<MassNode>& PushedMass::bin_summaries() const { return state_->summaries; }

double PushedMass::Cumulative(double theta) const {
  const State& st = *state_;
  if (!(theta > 0)) return 0;
  if (theta >= kTwoPi) return st.total;
  const int bins = static_cast<int>(st.edges.size()) - 1;
  const int b = std::clamp(
      static_cast<int>(std::upper_bound(st.edges.begin(), st.edges.end(), theta) - st.edges.begin()) - 1, 0, bins - 1);
  const Eigen::Vector2d u = Direction(theta);
  long double value = st.cdf[b];
  for (int e = st.entry_start[b]; e < st.entry_start[b + 1]; ++e) {
    const auto& [i, at_edge] = st.entries[e];
    value += static_cast<long double>(st.G(i, theta, u)) - at_edge;
  }
  return static_cast<double>(value);
}

double PushedMass::Unwrapped(double x) const {
  // The turn count and the wrapped angle from one floor, so that x and x + 2 pi differ by one turn.
  double turns = std::floor(x / kTwoPi);
  double w = x - turns * kTwoPi;
  if (w < 0) w += kTwoPi, turns -= 1;
  if (w >= kTwoPi) w -= kTwoPi, turns += 1;
  return Cumulative(w) + turns * state_->total;
}

double PushedMass::Sector(double a, double b) const {
  if (!(b > a)) return 0;
  return Unwrapped(b) - Unwrapped(a);
}

double PushedMass::InverseCumulative(double c) const {
  const State& st = *state_;
  if (!(c > 0)) return 0;
  if (c >= st.total) c = st.total;
  // The first bin whose upper edge reaches c, then Brent's bracketed root of Cumulative - c in it
  // (inverse quadratic interpolation, secant or bisection, whichever keeps the bracket shrinking).
  const int bins = static_cast<int>(st.edges.size()) - 1;
  const int bin = std::clamp(
      static_cast<int>(std::lower_bound(st.cdf.begin() + 1, st.cdf.end(), c) - st.cdf.begin()) - 1, 0, bins - 1);
  double a = st.edges[bin], b = st.edges[bin + 1];
  double fa = st.cdf[bin] - c, fb = st.cdf[bin + 1] - c;
  if (fa >= 0) return a;
  if (fb <= 0) return b;
  double cc = a, fc = fa, d = b - a, e = d;
  double width = b - a;
  for (int it = 0; it < 200; ++it) {
    if ((fb > 0) == (fc > 0)) {
      cc = a;
      fc = fa;
      d = e = b - a;
    }
    if (std::abs(fc) < std::abs(fb)) {
      a = b, b = cc, cc = a;
      fa = fb, fb = fc, fc = fa;
    }
    const double tol = 0.5 * std::numeric_limits<double>::epsilon() * std::abs(b);
    const double m = 0.5 * (cc - b);
    if (fb == 0 || !(std::nextafter(b, cc) != cc)) break;  // adjacent doubles: nothing finer
    // Interpolation may crawl where the cumulative is a staircase at the last digits (a narrow
    // part's arc); every third step must have halved the bracket, else bisect.
    const bool crawling = it % 3 == 2 && std::abs(cc - b) > 0.5 * width;
    if (it % 3 == 2) width = std::abs(cc - b);
    if (!crawling && std::abs(e) >= tol && std::abs(fa) > std::abs(fb)) {
      const double s = fb / fa;
      double p, q;
      if (a == cc) {
        p = 2 * m * s;
        q = 1 - s;
      } else {
        const double qa = fa / fc, r = fb / fc;
        p = s * (2 * m * qa * (qa - r) - (b - a) * (r - 1));
        q = (qa - 1) * (r - 1) * (s - 1);
      }
      if (p > 0)
        q = -q;
      else
        p = -p;
      if (2 * p < std::min(3 * m * q - std::abs(tol * q), std::abs(e * q))) {
        e = d;
        d = p / q;
      } else {
        d = e = m;
      }
    } else {
      d = e = m;
    }
    a = b;
    fa = fb;
    const double next = b + d;
    b = std::abs(d) > tol && next != b ? next : std::nextafter(b, cc);
    fb = Cumulative(b) - c;
  }
  // Of the final bracket's two ends, the one whose cumulative is nearer c.
  return std::abs(fb) <= std::abs(fc) ? b : cc;
}

double PushedMass::AngularDensity(double theta) const {
  const State& st = *state_;
  const int bins = static_cast<int>(st.edges.size()) - 1;
  const double t = WrapAngle(theta);
  const int b = std::clamp(
      static_cast<int>(std::upper_bound(st.edges.begin(), st.edges.end(), t) - st.edges.begin()) - 1, 0, bins - 1);
  return (st.cdf[b + 1] - st.cdf[b]) / (st.edges[b + 1] - st.edges[b]);
}

std::vector<MassNode> PushedMass::Slice(long k, double lo, double hi) const {
  const State& st = *state_;
  std::vector<MassNode> out;
  if (!(hi > lo)) return out;
  const int bin = static_cast<int>(((k % st.cell_bins) + st.cell_bins) % st.cell_bins);
  const double turn = kTwoPi * static_cast<double>((k - bin) / st.cell_bins);
  // In bin coordinates: [lo, hi] within [bin, bin + 1) x width.
  const double a = lo - turn, b = hi - turn;
  State::Cells cells = st.NewCells();
  for (int j = st.bin_elements_start[bin]; j < st.bin_elements_start[bin + 1]; ++j) {
    const int i = st.bin_elements[j];
    st.AddPiece(i, 0.0, a, b, cells);
    st.AddPiece(i, -kTwoPi, a, b, cells);
  }
  State::Emit(cells.stats, st.r0, out, &st.key_cell[bin * cells.stats.size()]);
  return out;
}

std::pair<std::vector<MassNode>, std::vector<MassNode>> PushedMass::Split(long k, double angle) const {
  const State& st = *state_;
  const int bin = static_cast<int>(((k % st.cell_bins) + st.cell_bins) % st.cell_bins);
  const double turn = kTwoPi * static_cast<double>((k - bin) / st.cell_bins);
  const double width = kTwoPi / st.cell_bins;
  const double a = bin * width, b = (bin + 1) * width, x = angle - turn;
  const Eigen::Vector2d u = Direction(x), ua = Direction(a), ub = Direction(b);
  // Only one side is integrated, the one fewer elements reach; the other is the whole cells
  // without it.
  int reach_below = 0, reach_above = 0;
  for (int j = st.bin_elements_start[bin]; j < st.bin_elements_start[bin + 1]; ++j) {
    const SweepElement& s = st.sweep[st.bin_elements[j]];
    for (double shift : {0.0, -kTwoPi}) {
      const double lo = s.lo + shift, hi = lo + s.width;
      if (!(b > lo) || !(a < hi)) continue;
      reach_below += lo < x;
      reach_above += hi > x;
    }
  }
  const bool integrate_below = reach_below <= reach_above;
  State::Cells side = st.NewCells();
  for (int j = st.bin_elements_start[bin]; j < st.bin_elements_start[bin + 1]; ++j) {
    const int i = st.bin_elements[j];
    const SweepElement& s = st.sweep[i];
    for (double shift : {0.0, -kTwoPi}) {
      const double lo = s.lo + shift, hi = lo + s.width;
      if (!(b > lo) || !(a < hi)) continue;
      if (integrate_below ? lo >= x : hi <= x) continue;  // wholly on the other side
      // The element's part of the bin, cut by the bar's line where it crosses it.
      const Piece p = Wedge(s, shift, a, b, ua, ub);
      if (p.n < 3) continue;
      if (integrate_below ? hi <= x : lo >= x) {
        st.AddPiece(i, shift, p, side);
      } else {
        SweepElement t = s;
        t.a0 += shift;
        const std::array<double, 3> c = SideOf(t, x, u);
        st.AddPiece(i, shift, Clip(p, c[0], c[1], c[2], integrate_below ? 1.0 : -1.0), side);
      }
    }
  }
  State::Cells other = st.NewCells();
  const int* whole = &st.key_cell[bin * side.stats.size()];
  for (size_t key = 0; key < side.stats.size(); ++key) {
    if (whole[key] < 0) continue;
    const MassNode& n = st.cells[whole[key]];
    CellStats all;
    all.mass = all.weight = n.mass;
    all.annulus = n.annulus;
    all.world = n.world;
    all.covariance = n.covariance;
    all.spread = n.annulus_spread;
    other.stats[key] = all.Without(side.stats[key]);
  }
  std::pair<std::vector<MassNode>, std::vector<MassNode>> out;
  State::Emit((integrate_below ? side : other).stats, st.r0, out.first, whole);
  State::Emit((integrate_below ? other : side).stats, st.r0, out.second, whole);
  return out;
}

}  // namespace covplan
