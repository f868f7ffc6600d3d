// A session run by another replica of the store, as this replica's streams and calls see it:
// frames arrive from the session's Redis channel (one subscription however many streams watch
// here, taken with the first) and are offered to each sink; calls go to the owner through the
// SessionRelay. A watcher sees each frame once and in order: after a take-over the new owner
// resumes from the last saved state and plans again ticks that were already shown, which are
// skipped, unless it is far behind (kRestartTicks), which means the session started afresh.
//
//   std::shared_ptr<LiveSession> s = relay.Relayed(ctx, key, id);
//   s->Subscribe(sink);
#ifndef COVPLAN_SERVER_RELAYED_SESSION_H_
#define COVPLAN_SERVER_RELAYED_SESSION_H_

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "covplan/server/live_session.h"
#include "covplan/server/redis_bus.h"
#include "covplan/server/request_context.h"
#include "covplan/server/session_relay.h"
#include "covplan/sync/mutex.h"

namespace covplan {

class RelayedSession final : public LiveSession, public std::enable_shared_from_this<RelayedSession> {
 public:
  static constexpr int64_t kRestartTicks = 600;

  // ctx: the request that first asks for the session; only its tenant is kept.
  RelayedSession(SessionRelay& relay, const RequestContext& ctx, std::string key, std::string id);
  ~RelayedSession() override;

  const std::string& id() const override { return id_; }
  std::shared_ptr<const SiteFrame> site_frame() const override;
  void Subscribe(std::shared_ptr<FrameSink> sink) override;
  void Unsubscribe(const FrameSink* sink) override;
  void TakeDriving(const std::shared_ptr<FrameSink>& sink) override;
  bool Drives(const FrameSink* sink) const override;
  void Report(const v1::DriveRequest& request, int64_t message, ReportDone done) override;
  absl::StatusOr<v1::ReportResponse> ReportOnce(v1::DriveRequest request) override;
  absl::StatusOr<v1::Session> Update(const v1::UpdateSessionRequest& request) override;
  absl::StatusOr<v1::Session> Get() const override;

  // From the relay's timer: with streams open and no frame for SessionRelay::kQuietCheck, asks
  // the store whether the session still exists and ends the streams if not. May block.
  void CheckQuiet();
  // Ends every stream with `status`, and those subscribed later at once.
  void CloseAll(const absl::Status& status);

 private:
  void OnFrameEvent(std::string_view payload);

  SessionRelay& relay_;
  const RequestContext ctx_;
  const std::string key_, id_;

  mutable std::once_flag site_frame_once_;
  mutable std::shared_ptr<const SiteFrame> site_frame_;

  mutable Mutex mu_;
  std::vector<std::shared_ptr<FrameSink>> sinks_ ABSL_GUARDED_BY(mu_);
  std::shared_ptr<const v1::Frame> latest_ ABSL_GUARDED_BY(mu_);
  SessionRelay::Clock::time_point last_frame_ ABSL_GUARDED_BY(mu_);
  SessionRelay::Clock::time_point last_check_ ABSL_GUARDED_BY(mu_);
  bool ended_ ABSL_GUARDED_BY(mu_) = false;
  absl::Status ended_with_ ABSL_GUARDED_BY(mu_);
  std::weak_ptr<FrameSink> driver_ ABSL_GUARDED_BY(mu_);
  std::string driver_token_ ABSL_GUARDED_BY(mu_);
  std::unique_ptr<RedisBus::Subscription> frames_ ABSL_GUARDED_BY(mu_);
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_RELAYED_SESSION_H_
