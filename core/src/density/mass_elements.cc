#include "covplan/density/mass_elements.h"

#include <algorithm>
#include <cmath>
#include <queue>

#include <Eigen/Dense>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "covplan/density/triangle_quadrature.h"
#include "covplan/geometry/region.h"

namespace covplan {
namespace {

// The quadratic Lagrange basis at barycentric (l0, l1, l2): corners 0, 1, 2, midpoints 01, 12, 20.
std::array<double, 6> Basis(double l0, double l1, double l2) {
  return {l0 * (2 * l0 - 1), l1 * (2 * l1 - 1), l2 * (2 * l2 - 1), 4 * l0 * l1, 4 * l1 * l2, 4 * l2 * l0};
}

// Inverse of the basis's mass matrix on a triangle of unit area (entries int phi_i phi_j dA / A).
const Eigen::Matrix<double, 6, 6>& InverseMassMatrix() {
  static const Eigen::Matrix<double, 6, 6> inverse = [] {
    Eigen::Matrix<double, 6, 6> m = Eigen::Matrix<double, 6, 6>::Zero();
    for (const TrianglePoint& q : kDegree5Rule) {  // degree 4 integrands: exact
      const std::array<double, 6> b = Basis(q.l0, q.l1, q.l2);
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 6; ++j) m(i, j) += q.w * b[i] * b[j];
    }
    return Eigen::Matrix<double, 6, 6>(m.inverse());
  }();
  return inverse;
}

// The four children of the reference triangle (corners in (l1, l2)), counter-clockwise.
const std::array<Eigen::Matrix<double, 3, 2>, 4>& Children() {
  static const std::array<Eigen::Matrix<double, 3, 2>, 4> children = [] {
    const Eigen::RowVector2d c0(0, 0), c1(1, 0), c2(0, 1), m01(0.5, 0), m12(0.5, 0.5), m20(0, 0.5);
    std::array<Eigen::Matrix<double, 3, 2>, 4> out;
    out[0] << c0, m01, m20;
    out[1] << m01, c1, m12;
    out[2] << m20, m12, c2;
    out[3] << m01, m12, m20;
    return out;
  }();
  return children;
}

// A triangle of the mesh refined: where it is and what the density does on it.
struct Candidate {
  MassElement element;
  double error = 0;
  int depth = 0;
};

class Refiner {
 public:
  Refiner(const Density& density, const TriMesh& world) : density_(density), world_(world) {}

  // The element of face f with the given corners (face reference coordinates), its quadratic,
  // mass and error estimate.
  Candidate Evaluate(int f, const Eigen::Matrix<double, 3, 2>& corners, int depth) const {
    Candidate c;
    c.depth = depth;
    MassElement& e = c.element;
    e.face = f;
    e.corners = corners;
    const Eigen::Vector2d v0 = world_.V.row(world_.F(f, 0)), v1 = world_.V.row(world_.F(f, 1)),
                          v2 = world_.V.row(world_.F(f, 2));
    Eigen::Matrix<double, 3, 2> x;  // world corners
    for (int k = 0; k < 3; ++k) {
      x.row(k) = (v0 + corners(k, 0) * (v1 - v0) + corners(k, 1) * (v2 - v0)).transpose();
    }
    const Eigen::Vector2d a = x.row(0), b = x.row(1), d = x.row(2);
    e.area = 0.5 * std::abs(Cross(b - a, d - a));
    if (std::holds_alternative<UniformDensity>(density_.model())) {
      e.nodal.fill(1.0);
      e.SetMonomial();
      e.mass = e.area;
      return c;
    }
    auto at = [&](double l1, double l2) { return density_.Evaluate(a + l1 * (b - a) + l2 * (d - a)); };
    Eigen::Matrix<double, 6, 1> load = Eigen::Matrix<double, 6, 1>::Zero();
    double integral = 0;
    for (const TrianglePoint& q : kDegree5Rule) {
      const double rho = at(q.l1, q.l2);
      integral += q.w * rho;
      const std::array<double, 6> basis = Basis(q.l0, q.l1, q.l2);
      for (int j = 0; j < 6; ++j) load[j] += q.w * rho * basis[j];
    }
    const Eigen::Matrix<double, 6, 1> nodal = InverseMassMatrix() * load;
    for (int j = 0; j < 6; ++j) e.nodal[j] = nodal[j];
    e.SetMonomial();
    e.mass = e.area * integral;
    // The quadratic against the density's own 7-point masses of the four children, and any part
    // of it below zero: what a cut through this element could get wrong.
    for (const Eigen::Matrix<double, 3, 2>& child : Children()) {
      double own = 0, fitted = 0;
      for (const TrianglePoint& q : kDegree5Rule) {
        const Eigen::Vector2d l = q.l0 * child.row(0) + q.l1 * child.row(1) + q.l2 * child.row(2);
        own += q.w * at(l.x(), l.y());
      }
      for (const TrianglePoint& q : kDegree2Rule) {
        const Eigen::Vector2d l = q.l0 * child.row(0) + q.l1 * child.row(1) + q.l2 * child.row(2);
        fitted += q.w * e.Evaluate(l.x(), l.y());
      }
      c.error += 0.25 * e.area * std::abs(own - fitted);
    }
    for (double v : e.nodal) c.error += e.area * std::max(0.0, -v) / 6;
    return c;
  }

