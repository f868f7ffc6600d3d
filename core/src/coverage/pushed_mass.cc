#include "covplan/coverage/pushed_mass.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "covplan/coverage/length_metric.h"

namespace covplan {
namespace {

constexpr double kTwoPi = 2 * M_PI;

Eigen::Vector2d Direction(double angle) { return {std::cos(angle), std::sin(angle)}; }

// A convex polygon of at most 5 vertices (a triangle clipped by two half-planes).
struct SmallPolygon {
  std::array<Eigen::Vector2d, 6> v;
  int n = 0;
};

// Keeps the part where side * cross(u, y) <= 0.
SmallPolygon ClipHalfPlane(const SmallPolygon& in, const Eigen::Vector2d& u, double side) {
  SmallPolygon out;
  for (int i = 0; i < in.n; ++i) {
    const Eigen::Vector2d& a = in.v[i];
    const Eigen::Vector2d& b = in.v[(i + 1) % in.n];
    const double sa = side * Cross(u, a), sb = side * Cross(u, b);
    if (sa <= 0) out.v[out.n++] = a;
    if ((sa < 0 && sb > 0) || (sa > 0 && sb < 0)) out.v[out.n++] = a + (sa / (sa - sb)) * (b - a);
  }
  return out;
}

// Area and centroid of a polygon (shoelace).
double AreaCentroid(const SmallPolygon& p, Eigen::Vector2d* centroid) {
  double twice = 0;
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (int i = 0; i < p.n; ++i) {
    const Eigen::Vector2d& a = p.v[i];
    const Eigen::Vector2d& b = p.v[(i + 1) % p.n];
    const double c = Cross(a, b);
    twice += c;
    m += c * (a + b);
  }
  if (centroid && twice != 0) *centroid = m / (3 * twice);
  return 0.5 * std::abs(twice);
}

SmallPolygon Triangle(const Eigen::MatrixX2d& corners, int t) {
  SmallPolygon p;
  p.n = 3;
  for (int k = 0; k < 3; ++k) p.v[k] = corners.row(3 * t + k).transpose();
  return p;
}

}  // namespace

double PushedMass::ShareBelow(int t, double x) const {
  const Span& s = span_[t];
  if (x <= s.start) return 0;
  if (x >= s.start + s.width) return 1;
  const SmallPolygon below = ClipHalfPlane(Triangle(corners_, t), Direction(x), 1.0);
  return std::clamp(AreaCentroid(below, nullptr) / area_[t], 0.0, 1.0);
}

double PushedMass::G(int t, double theta) const {
  return ShareBelow(t, theta) + ShareBelow(t, theta + kTwoPi) - span_[t].wrap_base;
}

absl::StatusOr<PushedMass> PushedMass::Build(const TriMesh& annulus, const Eigen::MatrixX2d& world_vertices,
                                             const Eigen::VectorXd& mass, double r0,
                                             const PushedMassOptions& options) {
  if (options.cdf_bins < 8 || options.polar_bins < 8 || options.radial_shells < 1 ||
      options.cdf_bins % options.polar_bins != 0) {
    return absl::InvalidArgumentError("pushed mass: cdf_bins must be a multiple of polar_bins (>= 8)");
  }
  const int nf = static_cast<int>(annulus.F.rows());
  if (mass.size() != nf || world_vertices.rows() != annulus.V.rows()) {
    return absl::InvalidArgumentError("pushed mass: one mass per triangle and one world position per vertex");
  }
  PushedMass out;
  out.r0_ = r0;
  out.mass_ = mass;
  out.total_ = mass.sum();
  if (!(out.total_ > 0) || !mass.allFinite() || mass.minCoeff() < 0) {
    return absl::InvalidArgumentError("pushed mass: masses must be finite, non-negative, with a positive total");
  }
  out.corners_.resize(3 * nf, 2);
  out.area_.resize(nf);
  out.span_.resize(nf);
  out.triangles_.mass = mass;
  out.triangles_.annulus.resize(nf, 2);
  out.triangles_.world.resize(nf, 2);
  for (int t = 0; t < nf; ++t) {
    std::array<double, 3> rel{};
    const Eigen::Vector2d first = annulus.V.row(annulus.F(t, 0));
    const double a0 = std::atan2(first.y(), first.x());
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector2d v = annulus.V.row(annulus.F(t, k));
      out.corners_.row(3 * t + k) = v.transpose();
      double d = std::atan2(v.y(), v.x()) - a0;
      if (d > M_PI) d -= kTwoPi;
      if (d <= -M_PI) d += kTwoPi;
      rel[k] = d;
    }
    const double lo = *std::min_element(rel.begin(), rel.end());
    const double hi = *std::max_element(rel.begin(), rel.end());
    out.area_[t] = AreaCentroid(Triangle(out.corners_, t), nullptr);
    if (hi - lo >= M_PI || !(out.area_[t] > 0)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "pushed mass: image triangle ", t, " spans ", hi - lo,
          " rad or has no area; the mesh is too coarse for the annulus"));
    }
    out.span_[t] = {WrapAngle(a0 + lo), hi - lo, 1.0};
    Eigen::Vector2d world_centroid = Eigen::Vector2d::Zero(), image_centroid = Eigen::Vector2d::Zero();
    for (int k = 0; k < 3; ++k) {
      world_centroid += world_vertices.row(annulus.F(t, k)).transpose() / 3;
      image_centroid += annulus.V.row(annulus.F(t, k)).transpose() / 3;
    }
    out.triangles_.world.row(t) = world_centroid.transpose();
    out.triangles_.annulus.row(t) = image_centroid.transpose();
  }
  for (int t = 0; t < nf; ++t) {
    Span& s = out.span_[t];
    if (s.start + s.width > kTwoPi) s.wrap_base = out.ShareBelow(t, kTwoPi);
  }
  for (int t = 0; t < nf; ++t) {
    out.triangles_.polar.push_back(MakePolarPoint(out.triangles_.annulus.row(t).transpose(), r0));
  }

  // Which triangles overlap each bin, in CSR form.
  auto overlap = [&](int bins, auto&& visit) {
    const double width = kTwoPi / bins;
    for (int t = 0; t < nf; ++t) {
      const Span& s = out.span_[t];
      const int first = static_cast<int>(std::floor(s.start / width));
      const int last = static_cast<int>(std::floor((s.start + s.width) / width));
      for (int b = first; b <= last; ++b) visit(t, ((b % bins) + bins) % bins);
    }
  };
  out.cdf_bins_ = options.cdf_bins;
  const double cdf_width = kTwoPi / out.cdf_bins_;
  out.entry_start_.assign(out.cdf_bins_ + 1, 0);
  overlap(out.cdf_bins_, [&](int, int b) { ++out.entry_start_[b + 1]; });
  for (int b = 0; b < out.cdf_bins_; ++b) out.entry_start_[b + 1] += out.entry_start_[b];
  out.entries_.resize(out.entry_start_.back());
  {
    std::vector<int> fill(out.entry_start_.begin(), out.entry_start_.end() - 1);
    overlap(out.cdf_bins_, [&](int t, int b) {
      out.entries_[fill[b]++] = {t, out.G(t, b * cdf_width)};
    });
  }
  out.cdf_.assign(out.cdf_bins_ + 1, 0.0);
  for (int b = 0; b < out.cdf_bins_; ++b) {
    const double upper = (b + 1) * cdf_width;
    double add = 0;
    for (int e = out.entry_start_[b]; e < out.entry_start_[b + 1]; ++e) {
      const Entry& entry = out.entries_[e];
      add += out.mass_[entry.triangle] * (out.G(entry.triangle, upper) - entry.at_edge);
    }
    out.cdf_[b + 1] = out.cdf_[b] + add;
  }

  // Quadrature cells: (polar bin, radial shell), exact mass, first moments in Xi and the world.
  out.polar_bins_ = options.polar_bins;
  const int shells = options.radial_shells;
  const int cells = out.polar_bins_ * shells;
  const double polar_width = kTwoPi / out.polar_bins_;
  const double log_span = -std::log(r0);
  std::vector<double> cell_mass(cells, 0.0);
  std::vector<Eigen::Vector2d> cell_image(cells, Eigen::Vector2d::Zero()),
      cell_world(cells, Eigen::Vector2d::Zero());
  overlap(out.polar_bins_, [&](int t, int b) {
    const SmallPolygon part =
        ClipHalfPlane(ClipHalfPlane(Triangle(out.corners_, t), Direction(b * polar_width), -1.0),
                      Direction((b + 1) * polar_width), 1.0);
    if (part.n < 3) return;
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    const double area = AreaCentroid(part, &c);
    if (!(area > 0)) return;
    const double m = out.mass_[t] * area / out.area_[t];
    // tau^-1 is affine on the triangle: the world centroid is the same barycentric combination.
    const Eigen::Vector2d a = out.corners_.row(3 * t), bb = out.corners_.row(3 * t + 1),
                          cc = out.corners_.row(3 * t + 2);
    const double det = Cross(bb - a, cc - a);
    const double l1 = Cross(c - a, cc - a) / det, l2 = Cross(bb - a, c - a) / det;
    const Eigen::Vector2d w = (1 - l1 - l2) * world_vertices.row(annulus.F(t, 0)).transpose() +
                              l1 * world_vertices.row(annulus.F(t, 1)).transpose() +
                              l2 * world_vertices.row(annulus.F(t, 2)).transpose();
    const double level = std::log(std::max(c.norm(), r0) / r0) / log_span;
    const int shell = std::clamp(static_cast<int>(level * shells), 0, shells - 1);
    const int cell = b * shells + shell;
    cell_mass[cell] += m;
    cell_image[cell] += m * c;
    cell_world[cell] += m * w;
  });
  const int ratio = out.cdf_bins_ / out.polar_bins_;
  out.bin_cumulative_.resize(out.polar_bins_ + 1);
  for (int b = 0; b <= out.polar_bins_; ++b) out.bin_cumulative_[b] = out.cdf_[b * ratio];
  out.bin_start_.assign(out.polar_bins_ + 1, 0);
  std::vector<int> kept;
  for (int b = 0; b < out.polar_bins_; ++b) {
    double sum = 0;
    for (int s = 0; s < shells; ++s) sum += cell_mass[b * shells + s];
    for (int s = 0; s < shells; ++s) {
      if (cell_mass[b * shells + s] > 0) kept.push_back(b * shells + s);
    }
    out.bin_start_[b + 1] = static_cast<int>(kept.size());
    // Scale the cells so each bin carries exactly the cumulative function's mass.
    const double scale = sum > 0 ? out.bin_mass(b) / sum : 0.0;
    for (int s = 0; s < shells; ++s) {
      const int cell = b * shells + s;
      if (cell_mass[cell] > 0) {
        cell_image[cell] /= cell_mass[cell];
        cell_world[cell] /= cell_mass[cell];
        cell_mass[cell] *= scale;
      }
    }
  }
  const int q = static_cast<int>(kept.size());
  out.polar_.mass.resize(q);
  out.polar_.annulus.resize(q, 2);
  out.polar_.world.resize(q, 2);
  out.polar_.polar.resize(q);
  for (int i = 0; i < q; ++i) {
    const int cell = kept[i];
    out.polar_.mass[i] = cell_mass[cell];
    Eigen::Vector2d image = cell_image[cell];
    // A centre of mass of a thin wedge can sit a hair inside the inner circle's chord.
    if (image.norm() < r0) image *= r0 / image.norm();
    out.polar_.annulus.row(i) = image.transpose();
    out.polar_.world.row(i) = cell_world[cell].transpose();
    out.polar_.polar[i] = MakePolarPoint(image, r0);
  }
  return out;
}

double PushedMass::Cumulative(double theta) const {
  if (!(theta > 0)) return 0;
  if (theta >= kTwoPi) return cdf_.back();
  const double width = kTwoPi / cdf_bins_;
  const int b = std::min(static_cast<int>(theta / width), cdf_bins_ - 1);
  double value = cdf_[b];
  for (int e = entry_start_[b]; e < entry_start_[b + 1]; ++e) {
    const Entry& entry = entries_[e];
    value += mass_[entry.triangle] * (G(entry.triangle, theta) - entry.at_edge);
  }
  return value;
}

double PushedMass::Sector(double a, double b) const {
  const double sweep = b - a;
  if (sweep <= 0) return 0;
  const double turns = std::floor(sweep / kTwoPi);
  const double wa = WrapAngle(a), wb = WrapAngle(b);
  double part = Cumulative(wb) - Cumulative(wa);
  if (wb < wa || (wb == wa && sweep - turns * kTwoPi > 0)) part += cdf_.back();
  return turns * cdf_.back() + part;
}

}  // namespace covplan
