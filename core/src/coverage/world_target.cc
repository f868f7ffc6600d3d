#include "covplan/coverage/world_target.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "covplan/coverage/coverage_cost.h"
#include "covplan/coverage/length_metric.h"

namespace covplan {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Sectors wider than this can have a minimum on each side of the obstacle: a coarse grid over the
// sector adds starts (as SectorCentroid does in Xi).
constexpr double kWideSector = 0.75 * M_PI;

struct Descent {
  Eigen::Vector2d point;
  SectorWorldCost cost;
};

// Lloyd steps p <- p - grad / 2m (exact in one step where the sector is all in sight), halved until
// the value falls and the point stays in the sector.
Descent Descend(const CoverageModel& model, const SectorQuadrature& q, int i, Descent d, WorldQuadrature quadrature,
                int& evaluations) {
  // A millimetre per 100 m: the cost is flat to (1e-5)^2 relative there.
  const double tolerance = 1e-5 * model.diagonal();
  for (int it = 0; it < 100 && d.cost.mass > 0; ++it) {
    const Eigen::Vector2d step = -d.cost.gradient / (2 * d.cost.mass);
    if (!(step.norm() > tolerance)) break;
    bool accepted = false;
    for (double t = 1; t * step.norm() > tolerance; t *= 0.5) {
      const Eigen::Vector2d p = d.point + t * step;
      if (!InSector(model, q, i, p)) continue;
      SectorWorldCost c = EvaluateSectorWorldCost(model, q, i, p, true, quadrature);
      ++evaluations;
      if (c.value < d.cost.value) {
        const double moved = (p - d.point).norm();
        d = {p, c};
        accepted = moved > tolerance;
        break;
      }
    }
    if (!accepted) break;
  }
  return d;
}

}  // namespace

SectorWorldCost EvaluateSectorWorldCost(const CoverageModel& model, const SectorQuadrature& q, int i,
                                        const Eigen::Vector2d& p, bool with_gradient, WorldQuadrature quadrature) {
  const PolygonPaths& paths = model.paths();
  const PolygonPaths::Field field = paths.FieldFrom(p);
  SectorWorldCost out;
  Eigen::Vector2d g;
  auto add = [&](const MassNode& n, const PolygonPaths::Query& query) {
    out.mass += n.mass;
    out.value += n.mass * NodeSquaredDistance(field, query, n, with_gradient ? &g : nullptr);
    if (with_gradient) out.gradient += n.mass * g;
  };
  // A slice's query is its whole cell's (the corners the cell's centre sees).
  auto query_of = [&](const MassNode& n) { return n.cell >= 0 ? model.CellQuery(n.cell) : paths.MakeQuery(n.world); };
  if (quadrature == WorldQuadrature::kCoarse) {
    q.ForEachCoarse(i, [&](const MassNode& n, int bin) {
      if (n.mass > 0) add(n, bin >= 0 ? model.BinQuery(bin) : query_of(n));
    });
  } else {
    q.ForEach(i, [&](const MassNode& n, int) {
      if (n.mass > 0) add(n, query_of(n));
    });
  }
  return out;
}

bool InSector(const CoverageModel& model, const SectorQuadrature& q, int i, const Eigen::Vector2d& p) {
  if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !model.paths().Contains(p)) return false;
  if (q.size() == 1) return true;
  absl::StatusOr<Eigen::MatrixX2d> w = model.map().ToAnnulus(p.transpose());
  if (!w.ok()) return false;
  const double a = q.bars()[i];
  const double angle = a + WrapAngle(std::atan2((*w)(0, 1), (*w)(0, 0)) - a);
  return angle <= q.SectorEnd(i);
}

