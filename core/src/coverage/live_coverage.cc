#include "covplan/coverage/live_coverage.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <set>
#include <utility>

#include "absl/strings/str_cat.h"
#include "covplan/coverage/fleet_start.h"
#include "covplan/coverage/length_metric.h"
#include "covplan/coverage/world_target.h"

namespace covplan {

struct LiveCoverage::State {
  std::shared_ptr<const CoverageModel> model;
  LiveParams params;
  double dt = 0;
  double time = 0;
  std::vector<std::string> ids;  // sector order
  std::unique_ptr<SectorDynamics> dynamics;
  // World placement's targets. `last_target` keeps each id's latest one (searched or adopted; the
  // warm start after a join, a leave or a new density); `targets`, searched here, is a cache of the
  // bars in sector order, world metres.
  bool external = false;   // the owner computes them (set_external_targets)
  int64_t generation = 0;  // of the model and parameters; see LiveTargetRequest
  bool targets_stale = true;
  Eigen::MatrixX2d targets;
  std::map<std::string, Eigen::Vector2d> last_target;
  int research = 0;  // the sector whose target is searched again from all its starts next
  // The last request's partition, and which of its sectors a search adopted since has searched
  // from all their starts (sector order). Counted when adopted, not when asked for: the owner's
  // worker may drop a request for a newer one.
  std::vector<double> requested_bars;
  std::vector<std::string> requested_ids;
  int64_t requested_generation = 0;
  std::vector<char> researched;
  // Following the dynamics' agents in the site (the annulus placement on a site with several
  // obstacles): the image an agent is walking round an obstacle to, held until it arrives. The
  // dynamics' agent is put where the fleet reports, and a step of it along a slit lands on either
  // side of the slit by a hair: re-deciding every period sends the robot back and forth.
  std::map<std::string, Eigen::Vector2d> walking_to;
};

namespace {

constexpr double kTwoPi = 2 * M_PI;
// Bars that moved less than this (radians) leave the world targets where they are: a settled
// session's bars still move by rounding.
constexpr double kBarsMoved = 1e-9;

// Unique across every LiveCoverage of the process, so a search taken from one (or from before a
// change) is never adopted by another.
int64_t NextGeneration() {
  static std::atomic<int64_t> next{1};
  return next.fetch_add(1, std::memory_order_relaxed);
}

absl::Status CheckGain(const char* field, double value) {
  if (!(std::isfinite(value) && value > 0)) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": must be a positive number, got ", value));
  }
  return absl::OkStatus();
}

}  // namespace

LiveCoverage::LiveCoverage(std::unique_ptr<State> state) : state_(std::move(state)) {}
LiveCoverage::LiveCoverage(LiveCoverage&&) noexcept = default;
LiveCoverage& LiveCoverage::operator=(LiveCoverage&&) noexcept = default;
LiveCoverage::~LiveCoverage() = default;

absl::StatusOr<LiveCoverage> LiveCoverage::Create(std::shared_ptr<const CoverageModel> model, const LiveParams& params,
                                                  const std::vector<std::string>& ids, const Eigen::MatrixX2d& start) {
  if (ids.empty()) return absl::InvalidArgumentError("agents: at least one agent is needed");
  if (start.rows() != static_cast<Eigen::Index>(ids.size())) {
    return absl::InvalidArgumentError(absl::StrCat("agents: ", start.rows(), " positions for ", ids.size(), " ids"));
  }
  std::set<std::string> seen;
  for (size_t i = 0; i < ids.size(); ++i) {
    if (!seen.insert(ids[i]).second) {
      return absl::InvalidArgumentError(absl::StrCat("agents[", i, "].id: \"", ids[i], "\" is repeated"));
    }
  }
  if (absl::Status s = CheckGain("k_psi", params.sector.k_psi); !s.ok()) return s;
  if (absl::Status s = CheckGain("k_p", params.sector.k_p); !s.ok()) return s;
  if (!std::isfinite(params.dt) || params.dt < 0) {
    return absl::InvalidArgumentError(absl::StrCat("dt: must be 0 (automatic) or a positive number, got ", params.dt));
  }
  auto state = std::make_unique<State>();
  state->model = std::move(model);
  state->params = params;
  state->dt = params.dt > 0 ? params.dt : kDefaultDt;  // implicit steps: any is stable
  state->generation = NextGeneration();
  const SectorStart sorted = SortAgents(start);
  for (int user : sorted.order) state->ids.push_back(ids[user]);
  LiveCoverage live(std::move(state));
  if (absl::Status s = live.Rebuild(sorted.bars, sorted.agents); !s.ok()) return s;
  return live;
}

