// The server's live sessions by id: creation under the session cap, lookup, paging, updates,
// deletion (stopping the session and its stored definition), restore after a restart, shutdown,
// and the admission of streams under the stream cap. On a store several servers share, each
// session runs on the one server that holds its lease (Store::ClaimLease): this one renews its
// leases every kLeaseRenew, stops a session whose lease it lost, and takes over (looking every
// kTakeOverPoll) the sessions of a server that died (its leases ran out, kLeaseTtlMs) or drained
// (it gave them up). With a Redis bus (SessionRelay), any server serves any session: Find gives
// a session run elsewhere as a RelayedSession.
//
//   SessionManager sessions(backend, store, metrics, config);
//   absl::StatusOr<v1::Session> s = sessions.Create(ctx, request);
//   sessions.Find(s->id()).value()->Subscribe(sink);
#ifndef COVPLAN_SERVER_SESSION_MANAGER_H_
#define COVPLAN_SERVER_SESSION_MANAGER_H_

#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "covplan/server/backend.h"
#include "covplan/server/config.h"
#include "covplan/server/live_session.h"
#include "covplan/server/metrics.h"
#include "covplan/server/redis_bus.h"
#include "covplan/server/request_context.h"
#include "covplan/server/session.h"
#include "covplan/server/session_relay.h"
#include "covplan/server/store.h"
#include "covplan/sync/mutex.h"
#include "covplan/v1/covplan.pb.h"

namespace covplan {

class SessionManager {
 public:
  // bus  with a shared store: relays sessions between the servers (may be null: then a session
  //      run elsewhere is UNAVAILABLE here)
  SessionManager(Backend& backend, Store& store, Metrics& metrics, const ServerConfig& config, RedisBus* bus = nullptr);
  ~SessionManager();

  absl::StatusOr<v1::Session> Create(const RequestContext& ctx, const v1::CreateSessionRequest& request);
  // Sessions are the caller's tenant's: another tenant's id is NOT_FOUND. One run by another
  // server of a shared store: relayed with a bus, UNAVAILABLE without.
  absl::StatusOr<std::shared_ptr<LiveSession>> Find(const RequestContext& ctx, const std::string& id) const;
  // On a shared store: every stored session, those running elsewhere as their records say.
  absl::StatusOr<v1::ListSessionsResponse> List(const RequestContext& ctx, const v1::ListRequest& request) const;
  absl::StatusOr<v1::Session> Update(const RequestContext& ctx, const v1::UpdateSessionRequest& request);
  // Stops the session and deletes its definition (a stored one not running too).
  absl::Status Delete(const RequestContext& ctx, const std::string& id);
  // Deletes a region and its maps; FailedPrecondition naming the sessions that use it, unless
  // `force`, which deletes those sessions first.
  absl::Status DeleteRegion(const RequestContext& ctx, const std::string& region_id, bool force);
  // Starts every stored session again (after a restart), each from its saved state; returns how
  // many started. Meanwhile a stored session not started yet is UNAVAILABLE, not NOT_FOUND.
  // `stop` is polled between sessions (the server drains).
  int RestoreAll(const std::function<bool()>& stop = [] { return false; });
  // On a shared store: starts renewing this server's leases, and with `take_over`, taking over
  // the sessions nobody holds. Nothing on the embedded store (one server runs every session).
  void StartLeases(bool take_over);
  static constexpr int kLeaseTtlMs = 2000;
  static constexpr std::chrono::milliseconds kLeaseRenew{500};
  // How often unheld sessions are looked for: a drained server's sessions wait for it (one query
  // per server each time, the sessions joined with their leases).
  static constexpr std::chrono::milliseconds kTakeOverPoll{100};
  static constexpr size_t kTakeOverThreads = 4;  // sessions resumed at once in a take-over
  // A drain runs its sessions on until other servers hold them, for at most this (before the
  // drain time for calls in flight).
  static constexpr std::chrono::milliseconds kHandOverWait{2000};
  const std::string& owner() const { return owner_; }
  // Whether the last lease renewal reached the store (always true on the embedded store).
  bool store_reachable() const { return store_reachable_.load(); }
  bool restoring() const { return restoring_.load(); }
  // Says that stored sessions are about to be resumed (RestoreAll on the startup thread), so that
  // a call for one in the meantime is UNAVAILABLE, not NOT_FOUND: set before the ports open, as
  // the startup thread may reach RestoreAll after the first calls; RestoreAll clears it.
  void MarkRestoring(bool restoring) { restoring_ = restoring; }
  // Stops every session, closing their streams with `reason`; definitions stay stored.
  void Shutdown(const absl::Status& reason);

  // Stream admission for a caller of `tenant`: RESOURCE_EXHAUSTED when the tenant holds its
  // stream quota or --max-streams are open; each OK is paired with a CloseStream.
  absl::Status TryOpenStream(const std::string& tenant);
  void CloseStream(const std::string& tenant);
  int active() const;

 private:
  std::string NewId() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  Session::Deps SessionDeps();
  // On a shared store, the lease of a session about to be created (a fresh id: nobody holds it).
  absl::Status ClaimNewLease(const std::string& key);
  // Starts one stored session from its record (holding its lease on a shared store); whether it
  // runs here now.
  // `unheld`: nobody held its lease a moment ago (a take-over). When a drain handed it over, the
  // session is started before its lease is claimed, and stopped again if another server claimed
  // it first.
  bool RestoreOne(const StoredRecord& record, const std::function<bool()>& stop, bool unheld = false);
  // The lease threads' loops, and their interruptible wait (false once they must stop).
  void RenewLoop();
  void TakeOverLoop();
  bool SleepUnlessStopped(std::chrono::milliseconds period);
  // Stops the session with store key `id` here, without saving (it runs elsewhere now).
  void Drop(const std::string& id, const absl::Status& reason);
  // A drain's hand-over of `sessions` to the other servers of a shared store (Shutdown).
  void HandOver(const std::map<std::string, std::shared_ptr<Session>>& sessions);
  Backend& backend_;
  Store& store_;
  Metrics& metrics_;
  const ServerConfig& config_;
  mutable Mutex mu_;
  // By store key (RequestContext::Scoped).
  std::map<std::string, std::shared_ptr<Session>> sessions_ ABSL_GUARDED_BY(mu_);
  int starting_ ABSL_GUARDED_BY(mu_) = 0;  // Creates past the cap check, not yet in sessions_
  std::map<std::string, int> starting_by_tenant_ ABSL_GUARDED_BY(mu_);  // the same by tenant
  // Scoped request_id -> store key ("" while starting).
  std::map<std::string, std::string> by_request_ ABSL_GUARDED_BY(mu_);
  std::mt19937_64 ids_ ABSL_GUARDED_BY(mu_);
  std::atomic<int> streams_{0};
  std::atomic<bool> restoring_{false};
  bool shut_down_ = false;
  const std::string owner_;              // this server in the leases: host, pid and a random part
  std::unique_ptr<SessionRelay> relay_;  // with a bus on a shared store
  Mutex lease_mu_;
  bool leases_stopping_ ABSL_GUARDED_BY(lease_mu_) = false;
  std::thread renewer_, taker_;
  std::atomic<bool> store_reachable_{true};
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_SESSION_MANAGER_H_
