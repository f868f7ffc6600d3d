#include "rest/routes.h"

#include <memory>
#include <utility>

#include "covplan/server/live_session.h"
#include "covplan/server/report_inbox.h"
#include "rest/json_route.h"
#include "rest/request_params.h"

namespace covplan::rest {

void AddSessionRoutes(Env& env, std::vector<HttpRoute>* routes) {
  using Req = HttpRequest;
  using Ctx = RequestContext;
  routes->push_back(JsonRoute(env, "POST", "/v1/sessions", "CreateSession",
                              [&env](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                                v1::CreateSessionRequest request;
                                if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
                                return Reply(env.sessions.Create(rc, request));
                              },
                              {}));
  routes->push_back(JsonRoute(env, "GET", "/v1/sessions", "ListSessions",
                              [&env](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                                absl::StatusOr<v1::ListRequest> list = ListRequestOf(req);
                                if (!list.ok()) return list.status();
                                return Reply(env.sessions.List(rc, *list));
                              }));
  routes->push_back(JsonRoute(env, "GET", "/v1/sessions/{}", "GetSession",
                              [&env](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                                absl::StatusOr<std::shared_ptr<LiveSession>> s =
                                    env.sessions.Find(rc, req.path_params[0]);
                                if (!s.ok()) return s.status();
                                return Reply((*s)->Get());
                              }));
  routes->push_back(JsonRoute(env, "PATCH", "/v1/sessions/{}", "UpdateSession",
                              [&env](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                                v1::UpdateSessionRequest request;
                                if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
                                request.set_id(req.path_params[0]);
                                return Reply(env.sessions.Update(rc, request));
                              },
                              {"id"}));
  routes->push_back(JsonRoute(env, "DELETE", "/v1/sessions/{}", "DeleteSession", [&env](const Req& req, const Ctx& rc) {
    return Reply(env.sessions.Delete(rc, req.path_params[0]));
  }));
  HttpRoute reports = JsonRoute(env, "POST", "/v1/sessions/{}/reports", "Report",
                                [&env](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                                  v1::DriveRequest request;
                                  if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
                                  absl::StatusOr<std::shared_ptr<LiveSession>> s =
                                      env.sessions.Find(rc, req.path_params[0]);
                                  if (!s.ok()) return s.status();
                                  return Reply((*s)->ReportOnce(request));
                                });
  // The most reports a request takes (kMaxReportsPerMessage) at a few hundred bytes each: a
  // larger body is refused (413) before it is read, let alone parsed.
  reports.max_body_bytes = kMaxReportBodyBytes;
  routes->push_back(std::move(reports));
  HttpRoute events;
  events.method = "GET";
  events.pattern = "/v1/sessions/{}/events";
  events.stream = [&env](HttpRequest& req, HttpResponse* head) { return SessionEvents(env, req, head); };
  routes->push_back(std::move(events));
}

}  // namespace covplan::rest
