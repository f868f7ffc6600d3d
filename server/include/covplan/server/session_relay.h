// Any replica serves any session, over Redis (RedisBus). On the replica that runs a session
// (Serve), every frame the session publishes goes out on the session's frame channel, and the
// calls other replicas forward (reports, Drive messages, updates, reads, the driving claim) are
// answered on a thread of its own. On the others, Relayed gives the session as a LiveSession:
// its streams receive the frames from Redis and its calls go to the owner, UNAVAILABLE when no
// replica answers within kCallTimeout. The channels are named by the session's store key, not
// by its owner, so relayed streams outlive a take-over and see only a pause; each stream numbers
// its frames itself (FrameSink), so their seq stays continuous.
//
//   SessionRelay relay(bus, store, backend, metrics, owner);
//   relay.Serve(key, session);                        // on the owner
//   std::shared_ptr<LiveSession> s = relay.Relayed(ctx, key, id);  // anywhere else
#ifndef COVPLAN_SERVER_SESSION_RELAY_H_
#define COVPLAN_SERVER_SESSION_RELAY_H_

#include <atomic>
#include <chrono>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "covplan/relay/relay.pb.h"
#include "covplan/server/backend.h"
#include "covplan/server/live_session.h"
#include "covplan/server/metrics.h"
#include "covplan/server/redis_bus.h"
#include "covplan/server/request_context.h"
#include "covplan/server/session.h"
#include "covplan/server/store.h"
#include "covplan/sync/mutex.h"

namespace covplan {

class RelayedSession;

class SessionRelay {
 public:
  using Clock = std::chrono::steady_clock;
  using Done = std::function<void(absl::StatusOr<relay::ControlReply> reply)>;
  static constexpr std::chrono::milliseconds kCallTimeout{3000};
  // A relayed stream that received no frame for this long asks the store whether the session
  // still exists (deleted while its owner was down, nobody published its end).
  static constexpr std::chrono::milliseconds kQuietCheck{2000};

  // owner  this replica's lease owner id: names its reply channel and the frames it publishes
  SessionRelay(RedisBus& bus, Store& store, Backend& backend, Metrics& metrics, std::string owner);
  ~SessionRelay();

  // Owner side, from the session's start here to its stop (Unserve after Stop, so a deletion's
  // last frame and end go out).
  void Serve(const std::string& key, const std::shared_ptr<Session>& session);
  void Unserve(const std::string& key);
  // A hand-over: calls forwarded from now on are not answered here (they find the next owner),
  // while the session's frames still go out until Unserve.
  void StopAnswering(const std::string& key);
  // The session was deleted where it does not run: relayed streams everywhere end with `status`.
  void PublishEnded(const std::string& key, const absl::Status& status);

  // The server drains: the streams relayed here end with `reason` (their clients reconnect to
  // another replica), and the sessions relayed from now on end at once.
  void CloseRelayed(const absl::Status& reason);
  // Relay side: session `key` (public id `id`) as another replica runs it. Streams of one
  // session on this replica share one subscription.
  std::shared_ptr<LiveSession> Relayed(const RequestContext& ctx, const std::string& key, const std::string& id);

  // Sends `request` to the owner of session `key`; `done` gets its reply (on a Redis thread; it
  // must not block), or UNAVAILABLE when nobody runs the session or no reply came in time.
  void Call(const std::string& key, relay::ControlRequest request, Done done);
  absl::StatusOr<relay::ControlReply> CallAndWait(const std::string& key, relay::ControlRequest request);
  // Sends `request` wanting no answer.
  void Tell(const std::string& key, relay::ControlRequest request);
  // `closed` is called (on a Redis thread) when the owner says Drive stream `token` no longer
  // drives; until ForgetDriver.
  void WatchDriver(const std::string& token, std::function<void(const absl::Status&)> closed);
  void ForgetDriver(const std::string& token);
  std::string NewToken();

  RedisBus& bus() { return bus_; }
  Store& store() { return store_; }
  Backend& backend() { return backend_; }
  Metrics& metrics() { return metrics_; }
  const std::string& owner() const { return owner_; }

 private:
  struct Served;
  struct Pending {
    Done done;
    Clock::time_point deadline;
  };
  void OnReply(std::string_view payload);
  void OnControl(const std::string& key, std::string_view payload);
  void ControlLoop();
  void Answer(const std::string& key, const relay::ControlRequest& request);
  void TimerLoop();
  void Fail(uint64_t call, const absl::Status& status);

  RedisBus& bus_;
  Store& store_;
  Backend& backend_;
  Metrics& metrics_;
  const std::string owner_;
  const std::string reply_channel_;

  Mutex mu_;
  std::map<std::string, std::shared_ptr<Served>> served_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, std::weak_ptr<RelayedSession>> relayed_ ABSL_GUARDED_BY(mu_);
  std::map<uint64_t, Pending> pending_ ABSL_GUARDED_BY(mu_);
  uint64_t next_call_ ABSL_GUARDED_BY(mu_) = 1;
  uint64_t next_token_ ABSL_GUARDED_BY(mu_) = 1;
  std::optional<absl::Status> closed_ ABSL_GUARDED_BY(mu_);  // CloseRelayed's reason
  std::map<std::string, std::function<void(const absl::Status&)>> drivers_ ABSL_GUARDED_BY(mu_);

  Mutex control_mu_;  // the owner side's queue of forwarded calls, answered in order
  std::deque<std::pair<std::string, relay::ControlRequest>> control_ ABSL_GUARDED_BY(control_mu_);
  bool stopping_ ABSL_GUARDED_BY(control_mu_) = false;

  std::unique_ptr<RedisBus::Subscription> replies_;
  std::thread control_thread_, timer_thread_;
};

// Channels of session `key`.
std::string FramesChannel(const std::string& key);
std::string ControlChannel(const std::string& key);
// A status as the relay's messages carry it, and back.
absl::Status StatusOf(const relay::Status& s);
void SetStatus(const absl::Status& from, relay::Status* to);

}  // namespace covplan

#endif  // COVPLAN_SERVER_SESSION_RELAY_H_
