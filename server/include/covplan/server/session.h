// A live coverage session: LiveCoverage stepped on the session's own thread, its agents'
// setpoints made followable by a SetpointTracker, and a frame (bars, centroids, setpoints,
// workloads, imbalance, cost) published to every subscribed stream once per period. The loop
// publishes the frame planned in the previous period on the period's tick, then plans the next,
// so every frame is exactly one step after the one before it (a late step delays a frame, it
// never repeats or skips one).
// Fleets report measured positions (Report), checked one by one (ReportInbox). Once a session
// is driven (its first accepted report), every agent must report: one silent for lost_after_s
// (counted from its last report, or from when the session became driven or the agent joined,
// whichever is later) is lost and its sector re-partitioned among the others; the last active
// one too, which leaves a frame without a partition until an agent reports again. A lost agent
// that reports rejoins where it is. One Drive stream drives a session at a time.
//
//   absl::StatusOr<std::shared_ptr<Session>> s = Session::Start(deps, ctx, id, spec, created, 1);
//   (*s)->Subscribe(sink);
#ifndef COVPLAN_SERVER_SESSION_H_
#define COVPLAN_SERVER_SESSION_H_

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "covplan/coverage/live_coverage.h"
#include "covplan/coverage/setpoint_tracker.h"
#include "covplan/crs/site_frame.h"
#include "covplan/server/backend.h"
#include "covplan/server/frame_sink.h"
#include "covplan/server/latest_value_mailbox.h"
#include "covplan/server/live_session.h"
#include "covplan/server/metrics.h"
#include "covplan/server/report_inbox.h"
#include "covplan/server/request_context.h"
#include "covplan/server/session_frame.h"
#include "covplan/server/store.h"
#include "covplan/server/target_worker.h"
#include "covplan/sync/mutex.h"
#include "covplan/v1/covplan.pb.h"

namespace covplan {

class Session final : public LiveSession {
 public:
  struct Deps {
    Backend* backend;
    Store* store;
    Metrics* metrics;
    // On a shared store, the server holding the session's lease: its records are stored only
    // while it holds it (Store::PutLeased), so a server that lost the session (deleted, or taken
    // over) cannot write it back. Empty on the embedded store.
    std::string lease_owner;
  };
  // Validates `spec`, loads the map and the density, and starts the loop: from the agents' start
  // positions, or from `resume` (a saved state) when given. A saved state that no longer fits the
  // definition is logged and the session starts afresh. `stored`: the record exists already (a
  // restore), so the start writes none (a DELETE meanwhile must not be undone).
  static absl::StatusOr<std::shared_ptr<Session>> Start(const Deps& deps, const RequestContext& ctx,
                                                        const std::string& id, const v1::CreateSessionRequest& spec,
                                                        int64_t created_unix_ms, int64_t revision,
                                                        const v1::SessionState* resume = nullptr, bool stored = false);
  ~Session() override;

  // Stops the loop and closes every sink with `reason` (after a last frame marked stopped when
  // the reason is OK). With save_final, stores the state once the loop has stopped (a drain's
  // last save, marked final: a restart resumes right after the last frame). Idempotent.
  void Stop(const absl::Status& reason, bool save_final = false);
  // Saves the state now.
  void SaveNow();
  // A drain on a shared store: saves the state now and stores nothing more, while the session
  // runs on until another server has taken it over (an update meanwhile is refused UNAVAILABLE,
  // not acknowledged and lost).
  void HandOver();

  // Adds a sink and offers it the newest frame at once (a reconnecting watcher starts from the
  // full state).
  void Subscribe(std::shared_ptr<FrameSink> sink) override;
  void Unsubscribe(const FrameSink* sink) override;
  // Makes `sink` the stream that drives the session; the one before it is closed with ABORTED.
  void TakeDriving(const std::shared_ptr<FrameSink>& sink) override;
  // Whether `sink` still drives the session (false once a newer stream took over; true of null
  // while no stream drives it).
  bool Drives(const FrameSink* sink) const override;

  // Measured world positions: one result per report (an unknown agent, a bad number or a
  // position beyond the tolerance is rejected for that report only). `message` numbers the
  // request on its stream.
  std::vector<v1::ReportResult> Report(const v1::DriveRequest& request, int64_t message);
  void Report(const v1::DriveRequest& request, int64_t message, ReportDone done) override {
    done(Report(request, message));
  }
  // The same for a unary call (REST, gRPC Report): in the region's input CRS when the request
  // says input_coordinates, positions of the results too.
  absl::StatusOr<v1::ReportResponse> ReportOnce(v1::DriveRequest request) override;
  absl::StatusOr<v1::Session> Update(const v1::UpdateSessionRequest& request) override;

