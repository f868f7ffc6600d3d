#include "rpc/watch_reactor.h"

#include "absl/status/statusor.h"
#include "covplan/server/live_session.h"
#include "covplan/v1/covplan.pb.h"
#include "rpc/session_stream_reactor.h"
#include "rpc/wire.h"
#include "spdlog/spdlog.h"

namespace covplan::rpc {
namespace {

// Served raw, as Drive is: its frames are written as the bytes every stream shares.
class WatchReactor final : public SessionStreamReactor<WatchReactor, grpc::ServerWriteReactor<grpc::ByteBuffer>> {
 public:
  WatchReactor(Env& env, grpc::CallbackServerContext* ctx, const grpc::ByteBuffer& wire) : SessionStreamReactor(env) {
    if (!Begin(ctx, "WatchSession")) return;
    v1::WatchSessionRequest request;
    if (grpc::ByteBuffer bytes = wire; !ParseWire(&bytes, &request)) {
      ++env_.metrics.rejected;
      sink_->Close(absl::InvalidArgumentError(
          "request: the bytes do not decode as the request message of /covplan.v1.Sessions/WatchSession"));
      return;
    }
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

grpc::ServerWriteReactor<grpc::ByteBuffer>* NewWatchReactor(Env& env, grpc::CallbackServerContext* ctx,
                                                            const grpc::ByteBuffer& request) {
  return new WatchReactor(env, ctx, request);
}

}  // namespace covplan::rpc
