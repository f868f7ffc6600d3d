// What the Watch and Drive reactors share: the stream's sink, its hold on the session, its stream
// slot, and two references, the call's (OnDone) and the pool's while it opens the session; the
// last one let go deletes the reactor. `GrpcReactor` is gRPC's reactor type (raw: it writes
// grpc::ByteBuffer).
//
//   using Base = rpc::SessionStreamReactor<WatchReactor, grpc::ServerWriteReactor<grpc::ByteBuffer>>;
//   class WatchReactor final : public Base { ... Begin(ctx, "WatchSession"); OpenOnPool(...); };
#ifndef COVPLAN_SERVER_RPC_SESSION_STREAM_REACTOR_H_
#define COVPLAN_SERVER_RPC_SESSION_STREAM_REACTOR_H_

#include <atomic>
#include <functional>
#include <memory>

#include <grpcpp/server_context.h>

#include "absl/status/status.h"
#include "covplan/server/grpc_status.h"
#include "covplan/server/guarded_call.h"
#include "covplan/sync/happens_before.h"
#include "rpc/call_env.h"
#include "rpc/session_stream_hold.h"
#include "rpc/stream_sink.h"

namespace covplan::rpc {

template <typename Reactor, typename GrpcReactor>
class SessionStreamReactor : public GrpcReactor {
 public:
  // Each reaction comes after what started it (HappensBefore(Key()) there), and OnDone after
  // every other reaction has returned, as gRPC promises; covplan/sync/happens_before.h says why.
  void OnWriteDone(bool ok) override {
    HappensAfter(Key());
    sink_->OnWriteDone(ok);
  }
  void OnCancel() override {
    if (sink_) sink_->Close(absl::CancelledError("cancelled by the client"));
    HappensBefore(Key());
  }
  void OnDone() override {
    HappensAfter(Key());
    if (sink_) sink_->Detach();
    hold_.Done(sink_.get());
    if (opened_) env_.sessions.CloseStream(rc_.tenant);
    Unref();
  }

 protected:
  explicit SessionStreamReactor(Env& env) : env_(env) {}
  // The reactor's address, as StreamSink knows it.
  const void* Key() const { return static_cast<const Reactor*>(this); }

  // Authorizes the caller and takes a stream slot; false: the call was finished with the reason.
  bool Begin(grpc::CallbackServerContext* ctx, const char* method) {
    absl::Status auth;
    rc_ = ContextOf(env_, ctx, method, &auth);
    if (!auth.ok()) {
      HappensBefore(Key());
      this->Finish(ToGrpcStatus(auth));
      return false;
    }
    if (absl::Status admitted = env_.sessions.TryOpenStream(rc_.tenant); !admitted.ok()) {
      HappensBefore(Key());
      this->Finish(ToGrpcStatus(admitted));
      return false;
    }
    opened_ = true;
    rc_.cancelled = [this, ctx] { return hold_.Cancelled(ctx); };
    sink_ = std::make_shared<StreamSink<Reactor>>(static_cast<Reactor*>(this), env_.metrics, env_.frame_wire);
    return true;
  }

  // Runs `open` on the pool, which holds the reactor until it returns; a full pool ends the stream.
  // `open` finds the session (a store read when another replica runs it) and attaches hold_.
  void OpenOnPool(const char* method, std::function<absl::Status()> open) {
    refs_ = 2;
    if (!env_.light.TrySubmit([this, method, open = std::move(open)] {
          const absl::Status opened = GuardedCall(rc_, method, open);
          if (!opened.ok()) sink_->Close(opened);
          Unref();
        })) {
      refs_ = 1;
      ++env_.metrics.rejected;
      sink_->Close(absl::ResourceExhaustedError("server busy: too many requests in flight; retry with backoff"));
    }
  }

  Env& env_;
  RequestContext rc_;
  SessionStreamHold hold_;
  std::shared_ptr<StreamSink<Reactor>> sink_;

 private:
  void Unref() {
    if (refs_.fetch_sub(1) == 1) delete static_cast<Reactor*>(this);
  }
  bool opened_ = false;
  std::atomic<int> refs_{1};
};

}  // namespace covplan::rpc

#endif  // COVPLAN_SERVER_RPC_SESSION_STREAM_REACTOR_H_
