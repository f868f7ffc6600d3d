#include "coverage/world_approach.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace covplan {

WorldApproach::WorldApproach(const CoverageModel& model, const Eigen::MatrixX2d& start, const Eigen::MatrixX2d& targets)
    : positions_(start), routes_(start.rows()) {
  const PolygonPaths& paths = model.paths();
  for (Eigen::Index i = 0; i < start.rows(); ++i) {
    Route& r = routes_[i];
    r.points = paths.FieldFrom(start.row(i).transpose()).PathTo(targets.row(i).transpose());
    if (r.points.empty()) {
      r.reachable = false;
      continue;
    }
    // A start outside the free space comes back in first, to its nearest point.
    const Eigen::Vector2d in = paths.Project(start.row(i).transpose());
    if ((in - start.row(i).transpose()).norm() > 0) r.points.insert(r.points.begin(), in);
    for (size_t k = 1; k < r.points.size(); ++k) r.after += (r.points[k] - r.points[k - 1]).norm();
  }
}

double WorldApproach::Remaining(int i) const {
  const Route& r = routes_[i];
  if (!r.reachable) return std::numeric_limits<double>::infinity();
  if (r.next >= r.points.size()) return 0;
  return (r.points[r.next] - positions_.row(i).transpose()).norm() + r.after;
}

double WorldApproach::MaxRemaining() const {
  double worst = 0;
  for (size_t i = 0; i < routes_.size(); ++i) worst = std::max(worst, Remaining(static_cast<int>(i)));
  return worst;
}

double WorldApproach::Step(double dt, double rate, double max_speed) {
  for (size_t i = 0; i < routes_.size(); ++i) {
    Route& r = routes_[i];
    if (!r.reachable || r.next >= r.points.size()) continue;
    double travel = Remaining(static_cast<int>(i)) * -std::expm1(-rate * dt);
    if (max_speed > 0) travel = std::min(travel, max_speed * dt);
    const Eigen::Vector2d p = positions_.row(i).transpose();
    const Eigen::Vector2d to = r.points[r.next] - p;
    const double leg = to.norm();
    if (travel >= leg) {
      // The corner (or the target) is reached: the step ends there.
      positions_.row(i) = r.points[r.next].transpose();
      if (++r.next < r.points.size()) r.after -= (r.points[r.next] - r.points[r.next - 1]).norm();
      r.after = std::max(r.after, 0.0);
    } else {
      positions_.row(i) = (p + travel * to / leg).transpose();
    }
  }
  return MaxRemaining();
}

}  // namespace covplan
