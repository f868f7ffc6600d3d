#include "rest/routes.h"

#include <string>

#include "absl/strings/str_cat.h"
#include "rest/json_route.h"

namespace covplan::rest {

void AddProbeRoutes(Env& env, std::vector<HttpRoute>* routes) {
  // Liveness: the process serves. Readiness (/readyz): the startup work behind the open ports is
  // done (the example region mapped, the stored sessions resumed) and the server is not draining.
  // Both answer on the event loop, so a pool full of slow work does not fail the probes.
  routes->push_back(InlineRoute("GET", "/healthz", [&env](HttpRequest&) {
    const bool serving = !env.draining.load();
    return JsonResponse(serving ? 200 : 503,
                        absl::StrCat(R"({"status":")", serving ? "SERVING" : "NOT_SERVING", R"(","ready":)",
                                     serving && env.ready.load() ? "true" : "false", "}"));
  }));
  // On a shared store, readiness also needs the database (the last lease renewal reached it): a
  // replica that cannot store anything takes no traffic, while the others serve.
  routes->push_back(InlineRoute("GET", "/readyz", [&env](HttpRequest&) {
    const char* status = env.draining.load()               ? "NOT_SERVING"
                         : !env.ready.load()               ? "STARTING"
                         : !env.sessions.store_reachable() ? "STORE_UNAVAILABLE"
                                                           : "SERVING";
    return JsonResponse(std::string(status) == "SERVING" ? 200 : 503, absl::StrCat(R"({"status":")", status, R"("})"));
  }));
  HttpRoute metrics_route;
  metrics_route.method = "GET";
  metrics_route.pattern = "/metrics";
  metrics_route.handle = [&env](HttpRequest&) {
    HttpResponse res;
    res.content_type = "text/plain; version=0.0.4";
    res.body = env.metrics.Render();
    return res;
  };
  routes->push_back(std::move(metrics_route));
}

}  // namespace covplan::rest
