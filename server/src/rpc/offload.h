// A unary call run on a pool (the workers for heavy methods, the light pool for the rest), never
// on gRPC's reaction threads: the caller is
// authorized, the deadline checked when the work starts, the metrics and the log written, and the
// call finished once with the status mapped to gRPC's.
//
//   return rpc::Offload(env_, ctx, "GetRegion", resp, [&](const RequestContext& rc) { ... });
#ifndef COVPLAN_SERVER_RPC_OFFLOAD_H_
#define COVPLAN_SERVER_RPC_OFFLOAD_H_

#include <chrono>
#include <type_traits>
#include <utility>

#include <grpcpp/server_context.h>
#include <grpcpp/support/server_callback.h>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "covplan/server/errors.h"
#include "covplan/server/grpc_status.h"
#include "covplan/server/guarded_call.h"
#include "covplan/server/heavy_methods.h"
#include "rpc/call_env.h"

namespace covplan::rpc {

// Runs `work` (returning StatusOr<Response> or Status) on the pool and finishes the call.
template <typename Response, typename Work>
grpc::ServerUnaryReactor* Offload(Env& env, grpc::CallbackServerContext* ctx, const char* method, Response* response,
                                  Work work) {
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  absl::Status auth;
  RequestContext rc = ContextOf(env, ctx, method, &auth);
  const auto start = SteadyClock::now();
  auto finish = [&env, reactor, method, start](const RequestContext& rc, absl::Status status) {
    // Work that stopped because the deadline passed (a map build lock's wait, a plan) reports
    // CANCELLED; the true code is DEADLINE_EXCEEDED, whichever side's timer fired first.
    if (absl::IsCancelled(status) && rc.Expired()) {
      status = absl::DeadlineExceededError(absl::StrCat("the deadline passed: ", status.message()));
    }
    env.metrics.ObserveRequest("grpc", method, StatusCodeName(status.code()),
                               std::chrono::duration<double>(SteadyClock::now() - start).count());
    Log(rc, method, status, start);
    reactor->Finish(ToGrpcStatus(status));
  };
  if (!auth.ok()) {
    finish(rc, auth);
    return reactor;
  }
  ThreadPool& pool = IsHeavyMethod(method) ? env.heavy : env.light;
  const bool queued = pool.TrySubmit([rc, method, response, work = std::move(work), finish]() mutable {
    if (rc.Expired()) return finish(rc, absl::DeadlineExceededError("the deadline passed while the call was queued"));
    auto result = GuardedCall(rc, method, [&] { return work(rc); });
    if constexpr (std::is_same_v<decltype(result), absl::Status>) {
      (void)response;  // an Empty reply
      finish(rc, result);
    } else {
      if (result.ok()) *response = std::move(*result);
      finish(rc, result.status());
    }
  });
  if (!queued) {
    ++env.metrics.rejected;
    finish(rc, absl::ResourceExhaustedError("server busy: too many requests in flight; retry with backoff"));
  }
  return reactor;
}

}  // namespace covplan::rpc

#endif  // COVPLAN_SERVER_RPC_OFFLOAD_H_
