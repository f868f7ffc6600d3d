// What every covplan.v1 handler reaches (the backend, the sessions, the heavy and light pools, the
// metrics, the API keys) and the call's RequestContext taken from gRPC's: its request id, deadline,
// cancellation and caller. Private to the gRPC face (server/src/rpc).
//
//   absl::Status auth;
//   RequestContext rc = rpc::ContextOf(env, ctx, "GetRegion", &auth);
#ifndef COVPLAN_SERVER_RPC_CALL_ENV_H_
#define COVPLAN_SERVER_RPC_CALL_ENV_H_

#include <atomic>
#include <chrono>

#include <grpcpp/server_context.h>

#include "absl/status/status.h"
#include "covplan/server/api_keys.h"
#include "covplan/server/backend.h"
#include "covplan/server/grpc_services.h"
#include "covplan/server/metrics.h"
#include "covplan/server/request_context.h"
#include "covplan/server/session_manager.h"
#include "covplan/server/thread_pool.h"
#include "covplan/sync/byte_budget.h"
#include "rpc/frame_wire_cache.h"

namespace covplan {

struct GrpcServices::Env {
  Backend& backend;
  SessionManager& sessions;
  ThreadPool& heavy;  // map builds, plans, uploads (IsHeavyMethod), shared with REST's
  ThreadPool& light;  // every other call and stream open, shared with REST's
  Metrics& metrics;
  ApiKeys* keys;                   // null: no keys, every caller is the default tenant's
  ByteBudget* buffered;            // request bodies and upload parts held at once, shared with REST
  std::atomic<int> uploads{0};     // upload streams open (--max-uploads)
  rpc::FrameWireCache frame_wire;  // the frames' bytes, shared by every Watch and Drive stream
};

namespace rpc {

using Env = GrpcServices::Env;
using SteadyClock = std::chrono::steady_clock;

// The call's context: its request id, deadline, cancellation, and its caller (*auth is not OK
// when the caller may not call `method`; the call must then finish with it).
RequestContext ContextOf(Env& env, grpc::CallbackServerContext* ctx, const char* method, absl::Status* auth);

// Logs the call's end: OK at debug level, anything else at info with its message.
void Log(const RequestContext& rc, const char* method, const absl::Status& status, SteadyClock::time_point start);

}  // namespace rpc
}  // namespace covplan

#endif  // COVPLAN_SERVER_RPC_CALL_ENV_H_
