// A long call that streams its progress, then its result in a last message: the work runs on
// the pool with a one-deep mailbox for progress (the newest wins), and may outlive the call.
// Progress is a message with stage and fraction; `work` returns the last message.
//
//   return new rpc::ProgressReactor<v1::PlanProgress>(env_, ctx, "StreamPlan", work);
#ifndef COVPLAN_SERVER_RPC_PROGRESS_REACTOR_H_
#define COVPLAN_SERVER_RPC_PROGRESS_REACTOR_H_

#include <atomic>
#include <functional>
#include <string>
#include <string_view>

#include <grpcpp/server_context.h>
#include <grpcpp/support/server_callback.h>

#include "absl/status/statusor.h"
#include "covplan/server/grpc_status.h"
#include "covplan/server/guarded_call.h"
#include "covplan/server/latest_value_mailbox.h"
#include "covplan/sync/mutex.h"
#include "rpc/call_env.h"

namespace covplan::rpc {

template <typename Progress>
class ProgressReactor final : public grpc::ServerWriteReactor<Progress> {
 public:
  using Report = std::function<void(std::string_view stage, double fraction)>;
  using Work = std::function<absl::StatusOr<Progress>(const RequestContext&, const Report&)>;

  ProgressReactor(Env& env, grpc::CallbackServerContext* ctx, const char* method, Work work)
      : env_(env), ctx_(ctx), method_(method) {
    absl::Status auth;
    rc_ = ContextOf(env_, ctx, method, &auth);
    if (!auth.ok()) {
      refs_ = 1;  // no Run to wait for
      this->Finish(ToGrpcStatus(auth));
      return;
    }
    // The build may outlive the call (OnDone); ask the context only while it exists.
    rc_.cancelled = [this] {
      MutexLock lock(&mu_);
      return call_done_ || ctx_->IsCancelled();
    };
    if (!env_.heavy.TrySubmit([this, work = std::move(work)] { Run(work); })) {
      ++env_.metrics.rejected;
      refs_ = 1;  // no Run to wait for
      this->Finish(ToGrpcStatus(absl::ResourceExhaustedError("server busy: too many requests in flight")));
    }
  }
  void OnWriteDone(bool ok) override {
    if (ok) return Start(box_.Release());
    box_.Cancel();  // the call broke: finish it now; Run's last messages are dropped
    this->Finish(grpc::Status(grpc::StatusCode::CANCELLED, "stream broken"));
  }
  void OnDone() override {
    {
      MutexLock lock(&mu_);
      call_done_ = true;
    }
    box_.Cancel();
    Unref();
  }

 private:
  // Runs on the pool: progress goes out through the latest-value mailbox (the newest wins; the
  // last message, then the status, always go out while the call lasts).
  void Run(const Work& work) {
    absl::StatusOr<Progress> last = GuardedCall(rc_, method_, [&] {
      return work(rc_, [this](std::string_view stage, double f) {
        Progress p;
        p.set_stage(std::string(stage));
        p.set_fraction(f);
        box_.Put(std::move(p));
        Start(box_.Claim());
      });
    });
    if (last.ok()) box_.Put(std::move(*last));
    box_.Close(last.status());
    Start(box_.Claim());
    Unref();
  }
  void Start(typename LatestValueMailbox<Progress>::Taken taken) {
    if (taken.value) {
      out_ = std::move(*taken.value);  // only the one write in flight touches out_
      this->StartWrite(&out_);
    } else if (taken.end) {
      this->Finish(ToGrpcStatus(*taken.end));
    }
  }
  void Unref() {
    if (refs_.fetch_sub(1) == 1) delete this;
  }
  Env& env_;
  RequestContext rc_;
  Mutex mu_;
  grpc::CallbackServerContext* ctx_;
  const char* method_;
  std::atomic<int> refs_{2};  // the call (OnDone) and Run
  bool call_done_ ABSL_GUARDED_BY(mu_) = false;
  LatestValueMailbox<Progress> box_;
  Progress out_;
};

}  // namespace covplan::rpc

#endif  // COVPLAN_SERVER_RPC_PROGRESS_REACTOR_H_