absl::StatusOr<LiveCoverage> LiveCoverage::Resume(std::shared_ptr<const CoverageModel> model, const LiveParams& params,
                                                  const LiveSnapshot& resumed) {
  const size_t n = resumed.ids.size();
  if (n == 0 || resumed.bars.size() != n || resumed.agents_annulus.rows() != static_cast<Eigen::Index>(n)) {
    return absl::InvalidArgumentError(absl::StrCat("state: ", n, " agents, ", resumed.bars.size(), " bars and ",
                                                   resumed.agents_annulus.rows(), " positions do not fit together"));
  }
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(resumed.bars[i]) || (i > 0 && !(resumed.bars[i] > resumed.bars[i - 1]))) {
      return absl::InvalidArgumentError(absl::StrCat("state.bars[", i, "]: not increasing"));
    }
  }
  if (!(resumed.bars.back() - resumed.bars.front() < kTwoPi)) {
    return absl::InvalidArgumentError("state.bars: span a turn or more");
  }
  if (!std::isfinite(resumed.time) || resumed.time < 0) {
    return absl::InvalidArgumentError(absl::StrCat("state.time: must be a non-negative number, got ", resumed.time));
  }
  // Create checks the ids and the parameters; the state replaces its start.
  absl::StatusOr<LiveCoverage> live = Create(model, params, resumed.ids, resumed.agents_annulus);
  if (!live.ok()) return live.status();
  const double r_in = live->state_->model->map().inner_radius();
  Eigen::MatrixX2d agents = resumed.agents_annulus;
  for (Eigen::Index i = 0; i < agents.rows(); ++i) agents.row(i) = ClampToAnnulus(agents.row(i).transpose(), r_in);
  live->state_->ids = resumed.ids;
  live->state_->time = resumed.time;
  if (absl::Status s = live->Rebuild(resumed.bars, agents); !s.ok()) return s;
  return live;
}

absl::Status LiveCoverage::Rebuild(const std::vector<double>& bars, const Eigen::MatrixX2d& agents) {
  auto dynamics = std::make_unique<SectorDynamics>(state_->model->mass(), state_->params.sector);
  if (absl::Status s = dynamics->Reset(bars, agents); !s.ok()) return s;
  state_->dynamics = std::move(dynamics);
  state_->targets_stale = true;
  return absl::OkStatus();
}

bool LiveCoverage::world_placement() const {
  return state_->params.placement == Placement::kWorld && state_->params.sector.metric == SectorMetric::kLength;
}

bool LiveCoverage::follows_in_world() const { return world_placement() || !state_->model->map().slits().empty(); }

void LiveCoverage::set_external_targets(bool external) { state_->external = external; }
bool LiveCoverage::external_targets() const { return state_->external; }