  std::array<Candidate, 4> Split(const Candidate& parent) const {
    std::array<Candidate, 4> out;
    const Eigen::Matrix<double, 3, 2>& p = parent.element.corners;
    for (int i = 0; i < 4; ++i) {
      const Eigen::Matrix<double, 3, 2>& child = Children()[i];
      Eigen::Matrix<double, 3, 2> corners;
      for (int k = 0; k < 3; ++k) {
        corners.row(k) = p.row(0) + child(k, 0) * (p.row(1) - p.row(0)) + child(k, 1) * (p.row(2) - p.row(0));
      }
      out[i] = Evaluate(parent.element.face, corners, parent.depth + 1);
    }
    return out;
  }

 private:
  const Density& density_;
  const TriMesh& world_;
};

}  // namespace

void MassElement::SetMonomial() {
  // The basis functions expanded in l1, l2 (l0 = 1 - l1 - l2).
  const std::array<double, 6>& v = nodal;
  monomial = {v[0],
              -3 * v[0] - v[1] + 4 * v[3],
              -3 * v[0] - v[2] + 4 * v[5],
              2 * v[0] + 2 * v[1] - 4 * v[3],
              4 * v[0] - 4 * v[3] + 4 * v[4] - 4 * v[5],
              2 * v[0] + 2 * v[2] - 4 * v[5]};
}

PieceMoments MassElement::Integrate(const Eigen::Vector2d* polygon, int n) const {
  // Fan from the first vertex; moments about it, so that a tiny piece keeps its digits.
  const double ox = polygon[0].x(), oy = polygon[0].y();
  double mass = 0, fx = 0, fy = 0, sxx = 0, sxy = 0, syy = 0;
  for (int i = 1; i + 1 < n; ++i) {
    const double ax = polygon[i].x() - ox, ay = polygon[i].y() - oy;
    const double bx = polygon[i + 1].x() - ox, by = polygon[i + 1].y() - oy;
    const double weight = std::abs(ax * by - ay * bx) * area;  // reference area 1/2 <-> world area
    if (!(weight > 0)) continue;
    for (const TrianglePoint& q : kDegree4Rule) {
      const double dx = q.l1 * ax + q.l2 * bx, dy = q.l1 * ay + q.l2 * by;
      const double w = q.w * weight * Evaluate(ox + dx, oy + dy);
      mass += w;
      fx += w * dx;
      fy += w * dy;
      sxx += w * dx * dx;
      sxy += w * dx * dy;
      syy += w * dy * dy;
    }
  }
  PieceMoments out;
  out.mass = mass;
  if (mass > 0) {
    const double mx = fx / mass, my = fy / mass;
    out.mean = {ox + mx, oy + my};
    out.covariance << sxx / mass - mx * mx, sxy / mass - mx * my, sxy / mass - mx * my, syy / mass - my * my;
  } else {
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    for (int i = 0; i < n; ++i) centre += polygon[i] / n;
    out.mean = centre;
  }
  return out;
}

