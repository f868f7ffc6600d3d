#include "coverage/plan_setup.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "covplan/coverage/fleet_start.h"

namespace covplan {

absl::Status FieldError(const std::string& field, absl::string_view problem) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", problem));
}

absl::Status ValidatePlanOptions(const PlanOptions& o) {
  if (o.agents < 1 || o.agents > 1024) return FieldError("agents", absl::StrCat("must be 1 to 1024, got ", o.agents));
  if (o.k_star < 1 || o.k_star > 3600) return FieldError("k_star", absl::StrCat("must be 1 to 3600, got ", o.k_star));
  auto positive = [](double v, const char* field) -> absl::Status {
    if (!std::isfinite(v) || !(v > 0)) return FieldError(field, absl::StrCat("must be a positive number, got ", v));
    return absl::OkStatus();
  };
  if (!std::isfinite(o.dt) || o.dt < 0) return FieldError("dt", "must be 0 (automatic) or a positive number");
  for (auto [value, field] : {std::pair{o.t_eps, "t_eps"},
                              {o.k_psi, "k_psi"},
                              {o.k_p, "k_p"},
                              {o.imbalance_tolerance, "imbalance_tolerance"},
                              {o.arrival_tolerance, "arrival_tolerance"},
                              {o.speed_tolerance, "speed_tolerance"},
                              {o.barrier_rate, "barrier_rate"}}) {
    if (absl::Status s = positive(value, field); !s.ok()) return s;
  }
  if (!std::isfinite(o.max_time) || o.max_time < 0) return FieldError("max_time", "must be 0 (default) or positive");
  if (!std::isfinite(o.max_speed) || o.max_speed < 0) {
    return FieldError("max_speed", absl::StrCat("must be 0 (no limit) or a positive number, got ", o.max_speed));
  }
  for (auto [value, field] : {std::pair{o.robot_radius, "robot_radius"}, {o.separation, "separation"}}) {
    if (!std::isfinite(value) || value < 0) {
      return FieldError(field, absl::StrCat("must be 0 or a positive number of metres, got ", value));
    }
  }
  if (o.start) {
    if (o.start->rows() != o.agents) {
      return FieldError("start", absl::StrCat("has ", o.start->rows(), " positions for ", o.agents, " agents"));
    }
    for (Eigen::Index i = 0; i < o.start->rows(); ++i) {
      if (!o.start->row(i).allFinite()) return FieldError(absl::StrCat("start[", i, "]"), "is not finite");
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<Eigen::MatrixX2d> EngineToWorld(const AnnulusMap& map, const Eigen::MatrixX2d& annulus) {
  absl::StatusOr<Eigen::MatrixX2d> world = map.ToWorld(annulus);
  if (!world.ok()) return absl::InternalError(absl::StrCat("agent left the annulus: ", world.status().message()));
  return world;
}

absl::StatusOr<PlanStart> StartPositions(const AnnulusMap& map, const PlanOptions& o) {
  PlanStart s;
  if (o.start) {
    s.world = *o.start;
    absl::StatusOr<Eigen::MatrixX2d> a = map.ToAnnulus(s.world);
    if (!a.ok()) {
      std::string message(a.status().message());
      if (message.rfind("points[", 0) == 0) message.replace(0, 6, "start");
      return absl::InvalidArgumentError(message);
    }
    s.annulus = *a;
    return s;
  }
  s.annulus = DepotPositions(map.inner_radius(), o.agents);
  absl::StatusOr<Eigen::MatrixX2d> w = EngineToWorld(map, s.annulus);
  if (!w.ok()) return w.status();
  s.world = *w;
  return s;
}

double FarthestFromTargets(const CoverageModel& model, const Eigen::MatrixX2d& positions,
                           const Eigen::MatrixX2d& targets) {
  double worst = 0;
  for (Eigen::Index k = 0; k < targets.rows(); ++k) {
    worst = std::max(worst, model.paths().Distance(positions.row(k).transpose(), targets.row(k).transpose()));
  }
  return worst;
}

Eigen::MatrixX2d ToUserOrder(const Eigen::MatrixX2d& sorted, const std::vector<int>& order) {
  Eigen::MatrixX2d out(sorted.rows(), 2);
  for (size_t i = 0; i < order.size(); ++i) out.row(order[i]) = sorted.row(i);
  return out;
}

}  // namespace covplan
