// A stream's hold on its live session, taken on the pool (finding a session another replica runs
// reads the store) while gRPC may end the call on its own thread: the stream is subscribed only
// while the call lasts. It also answers the stream's RequestContext::cancelled, which must not
// touch the call's context once the call is done.
//
//   hold_.Attach(session, sink, /*take_driving=*/false);   // on the pool
//   hold_.Done(sink.get());                                 // in OnDone
#ifndef COVPLAN_SERVER_RPC_SESSION_STREAM_HOLD_H_
#define COVPLAN_SERVER_RPC_SESSION_STREAM_HOLD_H_

#include <memory>

#include <grpcpp/server_context.h>

#include "covplan/server/frame_sink.h"
#include "covplan/server/live_session.h"
#include "covplan/sync/mutex.h"

namespace covplan::rpc {

class SessionStreamHold {
 public:
  // Subscribes `sink` to `session` (`take_driving`: first takes the driving over), unless the call
  // is done already; one done while this runs is unsubscribed again here.
  void Attach(const std::shared_ptr<LiveSession>& session, const std::shared_ptr<FrameSink>& sink, bool take_driving)
      ABSL_LOCKS_EXCLUDED(mu_) {
    {
      MutexLock lock(&mu_);
      if (done_) return;
      session_ = session;
    }
    if (take_driving) session->TakeDriving(sink);
    session->Subscribe(sink);
    bool late;
    {
      MutexLock lock(&mu_);
      late = done_;
    }
    if (late) session->Unsubscribe(sink.get());
  }
  // The session attached, or null (not yet, or not found).
  std::shared_ptr<LiveSession> session() const ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    return session_;
  }
  // The call is done (OnDone): no more subscriptions, and the one made is undone.
  void Done(const FrameSink* sink) ABSL_LOCKS_EXCLUDED(mu_) {
    std::shared_ptr<LiveSession> session;
    {
      MutexLock lock(&mu_);
      done_ = true;
      session = std::move(session_);
    }
    if (session && sink) session->Unsubscribe(sink);
  }
  // Whether the caller went: the call is done, or `ctx` says it was cancelled (asked only while
  // the call lasts, under the lock Done takes).
  bool Cancelled(grpc::CallbackServerContext* ctx) const ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    return done_ || ctx->IsCancelled();
  }

 private:
  mutable Mutex mu_;
  bool done_ ABSL_GUARDED_BY(mu_) = false;
  std::shared_ptr<LiveSession> session_ ABSL_GUARDED_BY(mu_);
};

}  // namespace covplan::rpc

#endif  // COVPLAN_SERVER_RPC_SESSION_STREAM_HOLD_H_
