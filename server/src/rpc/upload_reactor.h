// A file streamed in parts, then handled whole on the pool: the parts are gathered up to the
// request size limit (RESOURCE_EXHAUSTED beyond it). Served raw: a part that does not decode is
// INVALID_ARGUMENT naming it, never the end of a shorter file.
//
//   return new rpc::UploadReactor<v1::Density>(env_, ctx, resp, "UploadDensity", work);
#ifndef COVPLAN_SERVER_RPC_UPLOAD_REACTOR_H_
#define COVPLAN_SERVER_RPC_UPLOAD_REACTOR_H_

#include <chrono>
#include <functional>
#include <string>

#include <grpcpp/server_context.h>
#include <grpcpp/support/byte_buffer.h>
#include <grpcpp/support/server_callback.h>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "covplan/server/errors.h"
#include "covplan/server/grpc_status.h"
#include "covplan/server/guarded_call.h"
#include "covplan/v1/covplan.pb.h"
#include "rpc/call_env.h"
#include "rpc/wire.h"

namespace covplan::rpc {

template <typename Response>
class UploadReactor final : public grpc::ServerReadReactor<grpc::ByteBuffer> {
 public:
  using Work = std::function<absl::StatusOr<Response>(const RequestContext&, const std::string& body, bool build_map)>;
  UploadReactor(Env& env, grpc::CallbackServerContext* ctx, grpc::ByteBuffer* response, const char* method, Work work)
      : env_(env), ctx_(ctx), response_(response), method_(method), work_(std::move(work)), start_(SteadyClock::now()) {
    absl::Status auth;
    rc_ = ContextOf(env_, ctx, method, &auth);
    if (!auth.ok()) {
      Done(auth);
      return;
    }
    // Each open upload stream may hold up to a request's size: their number is bounded.
    const int max_uploads = env_.backend.config().max_uploads;
    if (env_.uploads.fetch_add(1) >= max_uploads) {
      env_.uploads.fetch_sub(1);
      ++env_.metrics.rejected;
      Done(absl::ResourceExhaustedError(absl::StrCat(
          "server busy: ", max_uploads, " uploads are in progress, the server's limit; retry with backoff")));
      return;
    }
    counted_ = true;
    StartRead(&wire_);
  }
  void OnReadDone(bool ok) override {
    if (ok) {
      chunk_.Clear();
      if (!ParseWire(&wire_, &chunk_)) {
        ++env_.metrics.rejected;
        return Done(absl::InvalidArgumentError(
            absl::StrCat("part ", parts_ + 1, ": not a covplan.v1.UploadChunk (the bytes do not decode)")));
      }
      if (parts_++ == 0) build_map_ = chunk_.build_map();
      const size_t limit = static_cast<size_t>(env_.backend.config().max_message_mb) << 20;
      if (body_.size() + chunk_.data().size() > limit) {
        return Done(absl::ResourceExhaustedError(
            absl::StrCat("data: the upload exceeds ", env_.backend.config().max_message_mb, " MiB")));
      }
      if (!held_.Grow(chunk_.data().size())) {
        ++env_.metrics.rejected;
        return Done(absl::ResourceExhaustedError(
            absl::StrCat("server busy: the uploads and request bodies being received hold the server's ",
                         env_.buffered->limit() >> 20, " MiB for them; retry with backoff")));
      }
      body_ += chunk_.data();
      StartRead(&wire_);
      return;
    }
    if (ctx_->IsCancelled()) return Done(absl::CancelledError("upload cancelled"));
    const bool queued = env_.heavy.TrySubmit([this] {
      absl::StatusOr<Response> result = GuardedCall(rc_, method_, [&] { return work_(rc_, body_, build_map_); });
      if (result.ok()) ToWire(*result, response_);
      Done(result.status());
    });
    if (!queued) {
      ++env_.metrics.rejected;
      Done(absl::ResourceExhaustedError("server busy: too many requests in flight; retry with backoff"));
    }
  }
  void OnDone() override { delete this; }

 private:
  void Done(const absl::Status& status) {
    // The parts and the slot go as the call ends, before its status reaches the client (not when
    // gRPC lets the reactor go, later): a client told its upload ended may start the next.
    std::string().swap(body_);
    held_.Reset();
    if (counted_) env_.uploads.fetch_sub(1);
    counted_ = false;
    env_.metrics.ObserveRequest("grpc", method_, StatusCodeName(status.code()),
                                std::chrono::duration<double>(SteadyClock::now() - start_).count());
    Log(rc_, method_, status, start_);
    Finish(ToGrpcStatus(status));
  }
  Env& env_;
  grpc::CallbackServerContext* ctx_;
  grpc::ByteBuffer* response_;
  const char* method_;
  Work work_;
  RequestContext rc_;
  SteadyClock::time_point start_;
  grpc::ByteBuffer wire_;
  v1::UploadChunk chunk_;
  std::string body_;
  ByteReservation held_{env_.buffered};  // body_'s bytes of the shared budget
  bool counted_ = false;                 // holds one of env_.uploads
  int parts_ = 0;
  bool build_map_ = false;
};

}  // namespace covplan::rpc

#endif  // COVPLAN_SERVER_RPC_UPLOAD_REACTOR_H_
