#include "rest/routes.h"

#include <nlohmann/json.hpp>

#include "rest/json_route.h"
#include "rest/request_params.h"

namespace covplan::rest {

void AddDensityRoutes(Env& env, std::vector<HttpRoute>* routes) {
  using Req = HttpRequest;
  using Ctx = RequestContext;
  routes->push_back(JsonRoute(env, "POST", "/v1/densities", "CreateDensity",
                              [&env](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                                // The body is a CreateDensityRequest, a DensitySpec, or a density file ("type": ...).
                                nlohmann::json j = nlohmann::json::parse(req.body, nullptr, false);
                                if (!j.is_object() || !j.contains("density"))
                                  return Reply(env.backend.CreateDensityFromFile(rc, req.body));
                                v1::CreateDensityRequest request;
                                if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
                                return Reply(env.backend.CreateDensity(rc, request));
                              },
                              {}));
  routes->push_back(JsonRoute(env, "GET", "/v1/densities", "ListDensities",
                              [&env](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                                absl::StatusOr<v1::ListRequest> list = ListRequestOf(req);
                                if (!list.ok()) return list.status();
                                return Reply(env.backend.ListDensities(rc, *list));
                              }));
  routes->push_back(JsonRoute(env, "GET", "/v1/densities/{}", "GetDensity", [&env](const Req& req, const Ctx& rc) {
    return Reply(env.backend.GetDensity(rc, req.path_params[0]));
  }));
  routes->push_back(JsonRoute(
      env, "DELETE", "/v1/densities/{}", "DeleteDensity",
      [&env](const Req& req, const Ctx& rc) { return Reply(env.backend.DeleteDensity(rc, req.path_params[0])); }));
}

}  // namespace covplan::rest
