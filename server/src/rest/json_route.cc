#include "rest/json_route.h"

#include <chrono>
#include <utility>

#include "covplan/server/api_keys.h"
#include "covplan/server/errors.h"
#include "covplan/server/guarded_call.h"
#include "covplan/server/untrusted_text.h"
#include "rest/request_params.h"
#include "spdlog/spdlog.h"

namespace covplan::rest {

using SteadyClock = std::chrono::steady_clock;

HttpRoute JsonRoute(Env& env, const char* http_method, const char* pattern, const char* method, Handler handler,
                    std::vector<std::string> param_names, HttpRoute::Executor executor) {
  HttpRoute route;
  route.method = http_method;
  route.pattern = pattern;
  route.executor = executor;
  route.handle = [&env, method, handler = std::move(handler), names = std::move(param_names)](HttpRequest& req) {
    const auto start = SteadyClock::now();
    RequestContext rc;
    const std::string client_id = req.Header("x-request-id");
    rc.client_request_id = IsValidRequestId(client_id);
    rc.request_id = rc.client_request_id ? client_id : NewRequestId();
    rc.cancelled = [&env] { return env.draining.load(); };
    absl::StatusOr<std::string> body;
    if (env.inflight.fetch_add(1) >= env.config.max_inflight) {
      ++env.metrics.rejected;
      body = absl::ResourceExhaustedError("server busy: too many requests in flight; retry with backoff");
    } else if (absl::Status text = CheckText(req, names); !text.ok()) {
      body = text;
    } else if (absl::Status auth = AuthorizeRequest(env.keys, req.Header("authorization"), method, &rc); !auth.ok()) {
      ++env.metrics.rejected;
      body = auth;
    } else {
      body = GuardedCall(rc, method, [&] { return handler(req, rc); });
    }
    env.inflight.fetch_sub(1);
    const absl::Status status = body.status();
    HttpResponse res =
        JsonResponse(HttpStatusFor(status.code()), status.ok() ? *body : ErrorJson(status, rc.request_id));
    res.headers.emplace_back("X-Request-Id", rc.request_id);
    if (absl::IsUnauthenticated(status)) res.headers.emplace_back("WWW-Authenticate", "Bearer");
    const double seconds = std::chrono::duration<double>(SteadyClock::now() - start).count();
    env.metrics.ObserveRequest("http", method, StatusCodeName(status.code()), seconds);
    if (status.ok()) {
      spdlog::debug("[{}] http {} {} {} {:.2f} ms", rc.request_id, req.method, LogSafe(req.path), res.status,
                    seconds * 1e3);
    } else {
      spdlog::info("[{}] http {} {} {} {:.2f} ms: {}", rc.request_id, req.method, LogSafe(req.path), res.status,
                   seconds * 1e3, LogSafe(std::string(status.message())));
    }
    return res;
  };
  return route;
}

HttpRoute InlineRoute(const char* http_method, const char* pattern, std::function<HttpResponse(HttpRequest&)> fn) {
  HttpRoute route;
  route.method = http_method;
  route.pattern = pattern;
  route.executor = HttpRoute::Executor::kInline;
  route.handle = std::move(fn);
  return route;
}

absl::StatusOr<std::string> Reply(const absl::Status& status) {
  if (!status.ok()) return status;
  return std::string("{}");
}

HttpResponse JsonResponse(int status, std::string body) {
  HttpResponse r;
  r.status = status;
  r.body = std::move(body);
  return r;
}

HttpResponse RenderError(Env& env, int http_status, const std::string& message) {
  const std::string id = NewRequestId();
  env.metrics.ObserveRequest("http", "Unrouted", StatusCodeName(StatusCodeForHttp(http_status)), 0);
  spdlog::info("[{}] http {}: {}", id, http_status, LogSafe(message));
  HttpResponse res =
      JsonResponse(http_status, ErrorJson(absl::Status(StatusCodeForHttp(http_status), message), id, http_status));
  res.headers.emplace_back("X-Request-Id", id);
  return res;
}

}  // namespace covplan::rest
