#include "covplan/geometry/polyline_simplify.h"

#include <cmath>
#include <utility>
#include <vector>

#include "covplan/geometry/region.h"

namespace covplan {

Eigen::MatrixX2d SimplifyPolyline(const Eigen::MatrixX2d& line, double tolerance) {
  const Eigen::Index n = line.rows();
  if (n <= 2) return line;
  std::vector<bool> keep(n, false);
  keep[0] = keep[n - 1] = true;
  // An explicit stack: a bar of 10^5 vertices must not recurse that deep.
  std::vector<std::pair<Eigen::Index, Eigen::Index>> stack = {{0, n - 1}};
  while (!stack.empty()) {
    auto [a, b] = stack.back();
    stack.pop_back();
    const Eigen::Vector2d pa = line.row(a), pb = line.row(b);
    const Eigen::Vector2d d = pb - pa;
    const double len = d.norm();
    double worst = -1;
    Eigen::Index at = -1;
    for (Eigen::Index i = a + 1; i < b; ++i) {
      const Eigen::Vector2d q = line.row(i).transpose() - pa;
      // Distance to the segment, not the line: a polyline that doubles back keeps its turn.
      const double t = len > 0 ? std::clamp(q.dot(d) / (len * len), 0.0, 1.0) : 0.0;
      const double dist = (q - t * d).norm();
      if (dist > worst) worst = dist, at = i;
    }
    if (at >= 0 && worst > tolerance) {
      keep[at] = true;
      stack.push_back({a, at});
      stack.push_back({at, b});
    }
  }
  Eigen::Index kept = 0;
  for (Eigen::Index i = 0; i < n; ++i) kept += keep[i];
  Eigen::MatrixX2d out(kept, 2);
  for (Eigen::Index i = 0, k = 0; i < n; ++i) {
    if (keep[i]) out.row(k++) = line.row(i);
  }
  return out;
}

}  // namespace covplan