double MassElement::IntegrateMass(const Eigen::Vector2d* polygon, int n) const {
  // The midpoint rule, exact for the quadratic: the mean of its values at the edge midpoints.
  const Eigen::Vector2d& o = polygon[0];
  double mass = 0;
  for (int i = 1; i + 1 < n; ++i) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[i + 1];
    const double weight = std::abs((a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x())) * area;
    const double sum = Evaluate(0.5 * (o.x() + a.x()), 0.5 * (o.y() + a.y())) +
                       Evaluate(0.5 * (a.x() + b.x()), 0.5 * (a.y() + b.y())) +
                       Evaluate(0.5 * (b.x() + o.x()), 0.5 * (b.y() + o.y()));
    mass += weight * sum / 3;
  }
  return mass;
}

absl::StatusOr<MassElements> MassElements::Build(const Density& density, const TriMesh& world,
                                                 const MassElementOptions& options) {
  if (!(options.tolerance > 0) || options.max_depth < 0 || options.max_elements < world.F.rows()) {
    return absl::InvalidArgumentError("mass elements: tolerance must be positive and the budget at least one per face");
  }
  // The checks (raster bounds, zero mass) and their messages are the density's own.
  absl::StatusOr<Eigen::VectorXd> face_masses = density.TriangleMasses(world);
  if (!face_masses.ok()) return face_masses.status();
  const double estimate = face_masses->sum();
  if (!std::isfinite(estimate)) {
    return absl::InvalidArgumentError(
        absl::StrCat("density: its total mass on the region is not finite (", estimate, "); the values are too large"));
  }
  const Refiner refiner(density, world);
  const double threshold = options.tolerance * estimate;
  std::vector<Candidate> candidates;
  candidates.reserve(world.F.rows());
  Eigen::Matrix<double, 3, 2> whole;
  whole << 0, 0, 1, 0, 0, 1;
  for (Eigen::Index f = 0; f < world.F.rows(); ++f)
    candidates.push_back(refiner.Evaluate(static_cast<int>(f), whole, 0));
  // Largest error first, within the budget.
  auto worse = [&](int x, int y) { return candidates[x].error < candidates[y].error; };
  std::priority_queue<int, std::vector<int>, decltype(worse)> queue(worse);
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (candidates[i].error > threshold) queue.push(static_cast<int>(i));
  }
  std::vector<char> replaced(candidates.size(), 0);
  size_t alive = candidates.size();
  while (!queue.empty() && alive + 3 <= static_cast<size_t>(options.max_elements)) {
    const int i = queue.top();
    queue.pop();
    if (candidates[i].depth >= options.max_depth) continue;
    const std::array<Candidate, 4> children = refiner.Split(candidates[i]);
    replaced[i] = 1;
    alive += 3;
    for (const Candidate& child : children) {
      candidates.push_back(child);
      replaced.push_back(0);
      if (child.error > threshold) queue.push(static_cast<int>(candidates.size()) - 1);
    }
  }
  MassElements out;
  out.elements_.reserve(alive);
  long double total = 0, error = 0;
  for (size_t i = 0; i < candidates.size(); ++i) {
    if (replaced[i]) continue;
    total += candidates[i].element.mass;
    error += candidates[i].error;
    out.elements_.push_back(candidates[i].element);
  }
  out.total_ = static_cast<double>(total);
  if (!(out.total_ > 0) || !std::isfinite(out.total_)) {
    return absl::InvalidArgumentError("density: total mass on the region is zero (the density vanishes there)");
  }
  out.error_bound_ = static_cast<double>(error / total);
  return out;
}

Eigen::VectorXd MassElements::FaceMasses(int faces) const {
  Eigen::VectorXd out = Eigen::VectorXd::Zero(faces);
  for (const MassElement& e : elements_) out[e.face] += e.mass;
  return out;
}

}  // namespace covplan
