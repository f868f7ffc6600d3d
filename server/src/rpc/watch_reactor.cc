#include "rpc/watch_reactor.h"

#include "absl/status/statusor.h"
#include "covplan/server/live_session.h"
#include "rpc/session_stream_reactor.h"
#include "spdlog/spdlog.h"

namespace covplan::rpc {
namespace {

class WatchReactor final : public SessionStreamReactor<WatchReactor, grpc::ServerWriteReactor<v1::Frame>, v1::Frame> {
 public:
  WatchReactor(Env& env, grpc::CallbackServerContext* ctx, const v1::WatchSessionRequest& request)
      : SessionStreamReactor(env) {
    if (!Begin(ctx, "WatchSession")) return;
    OpenOnPool("WatchSession", [this, request]() -> absl::Status {
      absl::StatusOr<std::shared_ptr<LiveSession>> session = env_.sessions.Find(rc_, request.id());
      if (!session.ok()) return session.status();
      if (request.input_coordinates()) sink_->SetInputFrame((*session)->site_frame());
      spdlog::debug("[{}] watch {}", rc_.request_id, request.id());
      hold_.Attach(*session, sink_, /*take_driving=*/false);
      return absl::OkStatus();
    });
  }
};

}  // namespace

grpc::ServerWriteReactor<v1::Frame>* NewWatchReactor(Env& env, grpc::CallbackServerContext* ctx,
                                                     const v1::WatchSessionRequest& request) {
  return new WatchReactor(env, ctx, request);
}

}  // namespace covplan::rpc
