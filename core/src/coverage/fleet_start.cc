#include "covplan/coverage/fleet_start.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "covplan/coverage/length_metric.h"

namespace covplan {

constexpr double kTwoPi = 2 * M_PI;

Eigen::MatrixX2d DepotPositions(double inner_radius, int n) {
  const double gap = std::min(0.05, M_PI / n);
  const double radius = std::sqrt(inner_radius);
  Eigen::MatrixX2d annulus(n, 2);
  for (int i = 0; i < n; ++i) {
    const double angle = (i - 0.5 * (n - 1)) * gap;
    annulus.row(i) << radius * std::cos(angle), radius * std::sin(angle);
  }
  return annulus;
}

SectorStart SortAgents(const Eigen::MatrixX2d& annulus) {
  const int n = static_cast<int>(annulus.rows());
  std::vector<double> angle(n);
  for (int i = 0; i < n; ++i) angle[i] = WrapAngle(std::atan2(annulus(i, 1), annulus(i, 0)));
  SectorStart s;
  s.order.resize(n);
  std::iota(s.order.begin(), s.order.end(), 0);
  std::stable_sort(s.order.begin(), s.order.end(), [&](int a, int b) { return angle[a] < angle[b]; });
  s.agents.resize(n, 2);
  for (int i = 0; i < n; ++i) s.agents.row(i) = annulus.row(s.order[i]);
  s.bars.resize(n);
  if (n == 1) {
    s.bars[0] = angle[0] - M_PI;
  } else {
    for (int i = 0; i < n; ++i) {
      const double prev = i == 0 ? angle[s.order[n - 1]] - kTwoPi : angle[s.order[i - 1]];
      s.bars[i] = 0.5 * (prev + angle[s.order[i]]);
    }
  }
  // Agents at one angle would give coinciding bars: keep the order strict.
  for (int i = 1; i < n; ++i) s.bars[i] = std::max(s.bars[i], s.bars[i - 1] + 1e-9);
  return s;
}

int CyclicAssignment(const Eigen::MatrixX2d& agents, const Eigen::MatrixX2d& targets, double inner_radius) {
  const int n = static_cast<int>(agents.rows());
  int best = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int j = 0; j < n; ++j) {
    double cost = 0;
    for (int i = 0; i < n && cost < best_cost; ++i) {
      const double d = AnnulusDistance(agents.row(i).transpose(), targets.row((i + j) % n).transpose(), inner_radius);
      cost += d * d;
    }
    if (cost < best_cost) best_cost = cost, best = j;
  }
  return best;
}

}  // namespace covplan
