// The sectorial dynamics of a live coverage session: agents with ids that join, leave, get lost
// and rejoin, report where they really are, and a density or gains that change while the
// dynamics run. It owns no thread and no network: a server steps it and publishes snapshots.
// Agents are kept in sector order (agent i in charge of the sector after bar i); a removed agent's
// bar goes with it, so its sector falls to its clockwise neighbour and the bar dynamics
// re-balance the rest; a joining agent splits the sector it stands in at its own angle. The bars
// follow the normalised law (BarLaw::kNormalized) unless the parameters say otherwise, so a
// fleet of any size re-balances in the same time.
// Where agents are sent (LiveParams::placement): with the length metric and world placement each
// sector's target is the minimiser in the site of its world cost (MinimiseSectorWorldCost), kept
// up to date as the bars move by a descent warm-started from the previous target, with one sector
// a step searched again from all its starts (so a target that should jump, to a peak or into a
// narrow part the map cut off, does within N steps), and targets kept `separation` apart. An
// agent's wish (WorldWish) is then the to-centroid law's step along its shortest path in the
// site, up to the path's next corner: a point in sight, so setpoints enter driveways and bays the
// annulus cannot place. The annulus placement (the paper's) moves the dynamics' agents instead.
// A server computes the targets on a thread of its own (set_external_targets, TargetRequest,
// ComputeLiveTargets in live_targets.h, AdoptTargets), so that no frame waits for a search.
//
//   absl::StatusOr<LiveCoverage> live = LiveCoverage::Create(model, params, {"a", "b"}, start);
//   live->Advance(0.1);
//   LiveSnapshot now = live->Snapshot();
#ifndef COVPLAN_COVERAGE_LIVE_COVERAGE_H_
#define COVPLAN_COVERAGE_LIVE_COVERAGE_H_

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "covplan/coverage/coverage_model.h"
#include "covplan/coverage/live_targets.h"
#include "covplan/coverage/planner.h"
#include "covplan/coverage/sector_dynamics.h"

namespace covplan {

struct LiveParams {
  SectorParams sector;  // gains, metric (length or Euclidean with a barrier), bar law
  double dt = 0;        // step of the dynamics, time units; 0 picks kDefaultDt
  // World (the sector's minimiser in the site) or the paper's annulus centroid; the Euclidean
  // metric always uses the annulus.
  Placement placement = Placement::kWorld;
  double separation = 0;  // metres: no two world targets closer (2 x robot radius + separation)
};

// The state at one instant, in sector order; world coordinates in metres.
struct LiveSnapshot {
  double time = 0;                  // dynamics time units since Create
  std::vector<std::string> ids;     // N active agents, sector order
  std::vector<double> bars;         // N annulus angles, bar i starts ids[i]'s sector
  Eigen::MatrixX2d agents_annulus;  // N x 2
  Eigen::MatrixX2d agents_world;    // N x 2
  // N x 2, each sector's target: its world minimiser (world placement) or its centroid under the
  // metric in the annulus, mapped back (0 x 2 without targets)
  Eigen::MatrixX2d centroids_world;
  Eigen::VectorXd workloads;  // N, real units
  double imbalance = 0;       // (max - min) / mean
  double cost = 0;            // J / total mass in the annulus
  double total_mass = 0;
};

class LiveCoverage {
 public:
  // model   the region's map and density (shared; replaced by SetModel)
  // ids     N >= 1 distinct agent ids
  // start   N x 2 annulus positions (see DepotPositions), in the order of `ids`
  static absl::StatusOr<LiveCoverage> Create(std::shared_ptr<const CoverageModel> model, const LiveParams& params,
                                             const std::vector<std::string>& ids, const Eigen::MatrixX2d& start);
  // The dynamics as a snapshot left them (a session resumed after a restart): `resumed`'s ids,
  // bars (sector order, increasing, spanning less than a turn) and agents_annulus, and its time.
  // InvalidArgument when they do not fit together.
  static absl::StatusOr<LiveCoverage> Resume(std::shared_ptr<const CoverageModel> model, const LiveParams& params,
                                             const LiveSnapshot& resumed);
  LiveCoverage(LiveCoverage&&) noexcept;
  LiveCoverage& operator=(LiveCoverage&&) noexcept;
  ~LiveCoverage();