LiveTargetRequest LiveCoverage::BuildRequest() const {
  State& st = *state_;
  const CoverageModel& model = *st.model;
  const SectorQuadrature& q = st.dynamics->quadrature();
  const int n = st.dynamics->size();
  const double r0 = model.map().inner_radius();
  LiveTargetRequest request;
  request.model = st.model;
  request.generation = st.generation;
  request.ids = st.ids;
  request.bars = st.dynamics->bars();
  request.starts.resize(n);
  request.multistart.resize(n);
  request.separation = st.params.separation;
  const bool same = SamePartition(request.bars, request.ids, request.generation);
  if (!same) {
    st.requested_bars = request.bars;
    st.requested_ids = request.ids;
    st.requested_generation = request.generation;
    st.researched.assign(n, 0);
  }
  // Bars that moved: the sectors take turns. Bars that stay: the next sector not yet searched from
  // all its starts on them (a turn whose search was dropped comes again).
  st.research = st.research % n;
  if (same) {
    for (int k = 0; k < n && st.researched[st.research]; ++k) st.research = (st.research + 1) % n;
  }
  for (int i = 0; i < n; ++i) {
    auto last = st.last_target.find(st.ids[i]);
    // Warm: one descent from the previous target while it is still in the sector; otherwise (a new
    // agent, bars that moved past it, or this request's turn to look again) every start.
    const bool warm = last != st.last_target.end() && i != st.research && InSector(model, q, i, last->second);
    std::vector<Eigen::Vector2d>& starts = request.starts[i];
    if (last != st.last_target.end()) starts.push_back(last->second);
    if (!warm) {
      Eigen::MatrixX2d c(1, 2);
      c.row(0) = ClampToAnnulus(st.dynamics->Centroid(i), r0).transpose();
      absl::StatusOr<Eigen::MatrixX2d> w = model.map().ToWorld(c);
      if (w.ok()) starts.insert(starts.begin(), w->row(0).transpose());
    }
    request.multistart[i] = warm ? 0 : 1;
  }
  st.research = (st.research + 1) % n;
  return request;
}

bool LiveCoverage::SamePartition(const std::vector<double>& bars, const std::vector<std::string>& ids,
                                 int64_t generation) const {
  const State& st = *state_;
  if (generation != st.requested_generation || ids != st.requested_ids || bars.size() != st.requested_bars.size()) {
    return false;
  }
  for (size_t i = 0; i < bars.size(); ++i) {
    if (std::abs(bars[i] - st.requested_bars[i]) > kBarsMoved) return false;
  }
  return true;
}

bool LiveCoverage::TargetsBehind() const {
  const State& st = *state_;
  if (!SamePartition(st.dynamics->bars(), st.ids, st.generation)) return true;
  // Unchanged since: once a search of every sector from all its starts on these bars came back,
  // another search finds the same targets.
  return std::find(st.researched.begin(), st.researched.end(), 0) != st.researched.end();
}

bool LiveCoverage::Adopt(const LiveTargets& found) const {
  State& st = *state_;
  if (!found.complete || found.generation != st.generation) return false;
  for (size_t i = 0; i < found.ids.size(); ++i) {
    if (Has(found.ids[i])) st.last_target[found.ids[i]] = found.points.row(static_cast<Eigen::Index>(i)).transpose();
  }
  if (found.multistart.size() == st.researched.size() && SamePartition(found.bars, found.ids, found.generation)) {
    for (size_t i = 0; i < found.multistart.size(); ++i) {
      if (found.multistart[i]) st.researched[i] = 1;
    }
  }
  return true;
}

LiveTargetRequest LiveCoverage::TargetRequest() { return BuildRequest(); }
bool LiveCoverage::AdoptTargets(const LiveTargets& found) { return Adopt(found); }

void LiveCoverage::RefreshTargets() const {
  State& st = *state_;
  if (!st.targets_stale || !world_placement()) return;
  Adopt(ComputeLiveTargets(BuildRequest()));
  const int n = static_cast<int>(st.ids.size());
  st.targets.resize(n, 2);
  for (int i = 0; i < n; ++i) st.targets.row(i) = st.last_target[st.ids[i]].transpose();
  st.targets_stale = false;
}

