#include <memory>
#include <string>

#include "covplan/server/api_keys.h"
#include "covplan/server/errors.h"
#include "covplan/server/live_session.h"
#include "covplan/server/untrusted_text.h"
#include "rest/json_route.h"
#include "rest/request_params.h"
#include "rest/routes.h"

namespace covplan::rest {

std::shared_ptr<HttpEventSource> SessionEvents(Env& env, HttpRequest& req, HttpResponse* head) {
  const std::string request_id = NewRequestId();
  RequestContext rc(request_id);
  absl::Status refused = CheckText(req, {"id"});
  if (refused.ok()) refused = AuthorizeRequest(env.keys, req.Header("authorization"), "SessionEvents", &rc);
  absl::StatusOr<std::shared_ptr<LiveSession>> session = absl::UnknownError("");
  if (refused.ok()) {
    session = env.sessions.Find(rc, req.path_params[0]);
    refused = session.status();
  }
  if (refused.ok() && env.draining.load()) refused = absl::UnavailableError("server is shutting down");
  if (refused.ok()) refused = env.sessions.TryOpenStream(rc.tenant);
  env.metrics.ObserveRequest("http", "SessionEvents", StatusCodeName(refused.code()), 0);
  if (!refused.ok()) {
    *head = JsonResponse(HttpStatusFor(refused.code()), ErrorJson(refused, request_id));
    head->headers.emplace_back("X-Request-Id", request_id);
    return nullptr;
  }
  head->headers.emplace_back("X-Request-Id", request_id);
  auto holder = std::make_shared<std::weak_ptr<SseSink>>();
  auto sink = std::make_shared<SseSink>(env.metrics, env.frame_json,
                                        Param(req, "input_coordinates") == "true" ? (*session)->site_frame() : nullptr,
                                        [&env, holder, session = *session, tenant = rc.tenant] {
                                          std::shared_ptr<SseSink> self = holder->lock();
                                          if (self) session->Unsubscribe(self.get());
                                          env.sessions.CloseStream(tenant);
                                          MutexLock lock(&env.sinks_mu);
                                          if (self) env.sinks.erase(self);
                                        });
  *holder = sink;
  {
    MutexLock lock(&env.sinks_mu);
    env.sinks.insert(sink);
  }
  (*session)->Subscribe(sink);
  return sink;
}

}  // namespace covplan::rest
