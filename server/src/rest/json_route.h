// The REST routes' common shape: a JSON route (its request id, the UTF-8 checks, the in-flight
// limit, the caller's key, the error body, metrics and logs), a route answered on the event loop,
// and a handler's result as a JSON body.
//
//   routes->push_back(rest::JsonRoute(env, "GET", "/v1/regions/{}", "GetRegion",
//       [&env](const HttpRequest& req, const RequestContext& rc) { return Reply(env.backend.GetRegion(rc,
//       req.path_params[0])); }));
#ifndef COVPLAN_SERVER_REST_JSON_ROUTE_H_
#define COVPLAN_SERVER_REST_JSON_ROUTE_H_

#include <functional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "covplan/api/convert.h"
#include "covplan/server/http_server.h"
#include "covplan/server/request_context.h"
#include "rest/rest_env.h"

namespace covplan::rest {

using Handler = std::function<absl::StatusOr<std::string>(const HttpRequest&, const RequestContext&)>;

// A JSON route: request id, UTF-8 checks, the in-flight limit, the error body, metrics and logs.
// param_names name the pattern's {} segments in errors. `method` (the API's name) decides the
// executor: the workers for a heavy one (IsHeavyMethod), the light pool otherwise.
HttpRoute JsonRoute(Env& env, const char* http_method, const char* pattern, const char* method, Handler handler,
                    std::vector<std::string> param_names = {"id"});

// A route answered on the event loop itself; `fn` must not block.
HttpRoute InlineRoute(const char* http_method, const char* pattern, std::function<HttpResponse(HttpRequest&)> fn);

// A handler's result as the response body: the message in the JSON mapping, "{}" for an OK
// status, or the error (which the route turns into its body).
template <typename T>
absl::StatusOr<std::string> Reply(const absl::StatusOr<T>& result) {
  if (!result.ok()) return result.status();
  return MessageToJson(*result);
}
absl::StatusOr<std::string> Reply(const absl::Status& status);

// A response with a JSON body.
HttpResponse JsonResponse(int status, std::string body);

// The response for a request no route took (400, 404, 413, ...), counted and logged.
HttpResponse RenderError(Env& env, int http_status, const std::string& message);

}  // namespace covplan::rest

#endif  // COVPLAN_SERVER_REST_JSON_ROUTE_H_