WorldTarget MinimiseSectorWorldCost(const CoverageModel& model, const SectorQuadrature& q, int i,
                                    const std::vector<Eigen::Vector2d>& starts, const WorldTargetOptions& options) {
  WorldTarget out;
  if (!starts.empty()) out.point = starts.front();
  std::vector<Eigen::Vector2d> candidates;
  bool warm = false;
  for (size_t k = 0; k < starts.size(); ++k) {
    if (!InSector(model, q, i, starts[k])) continue;
    candidates.push_back(starts[k]);
    warm |= k > 0;
  }
  WorldTargetOptions own = options;
  if (!own.multistart && own.multistart_if_cold && !warm) own.multistart = true;
  // The sector's heaviest cells: where its work is piled (a peak, a narrow part's far end).
  std::vector<const MassNode*> heavy;
  double mass = 0;
  q.ForEach(i, [&](const MassNode& n, int) {
    mass += n.mass;
    if (n.mass > 0) heavy.push_back(&n);
  });
  if (!(mass > 0)) {
    out.value = 0;
    return out;
  }
  constexpr size_t kHeavy = 3;
  const size_t keep = own.multistart ? std::min(kHeavy, heavy.size()) : 0;
  std::partial_sort(heavy.begin(), heavy.begin() + keep, heavy.end(),
                    [](const MassNode* a, const MassNode* b) { return a->mass > b->mass; });
  for (size_t k = 0; k < keep; ++k) {
    if (InSector(model, q, i, heavy[k]->world)) candidates.push_back(heavy[k]->world);
  }
  // A wide sector: the best two points of a coarse grid of its annulus image, mapped back.
  const double a = q.bars()[i], b = q.SectorEnd(i);
  if (own.multistart && b - a > kWideSector) {
    const double r0 = q.mass().inner_radius();
    Eigen::MatrixX2d grid(16 * 3, 2);
    for (int j = 0; j < 16; ++j) {
      const double angle = a + (b - a) * (j + 0.5) / 16;
      int k = 0;
      for (double radius : {r0 + 0.15 * (1 - r0), std::sqrt(r0), 1 - 0.15 * (1 - r0)}) {
        grid.row(3 * j + k++) << radius * std::cos(angle), radius * std::sin(angle);
      }
    }
    absl::StatusOr<Eigen::MatrixX2d> world = model.map().ToWorld(grid);
    if (world.ok()) {
      std::vector<std::pair<double, Eigen::Vector2d>> ranked;
      for (Eigen::Index r = 0; r < world->rows(); ++r) {
        const Eigen::Vector2d p = world->row(r).transpose();
        if (InSector(model, q, i, p)) {
          ranked.push_back({EvaluateSectorWorldCost(model, q, i, p, false, WorldQuadrature::kCoarse).value, p});
        }
      }
      std::sort(ranked.begin(), ranked.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
      for (size_t r = 0; r < std::min<size_t>(2, ranked.size()); ++r) candidates.push_back(ranked[r].second);
    }
  }
  if (candidates.empty()) {
    // No start lies in the sector (a sliver between two close bars): its heaviest cell, projected.
    candidates.push_back(model.paths().Project(heavy.front()->world));
  }
  std::vector<Descent> evaluated;
  for (const Eigen::Vector2d& c : candidates) {
    evaluated.push_back({c, EvaluateSectorWorldCost(model, q, i, c, true, options.quadrature)});
    ++out.evaluations;
  }
  std::sort(evaluated.begin(), evaluated.end(),
            [](const Descent& x, const Descent& y) { return x.cost.value < y.cost.value; });
  // Descend from the best two distinct starts: a second basin (the other way round the obstacle,
  // a second cluster of work) is often only a little worse at its start.
  Descent best{Eigen::Vector2d::Zero(), {}};
  best.cost.value = kInf;
  int descents = 0;
  const int most = own.multistart ? 2 : 1;
  std::vector<Eigen::Vector2d> begun;
  for (const Descent& d : evaluated) {
    if (descents == most) break;
    const bool seen = std::any_of(begun.begin(), begun.end(), [&](const Eigen::Vector2d& p) {
      return (p - d.point).norm() <= 1e-6 * model.diagonal();
    });
    if (seen) continue;
    begun.push_back(d.point);
    ++descents;
    const Descent end = Descend(model, q, i, d, options.quadrature, out.evaluations);
    if (end.cost.value < best.cost.value) best = end;
  }
  out.point = best.point;
  out.value = best.cost.value;
  return out;
}

int SeparateTargets(const CoverageModel& model, const SectorQuadrature& q, double min_distance,
                    Eigen::MatrixX2d& targets, std::vector<double>& values, int* unresolved) {
  const int n = static_cast<int>(targets.rows());
  if (unresolved) *unresolved = 0;
  if (!(min_distance > 0) || n < 2) return 0;
  std::vector<double> mass(n, 0);
  for (int i = 0; i < n; ++i) mass[i] = q.mass().Sector(q.bars()[i], q.SectorEnd(i));
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int x, int y) { return mass[x] > mass[y]; });
  std::vector<int> placed;
  int moved = 0;
  // A hair over the distance, so that rounding cannot bring a ring point back inside it.
  const double clear = min_distance * (1 + 1e-9);
  auto is_clear = [&](const Eigen::Vector2d& p) {
    return std::all_of(placed.begin(), placed.end(),
                       [&](int j) { return (targets.row(j).transpose() - p).norm() >= clear; });
  };
  // Grid offsets about a target by distance, nearest first: a sector may be a strip thinner than
  // the separation (a narrow part split lengthwise), so the clear points are sought on a grid of
  // 1/16 of it, out to 12 separations. Built once, in grid units.
  static const std::vector<Eigen::Vector2d>* const kOffsets = [] {
    constexpr int kReach = 12 * 16;
    auto* offsets = new std::vector<Eigen::Vector2d>;
    for (int x = -kReach; x <= kReach; ++x) {
      for (int y = -kReach; y <= kReach; ++y) {
        if (x * x + y * y <= kReach * kReach) offsets->emplace_back(x, y);
      }
    }
    std::stable_sort(offsets->begin(), offsets->end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
      return a.squaredNorm() < b.squaredNorm();
    });
    return offsets;
  }();
  const double spacing = min_distance / 16;
  for (int i : order) {
    const Eigen::Vector2d at = targets.row(i).transpose();
    if (is_clear(at)) {
      placed.push_back(i);
      continue;
    }
    // F_i grows about its minimiser like m_i |p - at|^2 where the sector is in sight: the clear
    // points of the sector nearest `at` are the candidates, the lowest F_i among the first few wins.
    constexpr int kCandidates = 6;
    double best = kInf;
    Eigen::Vector2d best_point = at;
    int found = 0;
    for (const Eigen::Vector2d& o : *kOffsets) {
      const Eigen::Vector2d p = at + spacing * o;
      if (!is_clear(p) || !InSector(model, q, i, p)) continue;
      const double v = EvaluateSectorWorldCost(model, q, i, p, false).value;
      if (v < best) best = v, best_point = p;
      if (++found == kCandidates) break;
    }
    if (best < kInf) {
      targets.row(i) = best_point.transpose();
      values[i] = best;
      ++moved;
    } else if (unresolved) {
      ++*unresolved;
    }
    placed.push_back(i);
  }
  return moved;
}

}  // namespace covplan
