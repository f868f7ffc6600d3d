// The REST route table, one part per resource (a file each): regions and their maps, densities,
// plans, sessions and their event streams, the probes and metrics, the web view.
//
//   std::vector<HttpRoute> routes;
//   rest::AddRegionRoutes(env, &routes);
#ifndef COVPLAN_SERVER_REST_ROUTES_H_
#define COVPLAN_SERVER_REST_ROUTES_H_

#include <memory>
#include <vector>

#include "covplan/server/http_server.h"
#include "rest/rest_env.h"

namespace covplan::rest {

// /v1/regions, /v1/regions/{id}, .../map, .../mesh, .../points.
void AddRegionRoutes(Env& env, std::vector<HttpRoute>* routes);
// /v1/densities, /v1/densities/{id}.
void AddDensityRoutes(Env& env, std::vector<HttpRoute>* routes);
// /v1/plans.
void AddPlanRoutes(Env& env, std::vector<HttpRoute>* routes);
// /v1/sessions, /v1/sessions/{id}, .../reports, .../events.
void AddSessionRoutes(Env& env, std::vector<HttpRoute>* routes);
// /healthz, /readyz, /metrics: answered on the event loop (or without a key), never queued.
void AddProbeRoutes(Env& env, std::vector<HttpRoute>* routes);
// The web view's files under /ui/, and / and /ui redirected there.
void AddWebRoutes(std::vector<HttpRoute>* routes);

// GET /v1/sessions/{id}/events: a session's frames as Server-Sent Events (the stream's source, or
// null with *head the error).
std::shared_ptr<HttpEventSource> SessionEvents(Env& env, HttpRequest& req, HttpResponse* head);

}  // namespace covplan::rest

#endif  // COVPLAN_SERVER_REST_ROUTES_H_
