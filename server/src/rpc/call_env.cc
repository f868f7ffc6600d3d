#include "rpc/call_env.h"

#include <string>

#include "covplan/server/errors.h"
#include "covplan/server/untrusted_text.h"
#include "spdlog/spdlog.h"

namespace covplan::rpc {

RequestContext ContextOf(Env& env, grpc::CallbackServerContext* ctx, const char* method, absl::Status* auth) {
  RequestContext rc;
  const auto& metadata = ctx->client_metadata();
  auto it = metadata.find("x-request-id");
  const std::string client_id = it == metadata.end() ? "" : std::string(it->second.data(), it->second.size());
  rc.client_request_id = IsValidRequestId(client_id);
  rc.request_id = rc.client_request_id ? client_id : NewRequestId();
  rc.deadline = ctx->deadline();
  rc.cancelled = [ctx] { return ctx->IsCancelled(); };
  ctx->AddInitialMetadata("x-request-id", rc.request_id);
  auto auth_it = metadata.find("authorization");
  const std::string authorization =
      auth_it == metadata.end() ? "" : std::string(auth_it->second.data(), auth_it->second.size());
  *auth = AuthorizeRequest(env.keys, authorization, method, &rc);
  if (!auth->ok()) {
    ++env.metrics.rejected;
    spdlog::info("[{}] grpc {} {}: {}", rc.request_id, method, StatusCodeName(auth->code()),
                 LogSafe(std::string(auth->message())));
  }
  return rc;
}

void Log(const RequestContext& rc, const char* method, const absl::Status& status, SteadyClock::time_point start) {
  const double ms = std::chrono::duration<double, std::milli>(SteadyClock::now() - start).count();
  if (status.ok()) {
    spdlog::debug("[{}] grpc {} OK {:.2f} ms", rc.request_id, method, ms);
  } else {
    spdlog::info("[{}] grpc {} {} {:.2f} ms: {}", rc.request_id, method, StatusCodeName(status.code()), ms,
                 LogSafe(std::string(status.message())));
  }
}

}  // namespace covplan::rpc
