// Live coverage sessions: a session runs LiveCoverage on its own threads and publishes a frame
// (bars, centroids, per-agent setpoints, workloads, imbalance, cost) to every subscribed stream at
// its fixed rate. Two threads per session keep the rate whatever a planning step costs: the
// planner steps the dynamics and leaves its newest frame, the publisher stamps and hands the
// newest one out every period (holding the last value when the planner is late). Each stream has
// a latest-value mailbox (FrameSink): a slow stream skips stale frames, nothing queues up.
// Fleets report measured positions (Report); an agent that has reported and then falls silent
// for lost_after_s is taken out of the partition (its sector re-partitioned among the others)
// and put back when it reports again.
//
//   SessionManager sessions(backend, store, metrics, config);
//   absl::StatusOr<v1::Session> s = sessions.Create(ctx, request);
//   sessions.Find(s->id()).value()->Subscribe(sink);
#ifndef COVPLAN_SERVER_SESSION_H_
#define COVPLAN_SERVER_SESSION_H_

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "covplan/coverage/live_coverage.h"
#include "covplan/server/backend.h"
#include "covplan/server/metrics.h"
#include "covplan/server/request_context.h"
#include "covplan/server/store.h"
#include "covplan/v1/covplan.pb.h"

namespace covplan {

// A stream's end of a session: where the publisher leaves frames. Both calls come from session
// threads and must not block.
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  // The newest frame; replaces one not yet taken (a skipped frame).
  virtual void Offer(std::shared_ptr<const v1::Frame> frame) = 0;
  // No more frames: the session stopped (OK) or the server is draining (UNAVAILABLE).
  virtual void Close(const absl::Status& status) = 0;
};

class Session {
 public:
  struct Deps {
    Backend* backend;
    Store* store;
    Metrics* metrics;
  };
  // Validates `spec`, loads the map and the density, and starts the threads.
  static absl::StatusOr<std::shared_ptr<Session>> Start(const Deps& deps, const RequestContext& ctx,
                                                        const std::string& id, const v1::CreateSessionRequest& spec,
                                                        int64_t created_unix_ms, int64_t revision);
  ~Session();

  // Stops the threads and closes every sink with `reason` (after a last frame marked stopped
  // when the reason is OK). Idempotent.
  void Stop(const absl::Status& reason);

  // Adds a sink and offers it the newest frame at once (a reconnecting watcher starts from the
  // full state).
  void Subscribe(std::shared_ptr<FrameSink> sink);
  void Unsubscribe(const FrameSink* sink);
  // Measured world positions; InvalidArgument naming reports[i] for unknown agents or bad numbers.
  absl::Status Report(const v1::DriveRequest& request);
  absl::StatusOr<v1::Session> Update(const v1::UpdateSessionRequest& request);

  v1::Session Describe() const;
  const std::string& id() const { return id_; }

 private:
  struct Agent {
    std::string id;
    bool active = true;
    bool driven = false;  // has reported at least once
    std::chrono::steady_clock::time_point last_report{};
    Eigen::Vector2d reported = Eigen::Vector2d::Zero();  // world
  };
  struct Plan;  // LiveCoverage and the model it runs on
  struct BarCache {
    double angle = 0;
    std::vector<v1::Point> polyline;
  };

  Session(const Deps& deps, std::string id, v1::CreateSessionRequest spec, int64_t created_unix_ms, int64_t revision);
  void PlannerLoop();
  void PublisherLoop();
  std::shared_ptr<v1::Frame> PlanStep();  // state_mu_ held
  void CheckLost();                       // state_mu_ held
  void LimitSpeed(const LiveSnapshot& start);  // state_mu_ held
  void ApplyReports();                    // state_mu_ held
  void Persist();                         // state_mu_ held
  v1::Session DescribeLocked() const;     // state_mu_ held
  void Publish(const std::shared_ptr<v1::Frame>& frame);

  const Deps deps_;
  const std::string id_;
  const int64_t created_unix_ms_;
  double period_s_ = 0.1;
  double time_scale_ = 1;
  double lost_after_s_ = 2;

  mutable std::mutex state_mu_;  // spec_, agents_, plan_, revision_, bar_cache_
  v1::CreateSessionRequest spec_;
  int64_t revision_ = 0;
  std::vector<Agent> agents_;
  std::unique_ptr<Plan> plan_;
  std::map<std::string, BarCache> bar_cache_;

  std::mutex frame_mu_;  // latest_, planned_, sinks_, sinks_closed_, closed_with_, tick_
  std::shared_ptr<const v1::Frame> latest_;  // stamped, what a new subscriber gets first
  std::shared_ptr<v1::Frame> planned_;       // the planner's newest, not yet stamped
  std::vector<std::shared_ptr<FrameSink>> sinks_;
  bool sinks_closed_ = false;  // Stop has closed the sinks: later subscribers are closed at once
  absl::Status closed_with_;
  int64_t tick_ = 0;

  std::mutex reports_mu_;  // pending_, known_ids_: what Report (on a stream's thread) touches
  struct Pending {
    Eigen::Vector2d world;
    std::chrono::steady_clock::time_point at;
  };
  std::map<std::string, Pending> pending_;
  std::set<std::string> known_ids_;

  std::mutex run_mu_;
  std::condition_variable run_cv_;
  bool stopping_ = false;
  bool stopped_ = false;
  std::thread planner_, publisher_;
};

class SessionManager {
 public:
  SessionManager(Backend& backend, Store& store, Metrics& metrics, const ServerConfig& config);
  ~SessionManager();

  absl::StatusOr<v1::Session> Create(const RequestContext& ctx, const v1::CreateSessionRequest& request);
  absl::StatusOr<std::shared_ptr<Session>> Find(const std::string& id) const;
  absl::StatusOr<v1::ListSessionsResponse> List(const v1::ListRequest& request) const;
  absl::StatusOr<v1::Session> Update(const RequestContext& ctx, const v1::UpdateSessionRequest& request);
  // Stops the session and deletes its definition.
  absl::Status Delete(const std::string& id);
  // Starts every stored session again (after a restart); returns how many started.
  int RestoreAll();
  // Stops every session, closing their streams with `reason`; definitions stay stored.
  void Shutdown(const absl::Status& reason);

  // Stream admission: false when --max-streams are open.
  bool TryOpenStream();
  void CloseStream();
  int active() const;

 private:
  std::string NewId();
  Backend& backend_;
  Store& store_;
  Metrics& metrics_;
  const ServerConfig& config_;
  mutable std::mutex mu_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;
  int starting_ = 0;  // Creates past the cap check, not yet in sessions_
  std::mt19937_64 ids_;
  std::atomic<int> streams_{0};
  bool shut_down_ = false;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_SESSION_H_
