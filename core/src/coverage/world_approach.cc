#include "coverage/world_approach.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace covplan {

WorldApproach::WorldApproach(const CoverageModel& model, const Eigen::MatrixX2d& start, const Eigen::MatrixX2d& targets,
                             double min_distance)
    : paths_(&model.paths()),
      targets_(targets),
      positions_(start),
      routes_(start.rows()),
      min_distance_(min_distance),
      waiting_(start.rows(), 0),
      detoured_(start.rows(), 0) {
  target_of_.resize(start.rows());
  for (Eigen::Index i = 0; i < start.rows(); ++i) target_of_[i] = static_cast<int>(i);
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

bool WorldApproach::Parked(int i) const {
  return routes_[i].reachable && Remaining(i) <= kParkedFraction * min_distance_;
}

double WorldApproach::MaxRemaining() const {
  double worst = 0;
  for (size_t i = 0; i < routes_.size(); ++i) worst = std::max(worst, Remaining(static_cast<int>(i)));
  return worst;
}

const PolygonPaths::Field& WorldApproach::FieldOf(int t) {
  if (to_target_.empty()) {
    to_target_.reserve(targets_.rows());
    for (Eigen::Index i = 0; i < targets_.rows(); ++i)
      to_target_.push_back(paths_->FieldFrom(targets_.row(i).transpose()));
  }
  return to_target_[t];
}

void WorldApproach::Reroute(int i) {
  Route& r = routes_[i];
  r.points = paths_->FieldFrom(positions_.row(i).transpose()).PathTo(targets_.row(target_of_[i]).transpose());
  r.next = 0;
  r.after = 0;
  r.reachable = !r.points.empty();
  for (size_t k = 1; k < r.points.size(); ++k) r.after += (r.points[k] - r.points[k - 1]).norm();
}

bool WorldApproach::SideStep(int k, const Eigen::Vector2d& intended, double length, const Eigen::MatrixX2d& before,
                             bool detour) {
  const Eigen::Vector2d from = positions_.row(k).transpose();
  const Eigen::Vector2d heading = intended - from;
  if (!(length > 0) || !(heading.norm() > 0)) return false;
  const PolygonPaths::Field& home = FieldOf(target_of_[k]);
  const double d2 = min_distance_ * min_distance_;
  const double now = home.To(from);
  double best = now;
  Eigen::Vector2d chosen = from;
  const Eigen::Vector2d u = heading.normalized();
  double detour_best = std::numeric_limits<double>::infinity();
  Eigen::Vector2d detour_point = from;
  for (double degrees : {30.0, -30.0, 60.0, -60.0, 90.0, -90.0, 120.0, -120.0, 150.0, -150.0}) {
    if (std::abs(degrees) > 90 && !detour) break;  // backwards: only round a parked robot
    const double a = degrees * M_PI / 180;
    const Eigen::Vector2d p = from + length * Eigen::Vector2d(u.x() * std::cos(a) - u.y() * std::sin(a),
                                                              u.x() * std::sin(a) + u.y() * std::cos(a));
    if (!paths_->Contains(p) || !paths_->Visible(from, p)) continue;
    bool clear = true;
    for (Eigen::Index j = 0; j < positions_.rows() && clear; ++j) {
      if (j == k) continue;
      for (const Eigen::Vector2d& q :
           {Eigen::Vector2d(positions_.row(j).transpose()), Eigen::Vector2d(before.row(j).transpose())}) {
        const double after = (p - q).squaredNorm();
        clear = clear && (after >= d2 || after >= (from - q).squaredNorm());
      }
    }
    if (!clear) continue;
    const double left = home.To(p);
    if (left < best) {
      best = left;
      chosen = p;
    }
    if (detour && left < detour_best) {
      detour_best = left;
      detour_point = p;
    }
  }
  if (!(best < now)) {
    if (!(detour_best < std::numeric_limits<double>::infinity())) return false;
    chosen = detour_point;
    detoured_[k] = 1;
  }
  positions_.row(k) = chosen.transpose();
  Reroute(k);
  return true;
}

bool WorldApproach::Trade(int k, int j) {
  if (!routes_[k].reachable || !routes_[j].reachable) return false;
  const int tk = target_of_[k], tj = target_of_[j];
  const Eigen::Vector2d at_k = positions_.row(k).transpose(), at_j = positions_.row(j).transpose();
  const double dkk = FieldOf(tk).To(at_k), djj = FieldOf(tj).To(at_j);
  const double dkj = FieldOf(tj).To(at_k), djk = FieldOf(tk).To(at_j);
  const double own = dkk * dkk + djj * djj, traded = dkj * dkj + djk * djk;
  // The sum of the squared lengths still to go must fall: a robot parked on the way of another
  // (a^2 + b^2 < (a + b)^2) trades, two that want each other's places trade, and since every
  // trade lowers it by a margin, trades cannot go round in circles (the assignment that minimises
  // it is the one whose straight paths never cross, Turpin et al.'s CAPT).
  if (!(traded < own - kTradeGain * min_distance_ * min_distance_)) return false;
  std::swap(target_of_[k], target_of_[j]);
  Reroute(k);
  Reroute(j);
  return true;
}

void WorldApproach::Advance(Route& r, int i, double dt, double rate, double max_speed) {
  if (!r.reachable || r.next >= r.points.size()) return;
  double travel = Remaining(i) * -std::expm1(-rate * dt);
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

double WorldApproach::Step(double dt, double rate, double max_speed) {
  const int n = static_cast<int>(routes_.size());
  const Eigen::MatrixX2d before = positions_;
  std::vector<std::pair<size_t, double>> was(n);  // each route's next point and length beyond it
  for (int i = 0; i < n; ++i) {
    was[i] = {routes_[i].next, routes_[i].after};
    Advance(routes_[i], i, dt, rate, max_speed);
  }
  if (min_distance_ > 0 && n > 1) {
    // A pair breaks the rule when it ends closer than the distance and closer than it was; the
    // later agent of it that may still wait is put back. Each pass puts one more back.
    const double d2 = min_distance_ * min_distance_;
    std::vector<char> held(n, 0);
    for (int pass = 0; pass < n; ++pass) {
      bool changed = false;
      for (int i = 0; i < n && !changed; ++i) {
        for (int j = i + 1; j < n; ++j) {
          const double now = (positions_.row(i) - positions_.row(j)).squaredNorm();
          if (now >= d2 || now >= (before.row(i) - before.row(j)).squaredNorm()) continue;
          const bool i_may = !held[i] && waiting_[i] < kPatience, j_may = !held[j] && waiting_[j] < kPatience;
          if (!i_may && !j_may) continue;  // both as they were, or one out of patience
          // The one that may still wait; of two that may, see below.
          int k = j_may ? j : i;
          if (i_may && j_may) {
            // The one with less of its way to go gives way (the farther target is deeper in the
            // dead end), unless it stands on its target: one parked is never the one held.
            const bool i_first = Parked(i) != Parked(j) ? Parked(i) : Remaining(i) > Remaining(j);
            k = i_first ? j : i;
          }
          const Eigen::Vector2d intended = positions_.row(k).transpose();
          positions_.row(k) = before.row(k);
          routes_[k].next = was[k].first;
          routes_[k].after = was[k].second;
          // Aside, round the other, nearer its target, where it can; else it trades targets with
          // the other where that lowers their squared ways to go (Trade); else, kept waiting a
          // while (a robot parked in a driveway straight ahead), it steps round without getting
          // nearer; else it waits.
          const double length = (intended - before.row(k).transpose()).norm();
          if (SideStep(k, intended, length, before, /*detour=*/false)) {
            sidesteps_ += 1;
            held[k] = 2;  // aside: final for this step, not waiting
          } else if (Trade(k, k == j ? i : j)) {
            trades_ += 1;
            held[k] = 3;  // waits this step where it is, for a new target: its count starts again
          } else if (waiting_[k] >= kDetourAfter && SideStep(k, intended, length, before, /*detour=*/true)) {
            sidesteps_ += 1;
            held[k] = 2;
          } else {
            held[k] = 1;
          }
          changed = true;
          break;
        }
      }
      if (!changed) break;
    }
    for (int i = 0; i < n; ++i) {
      // A step round a parked robot keeps the count (the next one may go round too); a step
      // nearer the target, or one not held, starts it again.
      waiting_[i] = held[i] == 1 ? waiting_[i] + 1 : detoured_[i] ? waiting_[i] : 0;
      waits_ += held[i] == 1;
      detoured_[i] = 0;
    }
  }
  return MaxRemaining();
}

}  // namespace covplan