Eigen::Vector2d LiveCoverage::TargetOf(int i) const {
  State& st = *state_;
  if (!st.external) {
    RefreshTargets();
    return st.targets.row(i).transpose();
  }
  auto last = st.last_target.find(st.ids[i]);
  if (last != st.last_target.end()) return last->second;
  Eigen::MatrixX2d c(1, 2);
  c.row(0) = ClampToAnnulus(st.dynamics->Centroid(i), st.model->map().inner_radius()).transpose();
  absl::StatusOr<Eigen::MatrixX2d> w = st.model->map().ToWorld(c);
  if (w.ok()) return w->row(0).transpose();
  Eigen::MatrixX2d a(1, 2);  // clamped points map; the agent's own place should that ever fail
  a.row(0) = ClampToAnnulus(st.dynamics->agents().row(i).transpose(), st.model->map().inner_radius()).transpose();
  absl::StatusOr<Eigen::MatrixX2d> here = st.model->map().ToWorld(a);
  return here.ok() ? Eigen::Vector2d(here->row(0).transpose()) : Eigen::Vector2d::Zero();
}

absl::StatusOr<Eigen::Vector2d> LiveCoverage::WorldWish(const std::string& id, const Eigen::Vector2d& from,
                                                        double time) {
  if (!follows_in_world()) {
    return absl::FailedPreconditionError("the annulus placement moves the dynamics' agents");
  }
  auto it = std::find(state_->ids.begin(), state_->ids.end(), id);
  if (it == state_->ids.end()) return absl::NotFoundError(absl::StrCat("agent ", id, " is not active"));
  const int i = static_cast<int>(it - state_->ids.begin());
  Eigen::Vector2d target;
  if (world_placement()) {
    target = TargetOf(i);
  } else {
    // The dynamics' agent moves in Xi, where a further obstacle is a slit: its image is reached by
    // the site's shortest path, round the obstacle where the agent stepped across its slit.
    // An agent on a slit has a preimage on each side of the obstacle: the fleet's own side's.
    absl::StatusOr<Eigen::Vector2d> image =
        state_->model->map().ToWorldNear(state_->dynamics->agents().row(i).transpose(), from);
    if (!image.ok()) return from;
    target = *image;
  }
  const PolygonPaths& paths = state_->model->paths();
  if (!world_placement()) {
    // Round an obstacle: to the image that sent it there, until it arrives.
    auto walk = state_->walking_to.find(id);
    if (walk != state_->walking_to.end()) {
      if ((walk->second - from).norm() <= 1e-9 * state_->model->diagonal()) {
        state_->walking_to.erase(walk);
      } else {
        target = walk->second;
      }
    } else if (!paths.Visible(from, target)) {
      state_->walking_to[id] = target;
    }
  }
  // A setpoint on the fence (rounding) comes back in first, to its nearest point of the site.
  const Eigen::Vector2d start = paths.Contains(from) ? from : paths.Project(from);
  if (start != from) return start;
  std::vector<Eigen::Vector2d> path = paths.FieldFrom(start).PathTo(target);
  // A setpoint standing on a corner of its path (the last step ended there) goes on past it.
  const double at = 1e-9 * state_->model->diagonal();
  while (path.size() > 1 && (path.front() - start).norm() <= at) path.erase(path.begin());
  if (path.empty() || !(time > 0)) return start;  // unreachable: stay
  if (!world_placement()) return path.front();    // the dynamics pace it; the tracker caps the speed
  double length = (path.front() - start).norm();
  for (size_t k = 1; k < path.size(); ++k) length += (path[k] - path[k - 1]).norm();
  const double travel = length * -std::expm1(-kToCentroidRate * state_->params.sector.k_p * time);
  const Eigen::Vector2d leg = path.front() - start;
  if (travel >= leg.norm()) return path.front();
  return Eigen::Vector2d(start + travel / leg.norm() * leg);
}

