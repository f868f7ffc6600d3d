#include "rest/routes.h"

#include <cstdio>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "covplan/server/untrusted_text.h"
#include "rest/json_route.h"
#include "rest/request_params.h"

namespace covplan::rest {
namespace {

// GET /v1/regions/{id}/map and .../mesh: the region, ?target_vertices= and ?robot_radius=.
absl::StatusOr<v1::GetMapRequest> MapRequestOf(const HttpRequest& req) {
  v1::GetMapRequest request;
  request.set_region_id(req.path_params[0]);
  absl::StatusOr<int> vertices = IntParam(req, "target_vertices");
  if (!vertices.ok()) return vertices.status();
  request.set_target_vertices(*vertices);
  absl::StatusOr<double> radius = NumberParam(req, "robot_radius");
  if (!radius.ok()) return radius.status();
  request.set_robot_radius(*radius);
  return request;
}

}  // namespace

void AddRegionRoutes(Env& env, std::vector<HttpRoute>* routes) {
  using Req = HttpRequest;
  using Ctx = RequestContext;
  routes->push_back(JsonRoute(
      env, "POST", "/v1/regions", "CreateRegion",
      [&env](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
        // The body is GeoJSON, or a CreateRegionRequest ({"geojson": ...} or {"rings": ...}).
        v1::CreateRegionRequest request;
        nlohmann::json j = nlohmann::json::parse(req.body, nullptr, false);
        if (j.is_object() && (j.contains("geojson") || j.contains("rings"))) {
          if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
        } else {
          request.set_geojson(req.body);
        }
        if (Param(req, "build_map") == "true") request.set_build_map(true);
        // The frame may come as query parameters with a bare GeoJSON body:
        // ?crs=EPSG:4326&origin=lon,lat&rotation_deg=..
        if (HasParam(req, "crs")) request.mutable_frame()->set_crs(Param(req, "crs"));
        if (HasParam(req, "rotation_deg")) {
          char* end = nullptr;
          const std::string v = Param(req, "rotation_deg");
          const double rot = std::strtod(v.c_str(), &end);
          if (v.empty() || *end)
            return absl::InvalidArgumentError(absl::StrCat("rotation_deg: not a number: \"", LogSafe(v, 64), "\""));
          request.mutable_frame()->set_rotation_deg(rot);
        }
        if (HasParam(req, "origin")) {
          const std::string v = Param(req, "origin");
          double x = 0, y = 0;
          char tail = 0;
          if (std::sscanf(v.c_str(), "%lf,%lf%c", &x, &y, &tail) != 2) {
            return absl::InvalidArgumentError(absl::StrCat("origin: must be X,Y, got \"", LogSafe(v, 64), "\""));
          }
          request.mutable_frame()->mutable_origin()->set_x(x);
          request.mutable_frame()->mutable_origin()->set_y(y);
        }
        return Reply(env.backend.CreateRegion(rc, request));
      },
      {}));
  routes->push_back(JsonRoute(env, "GET", "/v1/regions", "ListRegions",
                              [&env](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                                absl::StatusOr<v1::ListRequest> list = ListRequestOf(req);
                                if (!list.ok()) return list.status();
                                return Reply(env.backend.ListRegions(rc, *list));
                              }));
  routes->push_back(JsonRoute(env, "GET", "/v1/regions/{}", "GetRegion", [&env](const Req& req, const Ctx& rc) {
    return Reply(env.backend.GetRegion(rc, req.path_params[0]));
  }));
  routes->push_back(JsonRoute(env, "DELETE", "/v1/regions/{}", "DeleteRegion",
                              [&env](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                                const std::string force = Param(req, "force");
                                if (!force.empty() && force != "true" && force != "false") {
                                  return absl::InvalidArgumentError(
                                      absl::StrCat("force: must be true or false, got \"", LogSafe(force, 64), "\""));
                                }
                                return Reply(env.sessions.DeleteRegion(rc, req.path_params[0], force == "true"));
                              }));
  routes->push_back(JsonRoute(env, "GET", "/v1/regions/{}/map", "GetMap",
                              [&env](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                                absl::StatusOr<v1::GetMapRequest> request = MapRequestOf(req);
                                if (!request.ok()) return request.status();
                                return Reply(env.backend.GetMap(rc, *request));
                              },
                              {"region_id"}));
  routes->push_back(JsonRoute(env, "GET", "/v1/regions/{}/mesh", "GetMapMesh",
                              [&env](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                                absl::StatusOr<v1::GetMapRequest> request = MapRequestOf(req);
                                if (!request.ok()) return request.status();
                                return Reply(env.backend.GetMapMesh(rc, *request));
                              },
                              {"region_id"}));
  routes->push_back(JsonRoute(env, "POST", "/v1/regions/{}/points", "MapPoints",
                              [&env](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                                v1::MapPointsRequest request;
                                if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
                                request.set_region_id(req.path_params[0]);
                                return Reply(env.backend.MapPoints(rc, request));
                              },
                              {"region_id"}));
}

}  // namespace covplan::rest
