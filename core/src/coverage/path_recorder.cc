#include "coverage/path_recorder.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "covplan/coverage/length_metric.h"

namespace covplan {
namespace {

double Length(const Eigen::Vector2d& from, const std::vector<Eigen::Vector2d>& points) {
  double length = 0;
  Eigen::Vector2d last = from;
  for (const Eigen::Vector2d& p : points) {
    length += (p - last).norm();
    last = p;
  }
  return length;
}

}  // namespace

PathRecorder::PathRecorder(const CoverageModel& model, const Eigen::MatrixX2d& start, double max_speed,
                           double min_distance)
    : model_(model),
      max_speed_(max_speed),
      world_(start),
      points_(start.rows()),
      pending_(start.rows()),
      backlog_(start.rows()),
      lengths_(Eigen::VectorXd::Zero(start.rows())),
      collided_(start.rows(), 0),
      min_distance_(min_distance) {
  for (Eigen::Index i = 0; i < start.rows(); ++i) {
    points_[i].push_back(start.row(i).transpose());
    if (!model_.paths().Contains(start.row(i).transpose())) collided_[i] = 1;
  }
  MeasureClosest(world_);
}

std::vector<Eigen::Vector2d> PathRecorder::TakeFromBacklog(int i, double allowed) {
  std::vector<Eigen::Vector2d>& left = backlog_[i];
  std::vector<Eigen::Vector2d> taken;
  Eigen::Vector2d at = world_.row(i).transpose();
  double budget = max_speed_ > 0 ? allowed : std::numeric_limits<double>::infinity();
  size_t used = 0;
  for (; used < left.size(); ++used) {
    const double d = (left[used] - at).norm();
    if (d > budget) {
      at += budget / d * (left[used] - at);
      taken.push_back(at);
      break;
    }
    budget -= d;
    at = left[used];
    taken.push_back(at);
  }
  left.erase(left.begin(), left.begin() + static_cast<std::ptrdiff_t>(used));
  return taken;
}

StepLimiter PathRecorder::MappedLimiter(double dt) {
  return [this, dt](int i, const Eigen::Vector2d& p, const std::function<Eigen::Vector2d(double)>& along) {
    const Eigen::Vector2d from = world_.row(i).transpose();
    const double allowed = max_speed_ * dt;
    if (!backlog_[i].empty()) {
      // Still going round an obstacle: the agent holds in Xi while its robot walks on.
      pending_[i] = TakeFromBacklog(i, allowed);
      return 0.0;
    }
    double fraction = 1;
    bool crossed = false;
    std::vector<Eigen::Vector2d> path = model_.GeodesicPreimage(p, along(1), &crossed);
    if (crossed && max_speed_ > 0 && Length(from, path) > allowed) {
      // Across a slit: a step of any length is a walk round the obstacle in the site, which a
      // shorter step cannot shorten. The step is taken in Xi at once and walked at max_speed over
      // the steps it needs, the agent held in Xi meanwhile.
      backlog_[i] = std::move(path);
      pending_[i] = TakeFromBacklog(i, allowed);
      return 1.0;
    }
    for (int it = 0; it < 30 && max_speed_ > 0; ++it) {
      const double length = Length(from, path);
      if (length <= allowed) break;
      // The preimage is a curve: shorten in proportion, a little more, and measure again.
      fraction *= 0.999 * allowed / length;
      path = model_.GeodesicPreimage(p, along(fraction));
    }
    pending_[i] = std::move(path);
    return fraction;
  };
}

StepLimiter PathRecorder::WorldLimiter(double dt) {
  return [this, dt](int, const Eigen::Vector2d& p, const std::function<Eigen::Vector2d(double)>& along) {
    const double length = (along(1) - p).norm();
    if (max_speed_ <= 0 || length <= max_speed_ * dt) return 1.0;
    return max_speed_ * dt / length;
  };
}

void PathRecorder::Append(int i, const Eigen::Vector2d& p) {
  const Eigen::Vector2d last = points_[i].back();
  if ((p - last).norm() == 0) return;
  lengths_[i] += (p - last).norm();
  if (!collided_[i] && !(model_.paths().Contains(p) && model_.paths().Visible(last, p))) collided_[i] = 1;
  points_[i].push_back(p);
}

void PathRecorder::MeasureClosest(const Eigen::MatrixX2d& before) {
  double best = closest_ * closest_;
  const double d2 = min_distance_ * min_distance_;
  bool approached = false;
  for (Eigen::Index i = 0; i < world_.rows(); ++i) {
    for (Eigen::Index j = i + 1; j < world_.rows(); ++j) {
      const double now = (world_.row(i) - world_.row(j)).squaredNorm();
      best = std::min(best, now);
      if (now < d2 && now < (before.row(i) - before.row(j)).squaredNorm()) approached = true;
    }
  }
  closest_ = std::sqrt(best);
  close_approaches_ += approached;
}

void PathRecorder::AppendMapped() {
  const Eigen::MatrixX2d before = world_;
  for (size_t i = 0; i < pending_.size(); ++i) {
    for (const Eigen::Vector2d& p : pending_[i]) Append(static_cast<int>(i), p);
    if (!pending_[i].empty()) world_.row(i) = pending_[i].back().transpose();
    pending_[i].clear();
  }
  MeasureClosest(before);
}

void PathRecorder::AppendWorld(const Eigen::MatrixX2d& world) {
  const Eigen::MatrixX2d before = world_;
  for (Eigen::Index i = 0; i < world.rows(); ++i) Append(static_cast<int>(i), world.row(i).transpose());
  world_ = world;
  MeasureClosest(before);
}

int PathRecorder::collisions() const { return static_cast<int>(std::count(collided_.begin(), collided_.end(), 1)); }

std::vector<Eigen::MatrixX2d> PathRecorder::Finish() const {
  const double tolerance = 1e-3 * model_.diagonal();
  const PolygonPaths& site = model_.paths();
  std::vector<Eigen::MatrixX2d> out;
  for (const std::vector<Eigen::Vector2d>& raw : points_) {
    // Douglas-Peucker, iterative: a run of points is replaced by its chord only when they all lie
    // within the tolerance of it and the chord stays in the site.
    std::vector<char> keep(raw.size(), 0);
    keep.front() = keep.back() = 1;
    std::vector<std::pair<size_t, size_t>> stack = {{0, raw.size() - 1}};
    while (!stack.empty()) {
      const auto [a, b] = stack.back();
      stack.pop_back();
      if (b <= a + 1) continue;
      const Eigen::Vector2d p = raw[a], d = raw[b] - raw[a];
      const double len = d.norm();
      size_t worst = a + 1;
      double worst_distance = -1;
      for (size_t k = a + 1; k < b; ++k) {
        const Eigen::Vector2d v = raw[k] - p;
        const double t = len > 0 ? std::clamp(v.dot(d) / (len * len), 0.0, 1.0) : 0.0;
        const double distance = (v - t * d).norm();
        if (distance > worst_distance) worst_distance = distance, worst = k;
      }
      const bool inside = site.Contains(raw[a]) && site.Contains(raw[b]);
      if (worst_distance <= tolerance && (!inside || site.Visible(raw[a], raw[b]))) continue;
      keep[worst] = 1;
      stack.push_back({a, worst});
      stack.push_back({worst, b});
    }
    std::vector<Eigen::Vector2d> kept;
    for (size_t k = 0; k < raw.size(); ++k) {
      if (keep[k]) kept.push_back(raw[k]);
    }
    Eigen::MatrixX2d m(kept.size(), 2);
    for (size_t k = 0; k < kept.size(); ++k) m.row(k) = kept[k].transpose();
    out.push_back(m);
  }
  return out;
}

}  // namespace covplan
