#include "covplan/coverage/sector_dynamics.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "absl/strings/str_cat.h"
#include "covplan/coverage/length_metric.h"

namespace covplan {
namespace {

constexpr double kTwoPi = 2 * M_PI;
constexpr int kMaxSubsteps = 256;

// The sector from unwrapped angle a to b (a < b <= a + 2 pi) with the cumulative masses at both
// ends, C(a) and C(b) in [0, total].
struct SectorRange {
  double a, b, ca, cb;
};

// Calls visit(weight, polar point, cartesian point) for the quadrature nodes of mu restricted to the
// sector. Whole bins pass their nodes as they are; a bin cut by a bar passes its nodes with the
// exact mass share of the cut part (from the cumulative function) and their angles squeezed into
// that part, so every integral is continuous in the bar angles.
template <class Visit>
void ForEachSectorNode(const PushedMass& pm, const SectorRange& s, Visit&& visit) {
  const double width = pm.polar_bin_width();
  const int bins = pm.polar_bins();
  const MassNodes& nodes = pm.polar_nodes();
  const std::vector<int>& start = pm.bin_start();
  const long first = static_cast<long>(std::floor(s.a / width));
  const long last = static_cast<long>(std::ceil(s.b / width)) - 1;
  for (long kk = first; kk <= last; ++kk) {
    const int k = static_cast<int>(((kk % bins) + bins) % bins);
    const double bin_mass = pm.bin_mass(k);
    if (!(bin_mass > 0)) continue;
    const double lo_edge = kk * width, hi_edge = (kk + 1) * width;
    const double lo = std::max(s.a, lo_edge), hi = std::min(s.b, hi_edge);
    if (!(hi > lo)) continue;
    const bool whole = lo == lo_edge && hi == hi_edge;
    if (whole) {
      for (int j = start[k]; j < start[k + 1]; ++j) {
        visit(nodes.mass[j], nodes.polar[j], Eigen::Vector2d(nodes.annulus.row(j).transpose()));
      }
      continue;
    }
    const double base = pm.bin_cumulative(k);
    const double c_lo = lo == s.a ? std::clamp(s.ca - base, 0.0, bin_mass) : 0.0;
    const double c_hi = hi == s.b ? std::clamp(s.cb - base, 0.0, bin_mass) : bin_mass;
    const double share = std::max(0.0, c_hi - c_lo) / bin_mass;
    if (!(share > 0)) continue;
    const double squeeze = (hi - lo) / width;
    for (int j = start[k]; j < start[k + 1]; ++j) {
      PolarPoint p = nodes.polar[j];
      p.angle = WrapAngle(lo + (p.angle - k * width) * squeeze);
      visit(share * nodes.mass[j], p, Eigen::Vector2d(p.radius * std::cos(p.angle), p.radius * std::sin(p.angle)));
    }
  }
}

struct Accumulated {
  double mass = 0;
  double cost = 0;                                   // sum w d^2
  Eigen::Vector2d half_gradient = Eigen::Vector2d::Zero();  // sum w d grad_p d
  // sum over the nodes behind the disk of w d r0^2 / (|p|^2 t_p): their share of the largest
  // eigenvalue of the Hessian of (1/2) sum w d^2, radial, unbounded as t_p -> 0.
  double radial_stiffness = 0;
};

// sum over the sector of w d(q, p)^2 and w d grad_p d, length metric (Euclidean when `euclidean`).
Accumulated Integrate(const PushedMass& pm, const SectorRange& s, const Eigen::Vector2d& p, bool euclidean) {
  const double r0 = pm.inner_radius();
  const PolarPoint pp = MakePolarPoint(p, r0);
  const Eigen::Vector2d radial = p / pp.radius;
  const Eigen::Vector2d ccw(-radial.y(), radial.x());
  // d_rr of the tangent-arc-tangent distance, r0^2 / (r^2 t); t floored where p is on the circle.
  const double curvature = r0 * r0 / (pp.radius * pp.radius * std::max(pp.tangent, 1e-9));
  Accumulated acc;
  ForEachSectorNode(pm, s, [&](double w, const PolarPoint& q, const Eigen::Vector2d& qc) {
    acc.mass += w;
    double delta = std::abs(pp.angle - q.angle);
    if (delta > M_PI) delta = kTwoPi - delta;
    if (euclidean || delta <= pp.hidden + q.hidden) {
      const Eigen::Vector2d diff = p - qc;
      acc.cost += w * diff.squaredNorm();
      acc.half_gradient += w * diff;
      return;
    }
    const double d = pp.tangent + q.tangent + r0 * (delta - pp.hidden - q.hidden);
    const double side = std::sin(q.angle - pp.angle) >= 0 ? 1.0 : -1.0;
    acc.cost += w * d * d;
    acc.half_gradient += (w * d / pp.radius) * (pp.tangent * radial - side * r0 * ccw);
    acc.radial_stiffness += w * d * curvature;
  });
  return acc;
}

Eigen::Vector2d CentroidOf(const PushedMass& pm, const SectorRange& s, SectorMetric metric) {
  const Accumulated at_origin = Integrate(pm, s, Eigen::Vector2d(1e-300, 0), /*euclidean=*/true);
  if (!(at_origin.mass > 0)) {
    const double mid = 0.5 * (s.a + s.b), r = 0.5 * (1 + pm.inner_radius());
    return {r * std::cos(mid), r * std::sin(mid)};
  }
  // half_gradient at p = M p - first moment, so at (almost) the origin it is -first moment.
  const Eigen::Vector2d mean = -at_origin.half_gradient / at_origin.mass;
  if (metric == SectorMetric::kEuclideanBarrier) return mean;
  // Projected descent c <- clamp(c - step (1/2M) grad J(c)): step 1 is exact for the Euclidean
  // parts; the step halves whenever it would not lower the cost (the stiff parts behind the disk)
  // and grows back after a success.
  const double r0 = pm.inner_radius();
  Eigen::Vector2d c = ClampToAnnulus(mean, r0);
  Accumulated acc = Integrate(pm, s, c, false);
  double step = 1;
  for (int it = 0; it < 400 && step > 1e-12; ++it) {
    const Eigen::Vector2d next = ClampToAnnulus(c - step * acc.half_gradient / acc.mass, r0);
    const double moved = (next - c).norm();
    if (moved < 1e-13) break;
    const Accumulated at_next = Integrate(pm, s, next, false);
    if (at_next.cost < acc.cost) {
      c = next;
      acc = at_next;
      step = std::min(1.0, 2 * step);
    } else {
      step *= 0.5;
    }
  }
  return c;
}

}  // namespace

Eigen::Vector2d SectorCentroid(const PushedMass& mass, double a, double b, SectorMetric metric) {
  return CentroidOf(mass, {a, b, mass.Cumulative(WrapAngle(a)), mass.Cumulative(WrapAngle(b))}, metric);
}

SectorDynamics::SectorDynamics(const PushedMass& mass, const SectorParams& params)
    : mass_(mass), params_(params) {}

absl::Status SectorDynamics::Reset(const std::vector<double>& bars, const Eigen::MatrixX2d& agents) {
  const size_t n = bars.size();
  if (n == 0) return absl::InvalidArgumentError("agents: at least one agent is needed");
  if (agents.rows() != static_cast<Eigen::Index>(n)) {
    return absl::InvalidArgumentError(absl::StrCat("agents: ", agents.rows(), " positions for ", n, " bars"));
  }
  for (size_t i = 0; i + 1 < n; ++i) {
    if (!(bars[i + 1] > bars[i])) return absl::InvalidArgumentError(absl::StrCat("bars[", i + 1, "]: not increasing"));
  }
  if (!(bars.back() < bars.front() + kTwoPi)) return absl::InvalidArgumentError("bars: span more than one turn");
  bars_ = bars;
  agents_ = agents;
  for (Eigen::Index i = 0; i < agents_.rows(); ++i) {
    agents_.row(i) = ClampToAnnulus(agents_.row(i).transpose(), mass_.inner_radius()).transpose();
  }
  pinned_ = -1;
  last_speed_ = 0;
  substeps_.assign(n, 1);
  last_imbalance_ = Imbalance();
  Normalise();
  return absl::OkStatus();
}

double SectorDynamics::SectorEnd(int i) const { return i + 1 < size() ? bars_[i + 1] : bars_[0] + kTwoPi; }

void SectorDynamics::Normalise() {
  const double shift = kTwoPi * std::floor(bars_[0] / kTwoPi);
  if (shift != 0) {
    for (double& b : bars_) b -= shift;
  }
}

void SectorDynamics::Pin(int bar, double angle) {
  pinned_ = bar;
  if (bar < 0) return;
  // The representative of `angle` nearest the bar's current value keeps the cyclic order.
  bars_[bar] += std::remainder(angle - bars_[bar], kTwoPi);
  Normalise();
}

void SectorDynamics::Rotate(double delta, bool agents_too) {
  for (double& b : bars_) b += delta;
  if (agents_too) {
    const Eigen::Matrix2d turn = Eigen::Rotation2Dd(delta).toRotationMatrix();
    agents_ = (agents_ * turn.transpose()).eval();
  }
  Normalise();
}

void SectorDynamics::MoveAgent(int i, const Eigen::Vector2d& p) {
  agents_.row(i) = ClampToAnnulus(p, mass_.inner_radius()).transpose();
}

Eigen::VectorXd SectorDynamics::Workloads() const {
  const int n = size();
  if (n == 1) return Eigen::VectorXd::Constant(1, mass_.Sector(bars_[0], SectorEnd(0)));
  // One cumulative mass per bar; each sector is the difference to the next (plus the turns it
  // passes), as in Step.
  std::vector<double> cumulative(n);
  for (int i = 0; i < n; ++i) cumulative[i] = mass_.Cumulative(WrapAngle(bars_[i]));
  Eigen::VectorXd m(n);
  for (int i = 0; i < n; ++i) {
    const double end = SectorEnd(i);
    const double turns = std::floor(end / kTwoPi) - std::floor(bars_[i] / kTwoPi);
    m[i] = cumulative[(i + 1) % n] - cumulative[i] + turns * mass_.total();
  }
  return m;
}

double SectorDynamics::Imbalance() const {
  const Eigen::VectorXd m = Workloads();
  return (m.maxCoeff() - m.minCoeff()) / m.mean();
}

double SectorDynamics::Lyapunov() const {
  const Eigen::VectorXd m = Workloads() * (kWorkloadScale / mass_.total());
  return 0.5 * (m.array() - m.mean()).square().sum();
}

Eigen::Vector2d SectorDynamics::Centroid(int i) const {
  const double end = SectorEnd(i);
  return SectorCentroid(mass_, bars_[i], end, params_.metric);
}

double SectorDynamics::Cost() const {
  const int n = size();
  double cost = 0;
  for (int i = 0; i < n; ++i) {
    const double end = SectorEnd(i);
    const SectorRange s{bars_[i], end, mass_.Cumulative(WrapAngle(bars_[i])), mass_.Cumulative(WrapAngle(end))};
    cost += Integrate(mass_, s, agents_.row(i).transpose(), false).cost;
  }
  return cost / mass_.total();
}

void SectorDynamics::Step(double dt) {
  const int n = size();
  const double total = mass_.total();
  const double scale = kWorkloadScale / total;
  const double r0 = mass_.inner_radius();
  std::vector<double> cumulative(n);
  for (int i = 0; i < n; ++i) cumulative[i] = mass_.Cumulative(WrapAngle(bars_[i]));
  std::vector<double> m(n);
  for (int i = 0; i < n; ++i) {
    const int next = (i + 1) % n;
    const double end = SectorEnd(i);
    // Each multiple of 2 pi the sector passes adds a turn's worth to the wrapped difference.
    const double turns = std::floor(end / kTwoPi) - std::floor(bars_[i] / kTwoPi);
    m[i] = cumulative[next] - cumulative[i] + turns * total;
  }
  const auto [lightest, heaviest] = std::minmax_element(m.begin(), m.end());
  last_imbalance_ = (*heaviest - *lightest) / (total / n);
  std::vector<double> bar_rate(n, 0.0);
  for (int i = 0; i < n; ++i) {
    if (i == pinned_) continue;
    bar_rate[i] = params_.k_psi * scale * (m[i] - m[(i + n - 1) % n]);
  }
  const bool euclidean = params_.metric == SectorMetric::kEuclideanBarrier;
  const double gain = 2 * params_.k_p * scale;
  // The velocity at p, and the Euler sub-steps a step of dt needs there: dt / k times the largest
  // rate of the linearised flow, gain x (M + radial stiffness), at most 1 (no overshoot).
  auto velocity_at = [&](const SectorRange& s, const Eigen::Vector2d& p, int* substeps) {
    const Accumulated acc = Integrate(mass_, s, p, euclidean);
    Eigen::Vector2d u = -gain * acc.half_gradient;
    if (euclidean) {
      // Barrier h = |p|^2 - r0^2 >= 0: the least change of u with 2 p.u >= -alpha h.
      const double h = p.squaredNorm() - r0 * r0;
      const double slack = 2 * p.dot(u) + params_.barrier_rate * h;
      if (slack < 0) u -= slack / (4 * p.squaredNorm()) * 2 * p;
    }
    const Eigen::Vector2d projected = TangentToAnnulus(p, u, r0);
    if (substeps) {
      // Pressed onto the inner circle, the agent cannot move radially: the stiff direction is held.
      const bool held = projected != u;
      const double rate = gain * (acc.mass + (held ? 0.0 : acc.radial_stiffness));
      *substeps = static_cast<int>(std::clamp(std::ceil(dt * rate), 1.0, static_cast<double>(kMaxSubsteps)));
    }
    return projected;
  };
  last_speed_ = 0;
  for (int i = 0; i < n; ++i) {
    const int next = (i + 1) % n;
    const double end = SectorEnd(i);
    // The sector as it is at the start of the step (the bars move after every agent has).
    const SectorRange s{bars_[i], end, cumulative[i], cumulative[next]};
    Eigen::Vector2d p = agents_.row(i).transpose();
    int k = 1;
    Eigen::Vector2d u = velocity_at(s, p, &k);
    last_speed_ = std::max(last_speed_, u.norm());
    substeps_[i] = k;
    const double h = dt / k;
    for (int j = 0; j < k; ++j) {
      if (j > 0) u = velocity_at(s, p, nullptr);
      p = ClampToAnnulus(p + h * u, r0);
    }
    agents_.row(i) = p.transpose();
  }
  for (int i = 0; i < n; ++i) bars_[i] += dt * bar_rate[i];
  Normalise();
}

}  // namespace covplan