absl::Status LiveCoverage::SetModel(std::shared_ptr<const CoverageModel> model) {
  const std::vector<double> bars = state_->dynamics->bars();
  const Eigen::MatrixX2d agents = state_->dynamics->agents();
  std::shared_ptr<const CoverageModel> previous = std::exchange(state_->model, std::move(model));
  if (absl::Status s = Rebuild(bars, agents); !s.ok()) {
    state_->model = std::move(previous);
    return s;
  }
  state_->generation = NextGeneration();  // a search of the old density is not adopted
  state_->walking_to.clear();             // images of the old sectors
  return absl::OkStatus();
}

absl::Status LiveCoverage::SetGains(double k_psi, double k_p) {
  if (absl::Status s = CheckGain("gains.k_psi", k_psi); !s.ok()) return s;
  if (absl::Status s = CheckGain("gains.k_p", k_p); !s.ok()) return s;
  SectorParams sector = state_->params.sector;
  sector.k_psi = k_psi;
  sector.k_p = k_p;
  state_->params.sector = sector;
  return Rebuild(state_->dynamics->bars(), state_->dynamics->agents());
}

absl::Status LiveCoverage::SetParams(const LiveParams& params) {
  if (absl::Status s = CheckGain("k_psi", params.sector.k_psi); !s.ok()) return s;
  if (absl::Status s = CheckGain("k_p", params.sector.k_p); !s.ok()) return s;
  if (!std::isfinite(params.dt) || params.dt < 0) {
    return absl::InvalidArgumentError(absl::StrCat("dt: must be 0 (automatic) or a positive number, got ", params.dt));
  }
  const LiveParams previous = std::exchange(state_->params, params);
  const double previous_dt = std::exchange(state_->dt, params.dt > 0 ? params.dt : kDefaultDt);
  if (absl::Status s = Rebuild(state_->dynamics->bars(), state_->dynamics->agents()); !s.ok()) {
    state_->params = previous;
    state_->dt = previous_dt;
    return s;
  }
  state_->generation = NextGeneration();  // the separation or the metric may have changed
  return absl::OkStatus();
}

absl::Status LiveCoverage::Join(const std::string& id, const Eigen::Vector2d& p) {
  if (Has(id)) return absl::AlreadyExistsError(absl::StrCat("agent ", id, " is already active"));
  std::vector<double> bars = state_->dynamics->bars();
  Eigen::MatrixX2d agents = state_->dynamics->agents();
  const int n = static_cast<int>(bars.size());
  // The sector the new agent stands in: the last bar at or before its angle, counter-clockwise
  // from bar 0; the new bar goes at the agent's angle, right after that one.
  double angle = bars[0] + WrapAngle(std::atan2(p.y(), p.x()) - bars[0]);
  int j = static_cast<int>(std::upper_bound(bars.begin(), bars.end(), angle) - bars.begin()) - 1;
  j = std::max(j, 0);
  const double next = j + 1 < n ? bars[j + 1] : bars[0] + kTwoPi;
  angle = std::clamp(angle, bars[j] + 1e-9, next - 1e-9);
  bars.insert(bars.begin() + j + 1, angle);
  Eigen::MatrixX2d grown(n + 1, 2);
  grown.topRows(j + 1) = agents.topRows(j + 1);
  grown.row(j + 1) = ClampToAnnulus(p, state_->model->map().inner_radius()).transpose();
  grown.bottomRows(n - j - 1) = agents.bottomRows(n - j - 1);
  if (absl::Status s = Rebuild(bars, grown); !s.ok()) return s;
  state_->ids.insert(state_->ids.begin() + j + 1, id);
  return absl::OkStatus();
}

