#include "rest/json_route.h"

#include <algorithm>
#include <any>
#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "covplan/server/api_keys.h"
#include "covplan/server/errors.h"
#include "covplan/server/guarded_call.h"
#include "covplan/server/heavy_methods.h"
#include "covplan/server/untrusted_text.h"
#include "rest/request_params.h"
#include "spdlog/spdlog.h"

namespace covplan::rest {

using SteadyClock = std::chrono::steady_clock;

namespace {

// The request's context: its id (the client's X-Request-Id when valid), its deadline
// (--http-deadline-s from now, or the X-Request-Timeout the client asks for when shorter) and,
// on a server with keys, the caller; a refusal once the timeout is malformed or the key, its
// role or its rate is refused.
absl::Status AdmitCaller(Env& env, const HttpRequest& req, const char* method, RequestContext* rc) {
  const std::string client_id = req.Header("x-request-id");
  rc->client_request_id = IsValidRequestId(client_id);
  rc->request_id = rc->client_request_id ? client_id : NewRequestId();
  double seconds = env.config.http_deadline_s;
  if (req.headers.count("x-request-timeout")) {
    const std::string text = req.Header("x-request-timeout");
    double asked = 0;
    if (!absl::SimpleAtod(text, &asked) || !(asked > 0) || asked > 1e9) {
      return absl::InvalidArgumentError(
          absl::StrCat("x-request-timeout: must be a number of seconds above 0, got \"", LogSafe(text, 32), "\""));
    }
    seconds = std::min(seconds, asked);
  }
  rc->deadline = RequestContext::Clock::now() +
                 std::chrono::duration_cast<RequestContext::Clock::duration>(std::chrono::duration<double>(seconds));
  if (absl::Status auth = AuthorizeRequest(env.keys, req.Header("authorization"), method, rc); !auth.ok()) {
    ++env.metrics.rejected;
    return auth;
  }
  return absl::OkStatus();
}

// The route's answer: the body or the error's, with its request id, counted and logged.
HttpResponse Respond(Env& env, const char* method, const HttpRequest& req, const RequestContext& rc,
                     const absl::StatusOr<std::string>& body, SteadyClock::time_point start) {
  const absl::Status& status = body.status();
  HttpResponse res = JsonResponse(HttpStatusFor(status.code()), status.ok() ? *body : ErrorJson(status, rc.request_id));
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
}

// Why work that stopped early stopped, in the code that is true for the caller: the client left
// (CANCELLED, 499), the server drains (UNAVAILABLE: another server can answer), or the deadline
// passed (DEADLINE_EXCEEDED), whichever check inside the work saw it first.
absl::StatusOr<std::string> WhyStopped(const Env& env, const RequestContext& rc, bool client_gone,
                                       absl::StatusOr<std::string> body) {
  const absl::Status& s = body.status();
  if (s.ok() || !(absl::IsCancelled(s) || absl::IsDeadlineExceeded(s))) return body;
  if (client_gone) return absl::CancelledError("the client closed the connection; the work stopped");
  if (env.draining.load() && !rc.Expired()) {
    return absl::UnavailableError(
        "server is shutting down: the work stopped before its answer; retry (another "
        "server of this store can answer)");
  }
  if (absl::IsCancelled(s) && rc.Expired())
    return absl::DeadlineExceededError(absl::StrCat("the deadline passed: ", s.message()));
  return body;
}

}  // namespace

HttpRoute JsonRoute(Env& env, const char* http_method, const char* pattern, const char* method, Handler handler,
                    std::vector<std::string> param_names) {
  HttpRoute route;
  route.method = http_method;
  route.pattern = pattern;
  route.executor = IsHeavyMethod(method) ? HttpRoute::Executor::kHeavy : HttpRoute::Executor::kLight;
  // On the event loop, from the header alone: a caller without a valid key, with too low a role
  // or past its rate is refused before its body is read (a key's check is a hash and a compare).
  route.admit = [&env, method](HttpRequest& head) -> std::optional<HttpResponse> {
    const auto start = SteadyClock::now();
    RequestContext rc;
    if (absl::Status admitted = AdmitCaller(env, head, method, &rc); !admitted.ok()) {
      return Respond(env, method, head, rc, admitted, start);
    }
    head.admitted = std::move(rc);
    return std::nullopt;
  };
  route.handle = [&env, method, handler = std::move(handler), names = std::move(param_names)](HttpRequest& req) {
    const auto start = SteadyClock::now();
    RequestContext rc;
    absl::StatusOr<std::string> body;
    if (const auto* admitted = std::any_cast<RequestContext>(&req.admitted)) {
      rc = *admitted;
    } else if (absl::Status s = AdmitCaller(env, req, method, &rc); !s.ok()) {  // a server without admission
      return Respond(env, method, req, rc, s, start);
    }
    const std::shared_ptr<const std::atomic<bool>> gone = req.client_gone;
    rc.cancelled = [&env, gone] { return env.draining.load() || (gone && gone->load()); };
    if (env.inflight.fetch_add(1) >= env.config.max_inflight) {
      ++env.metrics.rejected;
      body = absl::ResourceExhaustedError("server busy: too many requests in flight; retry with backoff");
    } else if (absl::Status text = CheckText(req, names); !text.ok()) {
      body = text;
    } else if (rc.ShouldStop()) {  // while it waited for a thread
      body = rc.Expired() ? absl::DeadlineExceededError("the deadline passed while the call was queued")
                          : absl::CancelledError("stopped while the call was queued");
    } else {
      body = GuardedCall(rc, method, [&] { return handler(req, rc); });
    }
    body = WhyStopped(env, rc, gone && gone->load(), std::move(body));
    env.inflight.fetch_sub(1);
    return Respond(env, method, req, rc, body, start);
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