  // A new density (same map): bars and agents stay where they are; the workloads change.
  absl::Status SetModel(std::shared_ptr<const CoverageModel> model);
  // InvalidArgument naming the gain when it is not a positive number.
  absl::Status SetGains(double k_psi, double k_p);
  // New parameters (gains, barrier rate, dt; the metric and the bar law as given): the bars and
  // agents stay where they are. InvalidArgument naming the field; nothing changes then.
  absl::Status SetParams(const LiveParams& params);
  // Adds agent `id` at annulus position `p`; AlreadyExists when it is active.
  absl::Status Join(const std::string& id, const Eigen::Vector2d& p);
  // Takes agent `id` out; NotFound when it is not active, FailedPrecondition for the last agent.
  absl::Status Remove(const std::string& id);
  // Moves agent `id` to its measured annulus position (clamped into the annulus).
  absl::Status Report(const std::string& id, const Eigen::Vector2d& p);
  // Runs the dynamics for `time` time units in steps of dt (the last one shorter).
  void Advance(double time);

  // World placement: where agent `id`, now at world point `from` (metres), should be after `time`
  // time units: the to-centroid law's step (the fraction 1 - exp(-kToCentroidRate k_p time) of its
  // shortest path's length) along the path to its target, at most up to the path's next corner,
  // so the segment from `from` lies in the site. On a site with several obstacles with the
  // annulus placement or the barrier metric: the next corner (or the end) of the shortest path to
  // the image of the dynamics' agent, which may have stepped across a slit (follows_in_world).
  // An agent sent round an obstacle keeps that image as its target until it arrives there (a step
  // of the dynamics along a slit lands on either side of it by a hair; re-deciding each period
  // would send it back and forth).
  // NotFound for an unknown id; FailedPrecondition where !follows_in_world() (follow the
  // dynamics' agents_annulus then).
  absl::StatusOr<Eigen::Vector2d> WorldWish(const std::string& id, const Eigen::Vector2d& from, double time);
  // Whether targets are world minimisers (world placement and the length metric).
  bool world_placement() const;
  // Whether setpoints go by WorldWish through the site: the world placement, or any session on a
  // site with several obstacles (where a step of the dynamics in Xi can cross a slit).
  bool follows_in_world() const;

  // Where the world targets are computed. Unset (the default): WorldWish and Snapshot search
  // them here whenever the bars moved. Set: by the owner, elsewhere (TargetRequest, then
  // ComputeLiveTargets on any thread, then AdoptTargets); WorldWish and Snapshot use the targets
  // last adopted and never search, and an agent without one yet (just joined, or the dynamics
  // just resumed) heads for its sector's annulus centroid in the site meanwhile.
  void set_external_targets(bool external);
  bool external_targets() const;
  // What a search of the current bars needs (cheap: a copy, and each sector's warm start checked).
  // Each request searches one further sector from all its starts: in turn while the bars move;
  // on bars that stay, the next sector no adopted search has searched so on them.
  LiveTargetRequest TargetRequest();
  // Whether a new search could change the targets: the bars moved (by more than 1e-9 rad), an
  // agent joined or left, or the density or parameters changed since the last request, or not
  // every sector has been searched from all its starts on these bars by a search adopted since
  // (a request the owner dropped counts for nothing). A settled session stops searching.
  bool TargetsBehind() const;
  // Keeps `found`'s targets of the agents still active. Returns false, and keeps nothing, for an
  // incomplete search or one of another generation (the density or the parameters changed since
  // its request).
  bool AdoptTargets(const LiveTargets& found);

  bool Has(const std::string& id) const;
  int size() const;
  double dt() const;
  const CoverageModel& model() const;
  // with_targets false skips the centroids, workloads, imbalance and cost (the expensive part):
  // ids, bars and positions only.
  LiveSnapshot Snapshot(bool with_targets = true) const;

 private:
  struct State;
  explicit LiveCoverage(std::unique_ptr<State> state);
  absl::Status Rebuild(const std::vector<double>& bars, const Eigen::MatrixX2d& agents);
  // Brings the world targets up to the bars (world placement, targets searched here; a cache,
  // hence const).
  void RefreshTargets() const;
  LiveTargetRequest BuildRequest() const;  // advances the sector searched from all starts
  bool Adopt(const LiveTargets& found) const;
  // Whether bars, ids and generation are those of the last request (bars to kBarsMoved).
  bool SamePartition(const std::vector<double>& bars, const std::vector<std::string>& ids, int64_t generation) const;
  // Sector i's world target: searched, adopted, or (external, none yet) the annulus centroid's image.
  Eigen::Vector2d TargetOf(int i) const;
  std::unique_ptr<State> state_;
};

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_LIVE_COVERAGE_H_
