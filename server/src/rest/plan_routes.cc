#include "rest/routes.h"

#include "rest/json_route.h"
#include "rest/request_params.h"

namespace covplan::rest {

void AddPlanRoutes(Env& env, std::vector<HttpRoute>* routes) {
  using Req = HttpRequest;
  using Ctx = RequestContext;
  routes->push_back(JsonRoute(env, "POST", "/v1/plans", "CreatePlan",
                              [&env](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                                v1::CreatePlanRequest request;
                                if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
                                return Reply(env.backend.CreatePlan(rc, request));
                              },
                              {}));
}

}  // namespace covplan::rest