  // Why the session stopped itself (its loop failed: INTERNAL with the cause), or OK while it
  // runs. Its streams ended with it, later ones and every update or report are refused
  // (FAILED_PRECONDITION naming it), and its record keeps it (state.failure) so that neither a
  // restart nor another server resumes it.
  absl::Status failure() const ABSL_LOCKS_EXCLUDED(state_mu_);
  bool failed() const { return failed_.load(); }

  v1::Session Describe() const;
  absl::StatusOr<v1::Session> Get() const override { return Describe(); }
  const std::string& id() const override { return id_; }
  // The region's input CRS and local frame, for streams that want input coordinates.
  std::shared_ptr<const SiteFrame> site_frame() const override { return site_frame_; }

 private:
  using Clock = std::chrono::steady_clock;
  struct Agent {
    AgentView view;              // what frames show
    Clock::time_point joined{};  // creation, join or rejoin
    Clock::time_point last_report{};
    // Resumed in a driven session: the setpoint is put where the robot's first report puts it.
    bool reanchor = false;
  };
  struct Plan;     // the map, the model, the dynamics and the setpoints
  struct Undo;     // what an update changes, put back when its record is not stored
  struct Pending;  // what an update changes outside the state lock's members, done once stored

  Session(const Deps& deps, std::string id, v1::CreateSessionRequest spec, int64_t created_unix_ms, int64_t revision);
  void Loop();
  // The loop's end when a step failed (on the loop's thread): `why` recorded, stored with the
  // state, every stream closed with it.
  void Fail(const absl::Status& why) ABSL_LOCKS_EXCLUDED(state_mu_, frame_mu_);
  // Closes every sink with `reason` (after a last frame marked stopped when OK); later subscribers
  // are closed at once with it.
  void CloseSinks(const absl::Status& reason) ABSL_LOCKS_EXCLUDED(frame_mu_);
  // FAILED_PRECONDITION naming the failure, or OK.
  absl::Status RefuseIfFailed() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);
  std::shared_ptr<v1::Frame> PlanStep() ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);
  void ApplyReports() ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);
  void CheckLost() ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);
  void Lose(Agent& agent) ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);
  // Puts a lost or new agent into the partition at `annulus`; the caller bumps the revision.
  // world: where it is (metres, `annulus` its image), or null for the depot.
  absl::Status Rejoin(Agent& agent, const Eigen::Vector2d& annulus, const Eigen::Vector2d* world)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);
  // The stored record: the definition with the state. Saving happens outside the lock.
  struct Record {
    int64_t seq = 0;  // in the order built: a record older than the last saved is dropped
    int64_t tick = 0;
    std::string json;
  };
  // final: made after the loop stopped (SessionState.final).
  Record RecordLocked(bool final = false) ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);
  // The tick of the record last stored; read without save_mu_, which a save holds through the
  // store's write (GetSession must not wait out a busy store).
  int64_t SavedTick() const { return saved_tick_.load(); }
  // The store's write (OK and nothing once the session stopped, or for an older record).
  absl::Status Save(const Record& record) ABSL_LOCKS_EXCLUDED(save_mu_);
  // Acknowledged means stored: an update saves under the state lock.
  absl::Status Persist() ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_) { return Save(RecordLocked()); }
  v1::Session DescribeLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);
  v1::SessionState StateLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);
  // One update's change, checked: on an error nothing changed. A density update's model is built
  // before (`density_model`; null for the other updates).
  absl::Status ApplyLocked(const v1::UpdateSessionRequest& request, std::shared_ptr<const CoverageModel> density_model,
                           Pending& once_stored) ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);
  absl::Status RollBackLocked(Undo&& undo) ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);
  absl::Status ResumeFrom(const v1::SessionState& state, const LiveParams& params)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);
  double Seconds(Clock::time_point t) const { return std::chrono::duration<double>(t - epoch_).count(); }
  Agent* Find(const std::string& agent_id) ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);
  // Agent `agent_id`'s own acceleration and turn-rate limits (its spec's) on its setpoint.
  void ApplyOwnKinematics(const std::string& agent_id) ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);
  // True when there is an active agent and every one is paused: the dynamics stand still.
  bool EveryActiveAgentPaused() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);
  // 0: the session's.
  double OwnSpeed(const std::string& agent_id) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(state_mu_);

  const Deps deps_;
  const std::string id_;
  RequestContext TenantContext() const {
    RequestContext ctx("session-" + id_);
    ctx.tenant = tenant_;
    return ctx;
  }
  std::string tenant_;  // the creator's (RequestContext::tenant); its records live in that namespace
  const int64_t created_unix_ms_;
  const Clock::time_point epoch_ = Clock::now();

  // Lock order: state_mu_ (an update stores its record, Start publishes the first frame while
  // holding it), then save_mu_ or frame_mu_; run_mu_ is never held with another.
  mutable Mutex state_mu_ ABSL_ACQUIRED_BEFORE(save_mu_, frame_mu_);
  v1::CreateSessionRequest spec_ ABSL_GUARDED_BY(state_mu_);
  int64_t revision_ ABSL_GUARDED_BY(state_mu_) = 0;
  std::vector<Agent> agents_ ABSL_GUARDED_BY(state_mu_);
  std::unique_ptr<Plan> plan_ ABSL_GUARDED_BY(state_mu_);
  std::unique_ptr<FrameAssembler> frames_ ABSL_GUARDED_BY(state_mu_);
  std::optional<Clock::time_point> driven_since_ ABSL_GUARDED_BY(state_mu_);  // the first accepted report
  // When every agent is lost the dynamics keep the last one (they need one agent); it is marked
  // lost in frames and rejoins, or hands over to the first agent that reports.
  std::string dormant_ ABSL_GUARDED_BY(state_mu_);

  std::unique_ptr<ReportInbox> inbox_;           // thread-safe; set before the loop starts
  std::shared_ptr<const SiteFrame> site_frame_;  // immutable; set before the loop starts

  int64_t records_built_ ABSL_GUARDED_BY(state_mu_) = 0;
  absl::Status failure_ ABSL_GUARDED_BY(state_mu_);  // see failure()
  std::atomic<bool> failed_{false};                  // failure_ is set (read without the lock)
  int64_t tick_ ABSL_GUARDED_BY(state_mu_) = 0;      // the step of the newest planned frame
  // A resumed session: the stored tick it resumed from and its first tick since (0: not resumed).
  int64_t resumed_from_tick_ ABSL_GUARDED_BY(state_mu_) = 0;
  int64_t resumed_at_tick_ ABSL_GUARDED_BY(state_mu_) = 0;
  double period_s_ ABSL_GUARDED_BY(state_mu_) = 0.1;  // 1 / rate_hz

  Mutex save_mu_;                                       // serialises saves, so an older record never lands last
  bool save_closed_ ABSL_GUARDED_BY(save_mu_) = false;  // Stop has run: the record may be deleted, write nothing more
  bool handed_over_ ABSL_GUARDED_BY(save_mu_) = false;  // HandOver has run: another server stores it
  int64_t saved_seq_ ABSL_GUARDED_BY(save_mu_) = 0;
  std::atomic<int64_t> saved_tick_{0};  // the tick of the record last stored (written under save_mu_)

  mutable Mutex frame_mu_;
  std::shared_ptr<const v1::Frame> latest_ ABSL_GUARDED_BY(frame_mu_);  // stamped, what a new subscriber gets first
  std::shared_ptr<v1::Frame> planned_ ABSL_GUARDED_BY(frame_mu_);       // the next frame, planned, not yet stamped
  std::vector<std::shared_ptr<FrameSink>> sinks_ ABSL_GUARDED_BY(frame_mu_);
  // Stop has closed the sinks: later subscribers are closed at once.
  bool sinks_closed_ ABSL_GUARDED_BY(frame_mu_) = false;
  absl::Status closed_with_ ABSL_GUARDED_BY(frame_mu_);
  std::weak_ptr<FrameSink> driver_ ABSL_GUARDED_BY(frame_mu_);

  Mutex run_mu_;
  bool stopping_ ABSL_GUARDED_BY(run_mu_) = false;
  bool stopped_ ABSL_GUARDED_BY(run_mu_) = false;
  std::thread loop_;
  // The loop's periodic records, saved by a thread of their own: a store that is slow or held by
  // another writer delays the saves (the newest waiting record replaces an older one), never a frame.
  LatestValueMailbox<Record> saves_;
  std::thread saver_;
  // The world targets' searches (world placement), off the loop; stopped after the loop.
  TargetWorker targets_;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_SESSION_H_
