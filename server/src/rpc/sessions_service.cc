#include "rpc/sessions_service.h"

#include <memory>

#include <google/protobuf/empty.pb.h>

#include "absl/status/statusor.h"
#include "covplan/server/live_session.h"
#include "covplan/v1/covplan.grpc.pb.h"
#include "rpc/drive_reactor.h"
#include "rpc/offload.h"
#include "rpc/watch_reactor.h"

namespace covplan::rpc {
namespace {

// Watch and Drive served raw (see StreamSink).
using SessionsBase = v1::Sessions::WithCallbackMethod_CreateSession<
    v1::Sessions::WithCallbackMethod_GetSession<v1::Sessions::WithCallbackMethod_ListSessions<
        v1::Sessions::WithCallbackMethod_UpdateSession<v1::Sessions::WithCallbackMethod_DeleteSession<
            v1::Sessions::WithRawCallbackMethod_WatchSession<v1::Sessions::WithRawCallbackMethod_Drive<
                v1::Sessions::WithCallbackMethod_Report<v1::Sessions::Service>>>>>>>>;

class SessionsService final : public SessionsBase {
 public:
  explicit SessionsService(Env& env) : env_(env) {}
  grpc::ServerUnaryReactor* CreateSession(grpc::CallbackServerContext* ctx, const v1::CreateSessionRequest* req,
                                          v1::Session* resp) override {
    return Offload(env_, ctx, "CreateSession", resp,
                   [this, req](const RequestContext& rc) { return env_.sessions.Create(rc, *req); });
  }
  grpc::ServerUnaryReactor* GetSession(grpc::CallbackServerContext* ctx, const v1::GetSessionRequest* req,
                                       v1::Session* resp) override {
    return Offload(env_, ctx, "GetSession", resp, [this, req](const RequestContext& rc) -> absl::StatusOr<v1::Session> {
      absl::StatusOr<std::shared_ptr<LiveSession>> s = env_.sessions.Find(rc, req->id());
      if (!s.ok()) return s.status();
      return (*s)->Get();
    });
  }
  grpc::ServerUnaryReactor* ListSessions(grpc::CallbackServerContext* ctx, const v1::ListRequest* req,
                                         v1::ListSessionsResponse* resp) override {
    return Offload(env_, ctx, "ListSessions", resp,
                   [this, req](const RequestContext& rc) { return env_.sessions.List(rc, *req); });
  }
  grpc::ServerUnaryReactor* UpdateSession(grpc::CallbackServerContext* ctx, const v1::UpdateSessionRequest* req,
                                          v1::Session* resp) override {
    return Offload(env_, ctx, "UpdateSession", resp,
                   [this, req](const RequestContext& rc) { return env_.sessions.Update(rc, *req); });
  }
  grpc::ServerUnaryReactor* DeleteSession(grpc::CallbackServerContext* ctx, const v1::DeleteRequest* req,
                                          google::protobuf::Empty* resp) override {
    return Offload(env_, ctx, "DeleteSession", resp,
                   [this, req](const RequestContext& rc) { return env_.sessions.Delete(rc, req->id()); });
  }
  grpc::ServerWriteReactor<grpc::ByteBuffer>* WatchSession(grpc::CallbackServerContext* ctx,
                                                           const grpc::ByteBuffer* req) override {
    return NewWatchReactor(env_, ctx, *req);
  }
  grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* Drive(grpc::CallbackServerContext* ctx) override {
    return NewDriveReactor(env_, ctx);
  }
  grpc::ServerUnaryReactor* Report(grpc::CallbackServerContext* ctx, const v1::DriveRequest* req,
                                   v1::ReportResponse* resp) override {
    return Offload(env_, ctx, "Report", resp,
                   [this, req](const RequestContext& rc) -> absl::StatusOr<v1::ReportResponse> {
                     if (req->session_id().empty()) return absl::InvalidArgumentError("session_id: missing");
                     absl::StatusOr<std::shared_ptr<LiveSession>> s = env_.sessions.Find(rc, req->session_id());
                     if (!s.ok()) return s.status();
                     return (*s)->ReportOnce(*req);
                   });
  }

 private:
  Env& env_;
};

}  // namespace

std::unique_ptr<grpc::Service> NewSessionsService(Env& env) { return std::make_unique<SessionsService>(env); }

}  // namespace covplan::rpc
