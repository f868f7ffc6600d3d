#include "covplan/coverage/balanced_partition.h"

#include <algorithm>
#include <cmath>

namespace covplan {

std::vector<double> BalancedBars(const PushedMass& mass, double c0, int n) {
  const double total = mass.total();
  c0 -= total * std::floor(c0 / total);
  // The targets that wrapped past the total come first: the bars are then all in [0, 2 pi),
  // increasing, none rounded by an added turn (an angle past 2 pi has a coarser last place).
  std::vector<double> targets(n);
  for (int i = 0; i < n; ++i) {
    // c0 + i M / n in one product, so every target is as exact as the division allows.
    double target = c0 + total * static_cast<double>(i) / n;
    if (target >= total) target -= total;
    targets[i] = target;
  }
  std::rotate(targets.begin(), std::min_element(targets.begin(), targets.end()), targets.end());
  std::vector<double> bars(n);
  for (int i = 0; i < n; ++i) {
    bars[i] = mass.InverseCumulative(targets[i]);
    if (i > 0 && !(bars[i] > bars[i - 1])) bars[i] = std::nextafter(bars[i - 1], 1e300);
  }
  return bars;
}

}  // namespace covplan