absl::Status LiveCoverage::Remove(const std::string& id) {
  auto it = std::find(state_->ids.begin(), state_->ids.end(), id);
  if (it == state_->ids.end()) return absl::NotFoundError(absl::StrCat("agent ", id, " is not active"));
  if (state_->ids.size() == 1) {
    return absl::FailedPreconditionError(absl::StrCat("agent ", id, " is the last one; stop the session instead"));
  }
  const int i = static_cast<int>(it - state_->ids.begin());
  std::vector<double> bars = state_->dynamics->bars();
  const Eigen::MatrixX2d& agents = state_->dynamics->agents();
  const int n = static_cast<int>(bars.size());
  bars.erase(bars.begin() + i);
  Eigen::MatrixX2d shrunk(n - 1, 2);
  shrunk.topRows(i) = agents.topRows(i);
  shrunk.bottomRows(n - 1 - i) = agents.bottomRows(n - 1 - i);
  if (absl::Status s = Rebuild(bars, shrunk); !s.ok()) return s;
  state_->ids.erase(it);
  state_->walking_to.erase(id);
  return absl::OkStatus();
}

absl::Status LiveCoverage::Report(const std::string& id, const Eigen::Vector2d& p) {
  auto it = std::find(state_->ids.begin(), state_->ids.end(), id);
  if (it == state_->ids.end()) return absl::NotFoundError(absl::StrCat("agent ", id, " is not active"));
  state_->dynamics->MoveAgent(static_cast<int>(it - state_->ids.begin()), p);
  return absl::OkStatus();
}

void LiveCoverage::Advance(double time) {
  if (!(time > 0)) return;
  const int steps = static_cast<int>(std::ceil(time / state_->dt - 1e-9));
  const double h = time / steps;
  for (int s = 0; s < steps; ++s) state_->dynamics->Step(h);
  state_->time += time;
  state_->targets_stale = true;
}

bool LiveCoverage::Has(const std::string& id) const {
  return std::find(state_->ids.begin(), state_->ids.end(), id) != state_->ids.end();
}
int LiveCoverage::size() const { return static_cast<int>(state_->ids.size()); }
double LiveCoverage::dt() const { return state_->dt; }
const CoverageModel& LiveCoverage::model() const { return *state_->model; }

LiveSnapshot LiveCoverage::Snapshot(bool with_targets) const {
  const SectorDynamics& d = *state_->dynamics;
  const AnnulusMap& map = state_->model->map();
  const double r0 = map.inner_radius();
  LiveSnapshot s;
  s.time = state_->time;
  s.total_mass = state_->model->mass().total();
  s.ids = state_->ids;
  s.bars = d.bars();
  s.agents_annulus = d.agents();
  const int n = d.size();
  const int targets = with_targets ? n : 0;
  // World placement: the targets are the world minimisers; else the annulus centroids, mapped.
  const bool world_targets = targets > 0 && world_placement();
  const int mapped = world_targets ? 0 : targets;
  Eigen::MatrixX2d both(n + mapped, 2);
  both.topRows(n) = s.agents_annulus;
  // A Euclidean centroid may fall in the hole; the setpoint is its nearest point of the annulus.
  for (int i = 0; i < mapped; ++i) both.row(n + i) = ClampToAnnulus(d.Centroid(i), r0).transpose();
  absl::StatusOr<Eigen::MatrixX2d> world = map.ToWorld(both);
  // Clamped points are always in the annulus; zeros keep the shapes should that ever fail.
  const Eigen::MatrixX2d w = world.ok() ? *world : Eigen::MatrixX2d::Zero(n + mapped, 2);
  s.agents_world = w.topRows(n);
  s.centroids_world = w.bottomRows(mapped);
  if (world_targets) {
    s.centroids_world.resize(n, 2);
    for (int i = 0; i < n; ++i) s.centroids_world.row(i) = TargetOf(i).transpose();
  }
  if (!with_targets) return s;
  s.workloads = d.Workloads();
  s.imbalance = (s.workloads.maxCoeff() - s.workloads.minCoeff()) / s.workloads.mean();
  s.cost = d.Cost();
  return s;
}

}  // namespace covplan
