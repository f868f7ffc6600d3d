#include "covplan/server/http_service.h"

#include <algorithm>
#include <set>
#include <utility>

#include "covplan/server/errors.h"
#include "covplan/server/http_server.h"
#include "covplan/sync/mutex.h"
#include "rest/browser_guard.h"
#include "rest/json_route.h"
#include "rest/rest_env.h"
#include "rest/routes.h"

namespace covplan {

// The routes, a file per resource under rest/ with the route shape and the event streams they
// share; the service holds their environment, its handler threads and the HTTP server.
struct HttpService::Impl {
  Impl(Backend& b, SessionManager& s, Metrics& m, const ServerConfig& c, ThreadPool& w, ThreadPool& l, ApiKeys* k)
      : env(b, s, m, c, k), workers(w), light(l), opens(2, std::max(1, c.max_streams)) {}

  std::vector<HttpRoute> Routes() {
    std::vector<HttpRoute> routes;
    rest::AddRegionRoutes(env, &routes);
    rest::AddDensityRoutes(env, &routes);
    rest::AddPlanRoutes(env, &routes);
    rest::AddSessionRoutes(env, &routes);
    rest::AddProbeRoutes(env, &routes);
    rest::AddWebRoutes(&routes);
    // Without keys, pages of other sites are refused on every route, probes and pages included.
    for (HttpRoute& route : routes) route.admit = rest::GuardBrowsers(env, std::move(route.admit));
    return routes;
  }

  rest::Env env;
  ThreadPool& workers;  // heavy routes: map builds, plans, sessions' starts (shared with gRPC)
  ThreadPool& light;    // every other handler: store reads and writes (shared with gRPC)
  ThreadPool opens;     // event streams' opening (a store read for a session not here), by the stream limit
  std::unique_ptr<HttpServer> server;
};

HttpService::HttpService(Backend& backend, SessionManager& sessions, Metrics& metrics, const ServerConfig& config,
                         ThreadPool& workers, ThreadPool& light, ApiKeys* keys, const TlsFiles* tls,
                         std::shared_ptr<ByteBudget> buffered)
    : impl_(std::make_unique<Impl>(backend, sessions, metrics, config, workers, light, keys)) {
  HttpServerOptions o;
  o.host = config.host;
  o.port = config.http_port;
  o.io_threads = config.http_io_threads;
  o.max_connections = config.max_http_connections;
  o.header_timeout_s = config.http_header_timeout_s;
  o.body_timeout_s = config.http_body_timeout_s;
  o.max_body_bytes = static_cast<size_t>(config.max_message_mb) << 20;
  o.body_budget = std::move(buffered);
  o.out_of_descriptors_body =
      ErrorJson(absl::UnavailableError("server busy: out of descriptors; retry with backoff"), "", 503);
  if (tls) {
    o.tls_cert_pem = tls->cert_chain;
    o.tls_key_pem = tls->key;
    o.tls_client_ca_pem = tls->client_ca;
  }
  Impl* impl = impl_.get();
  impl_->server = std::make_unique<HttpServer>(
      o, impl_->Routes(), [impl](std::function<void()> task) { return impl->light.TrySubmit(std::move(task)); },
      [impl](std::function<void()> task) { return impl->workers.TrySubmit(std::move(task)); },
      [impl](std::function<void()> task) { return impl->opens.TrySubmit(std::move(task)); },
      [impl](int status, const std::string& message) { return rest::RenderError(impl->env, status, message); });
}

HttpService::~HttpService() { Stop(); }

absl::StatusOr<int> HttpService::Start() { return impl_->server->Start(); }

void HttpService::SetDraining() {
  // Open event streams go on: each ends with its session's stop, which on a shared store comes
  // once another server runs the session (SessionManager::HandOver), so a watcher sees no gap.
  impl_->env.draining = true;
}

void HttpService::CloseStreams() {
  std::set<std::shared_ptr<rest::SseSink>> open;
  {
    MutexLock lock(&impl_->env.sinks_mu);
    open = impl_->env.sinks;
  }
  for (const auto& sink : open) sink->Close(absl::UnavailableError("server is shutting down"));
}

int HttpService::connections() const { return impl_->server ? impl_->server->connections() : 0; }

int64_t HttpService::descriptor_refusals() const { return impl_->server ? impl_->server->descriptor_refusals() : 0; }

void HttpService::SetReady() { impl_->env.ready = true; }

void HttpService::Stop() {
  if (!impl_->server) return;
  SetDraining();
  CloseStreams();
  impl_->server->Stop();
}

}  // namespace covplan
