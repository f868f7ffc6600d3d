#include "covplan/coverage/bar_dynamics.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "covplan/coverage/length_metric.h"

namespace covplan {
namespace {

constexpr double kTwoPi = 2 * M_PI;
constexpr double kPercent = 100.0;  // the paper's gains act on workloads in percent of the total

// Thomas's algorithm: sub-diagonal a (a[0] unused), diagonal b, super-diagonal c (c[n-1] unused).
Eigen::VectorXd SolveTridiagonal(const Eigen::VectorXd& a, const Eigen::VectorXd& b, const Eigen::VectorXd& c,
                                 const Eigen::VectorXd& d) {
  const Eigen::Index n = b.size();
  Eigen::VectorXd cp(n), dp(n), x(n);
  cp[0] = c[0] / b[0];
  dp[0] = d[0] / b[0];
  for (Eigen::Index i = 1; i < n; ++i) {
    const double m = b[i] - a[i] * cp[i - 1];
    cp[i] = i + 1 < n ? c[i] / m : 0.0;
    dp[i] = (d[i] - a[i] * dp[i - 1]) / m;
  }
  x[n - 1] = dp[n - 1];
  for (Eigen::Index i = n - 2; i >= 0; --i) x[i] = dp[i] - cp[i] * x[i + 1];
  return x;
}

}  // namespace

Eigen::VectorXd SolveCyclicTridiagonal(const Eigen::VectorXd& a, const Eigen::VectorXd& b, const Eigen::VectorXd& c,
                                       const Eigen::VectorXd& d) {
  const Eigen::Index n = b.size();
  if (n == 1) return Eigen::VectorXd::Constant(1, d[0] / (a[0] + b[0] + c[0]));
  if (n == 2) {
    // Both neighbours of each row are the other row.
    const double p = a[0] + c[0], q = a[1] + c[1], det = b[0] * b[1] - p * q;
    return Eigen::Vector2d((d[0] * b[1] - p * d[1]) / det, (b[0] * d[1] - q * d[0]) / det);
  }
  // Sherman-Morrison: the corners a[0] (row 0, column n-1) and c[n-1] (row n-1, column 0) as a
  // rank-one correction of a tridiagonal matrix.
  const double top_right = a[0], bottom_left = c[n - 1];
  const double gamma = -b[0];
  Eigen::VectorXd bb = b;
  bb[0] = b[0] - gamma;
  bb[n - 1] = b[n - 1] - bottom_left * top_right / gamma;
  const Eigen::VectorXd x = SolveTridiagonal(a, bb, c, d);
  Eigen::VectorXd u = Eigen::VectorXd::Zero(n);
  u[0] = gamma;
  u[n - 1] = bottom_left;
  const Eigen::VectorXd z = SolveTridiagonal(a, bb, c, u);
  const double fact = (x[0] + top_right * x[n - 1] / gamma) / (1 + z[0] + top_right * z[n - 1] / gamma);
  return x - fact * z;
}

BarDynamics::BarDynamics(const PushedMass& mass, BarLaw law, double k_psi) : mass_(mass), law_(law), k_psi_(k_psi) {}

absl::Status BarDynamics::Reset(const std::vector<double>& bars) {
  const size_t n = bars.size();
  if (n == 0) return absl::InvalidArgumentError("agents: at least one agent is needed");
  for (size_t i = 0; i + 1 < n; ++i) {
    if (!(bars[i + 1] > bars[i])) return absl::InvalidArgumentError(absl::StrCat("bars[", i + 1, "]: not increasing"));
  }
  if (!(bars.back() < bars.front() + kTwoPi)) return absl::InvalidArgumentError("bars: span more than one turn");
  bars_ = bars;
  pinned_ = -1;
  cumulative_.assign(n, 0.0);
  Normalise();
  for (size_t i = 0; i < n; ++i) Refresh(static_cast<int>(i));
  return absl::OkStatus();
}

void BarDynamics::Normalise() {
  const double shift = kTwoPi * std::floor(bars_[0] / kTwoPi);
  if (shift != 0) {
    for (double& b : bars_) b -= shift;
    for (size_t i = 0; i < cumulative_.size(); ++i) Refresh(static_cast<int>(i));
  }
}

void BarDynamics::Refresh(int i) { cumulative_[i] = mass_.Unwrapped(bars_[i]); }

void BarDynamics::Pin(int bar, double angle) {
  pinned_ = bar;
  if (bar < 0) return;
  // The representative of `angle` nearest the bar's current value keeps the cyclic order.
  bars_[bar] += std::remainder(angle - bars_[bar], kTwoPi);
  Refresh(bar);
  Normalise();
}

void BarDynamics::Rotate(double delta) {
  for (double& b : bars_) b += delta;
  Normalise();
  for (int i = 0; i < size(); ++i) Refresh(i);
}

Eigen::VectorXd BarDynamics::Workloads() const {
  const int n = size();
  Eigen::VectorXd m(n);
  for (int i = 0; i < n; ++i) {
    const double end = i + 1 < n ? cumulative_[i + 1] : cumulative_[0] + mass_.total();
    m[i] = end - cumulative_[i];
  }
  return m;
}

double BarDynamics::Imbalance() const {
  const Eigen::VectorXd m = Workloads();
  return (m.maxCoeff() - m.minCoeff()) / m.mean();
}

void BarDynamics::Step(double dt) {
  if (size() < 2 || !(dt > 0)) return;
  if (law_ == BarLaw::kNormalized) {
    StepNormalized(dt);
  } else {
    StepPaper(dt, 0);
  }
}

void BarDynamics::StepNormalized(double dt) {
  const int n = size();
  const double total = mass_.total();
  // The normalised gain, mass per (time unit x mass) of imbalance.
  const double base = k_psi_ * kPercent / kTwoPi;
  // The slowest mode decays at 4 g sin^2(pi / N) unpinned, 4 g sin^2(pi / 2N) pinned: both at
  // the N = 4 unpinned rate, 4 base sin^2(pi / 4).
  const double slowest = std::pow(std::sin(M_PI / (pinned_ < 0 ? n : 2 * n)), 2);
  const double g = base * 0.5 / slowest;
  const Eigen::VectorXd m = Workloads();
  Eigen::VectorXd a(n), b(n), c(n), rhs(n);
  for (int i = 0; i < n; ++i) {
    const double gi = i == pinned_ ? 0.0 : g * dt;
    a[i] = -gi;
    c[i] = -gi;
    b[i] = 1 + 2 * gi;
    rhs[i] = gi * (m[i] - m[(i + n - 1) % n]);
  }
  const Eigen::VectorXd delta = SolveCyclicTridiagonal(a, b, c, rhs);
  std::vector<double> target(n);
  for (int i = 0; i < n; ++i) target[i] = cumulative_[i] + delta[i];
  for (int i = 1; i < n; ++i) target[i] = std::max(target[i], target[i - 1]);  // rounding only
  target[n - 1] = std::min(target[n - 1], target[0] + total);
  auto exact = [&](int i) {
    const double turns = std::floor(target[i] / total);
    bars_[i] = mass_.InverseCumulative(target[i] - turns * total) + turns * kTwoPi;
    Refresh(i);
  };
  // A settling bar moves little: one Newton step on the cumulative from where it is (the bin's
  // mean density as slope) lands close, and the cumulative there is the one evaluation a bar's
  // move needs anyway. Kept when it lands within a quarter of the move from the target (the step
  // is then 0.75 to 1.25 of the implicit one, still a contraction); else the exact inverse.
  bool newton = false;
  for (int i = 0; i < n; ++i) {
    const double move = target[i] - cumulative_[i];
    if (i == pinned_ || std::abs(move) <= 1e-15 * total) continue;
    const double slope = mass_.AngularDensity(bars_[i]);
    const double from = bars_[i], from_c = cumulative_[i];
    if (slope > 0 && std::abs(move / slope) < 0.5 * mass_.cell_bin_width()) {
      bars_[i] += move / slope;
      Refresh(i);
      if (std::abs(cumulative_[i] - target[i]) <= 0.25 * std::abs(move)) {
        newton = true;
        continue;
      }
      bars_[i] = from, cumulative_[i] = from_c;
    }
    exact(i);
  }
  // Newton's landings are not exact: where two came out of order, both go to their exact place
  // (exact places keep the targets' order), until none is out of order.
  std::vector<bool> placed(n, false);
  for (bool again = newton; again;) {
    again = false;
    for (int i = 0; i < n; ++i) {
      const int j = (i + 1) % n;
      const double next_bar = j ? bars_[j] : bars_[0] + kTwoPi, next_c = j ? cumulative_[j] : cumulative_[0] + total;
      if (next_bar > bars_[i] && next_c >= cumulative_[i]) continue;
      for (int k : {i, j}) {
        if (k == pinned_ || placed[k]) continue;
        exact(k);
        placed[k] = true;
        again = true;
      }
    }
  }
  // Bars that met on a plateau of the cumulative (no mass between them) keep a strict order.
  for (int i = 1; i < n; ++i) bars_[i] = std::max(bars_[i], std::nextafter(bars_[i - 1], 1e300));
  Normalise();
}

void BarDynamics::StepPaper(double dt, int depth) {
  const int n = size();
  const double scale = k_psi_ * kPercent / mass_.total();
  const Eigen::VectorXd m = Workloads();
  std::vector<double> omega(n);
  for (int i = 0; i < n; ++i) omega[i] = mass_.AngularDensity(bars_[i]);
  // (I - dt J) step = dt f with J = scale (omega_(i-1), -2 omega_i, omega_(i+1)) by rows.
  Eigen::VectorXd a(n), b(n), c(n), rhs(n);
  for (int i = 0; i < n; ++i) {
    const bool held = i == pinned_;
    const double k = held ? 0.0 : dt * scale;
    a[i] = -k * omega[(i + n - 1) % n];
    c[i] = -k * omega[(i + 1) % n];
    b[i] = 1 + 2 * k * omega[i];
    rhs[i] = held ? 0.0 : k * (m[i] - m[(i + n - 1) % n]);
  }
  const Eigen::VectorXd step = SolveCyclicTridiagonal(a, b, c, rhs);
  std::vector<double> next(n);
  for (int i = 0; i < n; ++i) next[i] = bars_[i] + step[i];
  bool ordered = next[n - 1] < next[0] + kTwoPi;
  for (int i = 0; i + 1 < n && ordered; ++i) ordered = next[i + 1] > next[i];
  if (!ordered && depth < 12) {
    // The linearisation overshot somewhere the density changes fast: two half steps.
    StepPaper(0.5 * dt, depth + 1);
    StepPaper(0.5 * dt, depth + 1);
    return;
  }
  if (!ordered) return;  // hold rather than break the order
  for (int i = 0; i < n; ++i) {
    if (next[i] == bars_[i]) continue;
    bars_[i] = next[i];
    Refresh(i);
  }
  Normalise();
}

}  // namespace covplan
