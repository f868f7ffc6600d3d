#include "covplan/server/server.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <optional>
#include <sstream>
#include <thread>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/server.h>
#include <grpcpp/server_builder.h>

#include "absl/strings/str_cat.h"
#include "covplan/server/api_keys.h"
#include "covplan/server/backend.h"
#include "covplan/server/descriptor_limit.h"
#include "covplan/server/grpc_services.h"
#include "covplan/server/http_service.h"
#include "covplan/server/map_cache.h"
#include "covplan/server/redis_bus.h"
#include "covplan/server/reflection_v1.h"
#include "covplan/server/session_manager.h"
#include "covplan/server/store.h"
#include "covplan/server/thread_pool.h"
#include "covplan/server/tls_files.h"
#include "covplan/sync/byte_budget.h"
#include "covplan/sync/mutex.h"
#include "spdlog/spdlog.h"

namespace covplan {

struct CovplanServer::Impl {
  ServerConfig config;
  Metrics metrics;
  std::unique_ptr<Store> store;
  std::unique_ptr<RedisBus> bus;  // --redis; outlives the sessions that publish on it
  std::unique_ptr<MapCache> cache;
  std::unique_ptr<Backend> backend;
  std::unique_ptr<SessionManager> sessions;
  std::unique_ptr<ThreadPool> pool;   // heavy work of both transports (IsHeavyMethod): --workers
  std::unique_ptr<ThreadPool> light;  // every other call of both transports: --http-threads
  std::unique_ptr<GrpcServices> grpc_services;
  std::unique_ptr<ReflectionV1Service> reflection_v1;
  std::unique_ptr<grpc::Server> grpc_server;
  std::unique_ptr<HttpService> http;
  std::shared_ptr<ApiKeys> keys;         // null: no keys
  std::shared_ptr<ByteBudget> buffered;  // request bodies and upload parts held at once
  int grpc_port = 0;
  int http_port = -1;
  bool drained = false;
  std::thread startup;  // --load-region and the sessions' restore, behind the open ports
  std::atomic<bool> stopping{false};
  Mutex ready_mu;
  bool ready ABSL_GUARDED_BY(ready_mu) = false;
};

namespace {

// Keepalive for robots on Wi-Fi: pings find a dead link in about 30 s, clients may ping every
// 10 s even without calls (a fleet keeps its channel warm), and a roaming gap shorter than the
// timeout does not drop the connection.
void SetTransportOptions(grpc::ServerBuilder& builder, const ServerConfig& c) {
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 20000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 10000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10000);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, 4096);
  builder.SetMaxReceiveMessageSize(c.max_message_mb << 20);
  builder.SetMaxSendMessageSize(64 << 20);
}

// gRPC's TLS from the checked PEM texts (the same as HTTPS's); with --tls-client-ca, client
// certificates it signed are required.
std::shared_ptr<grpc::ServerCredentials> TlsCredentials(const TlsFiles& tls) {
  grpc::SslServerCredentialsOptions options;
  options.pem_key_cert_pairs.push_back({tls.key, tls.cert_chain});
  if (!tls.client_ca.empty()) {
    options.pem_root_certs = tls.client_ca;
    options.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(options);
}

void LoadExampleRegion(Backend& backend, const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    spdlog::error("--load-region: cannot read {}", path);
    return;
  }
  std::stringstream text;
  text << in.rdbuf();
  v1::CreateRegionRequest request;
  request.set_geojson(text.str());
  RequestContext ctx{"load-region"};
  absl::StatusOr<v1::Region> region = backend.CreateRegion(ctx, request);
  if (!region.ok()) {
    spdlog::error("--load-region {}: {}", path, std::string(region.status().message()));
    return;
  }
  absl::StatusOr<Backend::RegionMap> map = backend.LoadMap(ctx, region->id(), 0);
  if (!map.ok()) {
    spdlog::error("--load-region {}: {}", path, std::string(map.status().message()));
    return;
  }
  spdlog::info("example region {} loaded from {}: L* = {:.6f}", region->id(), path, map->map->modulus());
}

}  // namespace

CovplanServer::CovplanServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
CovplanServer::~CovplanServer() { Drain(); }

absl::StatusOr<std::unique_ptr<CovplanServer>> CovplanServer::Start(const ServerConfig& config) {
  if (absl::Status s = ValidateServerConfig(config); !s.ok()) return s;
  auto impl = std::make_unique<Impl>();
  impl->config = config;
  const ServerConfig& c = impl->config;
  if (!c.api_keys.empty()) {
    absl::StatusOr<std::shared_ptr<ApiKeys>> keys = ApiKeys::Load(c.api_keys);
    if (!keys.ok()) return keys.status();
    impl->keys = std::move(*keys);
    spdlog::info("API keys: {} from {}", impl->keys->size(), c.api_keys);
  } else {
    spdlog::warn("no API keys (--api-keys): every caller is trusted as the default tenant's admin; {}",
                 c.insecure ? absl::StrCat("--insecure: serving ", c.host, " to anyone who reaches it")
                            : absl::StrCat("serving loopback ", c.host, " only"));
  }
  std::shared_ptr<grpc::ServerCredentials> credentials = grpc::InsecureServerCredentials();
  std::optional<TlsFiles> tls;
  if (!c.tls_cert.empty()) {
    absl::StatusOr<TlsFiles> files = LoadTlsFiles(c, std::chrono::system_clock::now());
    if (!files.ok()) return files.status();
    tls = std::move(*files);
    credentials = TlsCredentials(*tls);
  } else if (impl->keys && !IsLoopbackHost(c.host)) {
    spdlog::warn(
        "--api-keys without --tls-cert on {}: clients' bearer keys cross the network in plaintext, for "
        "anyone on the path to read and replay; give --tls-cert and --tls-key, or serve behind a TLS proxy",
        c.host);
  }
  absl::StatusOr<std::unique_ptr<Store>> store = Store::Open(c.store.empty() ? c.data_dir : c.store);
  if (!store.ok()) return store.status();
  impl->store = std::move(*store);
  impl->cache = std::make_unique<MapCache>(static_cast<size_t>(c.cache_mb) << 20);
  impl->pool = std::make_unique<ThreadPool>(c.workers, c.max_inflight);
  impl->buffered = std::make_shared<ByteBudget>(static_cast<size_t>(c.max_buffered_mb) << 20);
  impl->light = std::make_unique<ThreadPool>(c.http_threads, std::max(c.http_threads, c.max_inflight));
  impl->backend = std::make_unique<Backend>(*impl->store, *impl->cache, impl->metrics, c, impl->pool.get());
  if (impl->keys) {
    for (const auto& [tenant, q] : impl->keys->quotas()) {
      const TenantQuota defaults = impl->backend->quotas().QuotaOf(tenant);
      impl->backend->quotas().Set(tenant, {q.sessions.value_or(defaults.sessions), q.streams.value_or(defaults.streams),
                                           q.plans.value_or(defaults.plans)});
    }
  }
  if (!c.redis.empty()) {
    absl::StatusOr<std::unique_ptr<RedisBus>> bus = RedisBus::Connect(c.redis);
    if (!bus.ok()) return bus.status();
    impl->bus = std::move(*bus);
  }
  impl->sessions = std::make_unique<SessionManager>(*impl->backend, *impl->store, impl->metrics, c, impl->bus.get());
  // Before any port opens: a call for a stored session is UNAVAILABLE until the restore has run.
  if (c.restore_sessions) impl->sessions->MarkRestoring(true);

  MapCache* cache = impl->cache.get();
  SessionManager* sessions = impl->sessions.get();
  impl->metrics.AddGauge("covplan_cache_hits_total", "Map cache hits.", "counter",
                         [cache] { return static_cast<double>(cache->stats().hits); });
  impl->metrics.AddGauge("covplan_cache_misses_total", "Map cache misses.", "counter",
                         [cache] { return static_cast<double>(cache->stats().misses); });
  impl->metrics.AddGauge("covplan_cache_evictions_total", "Maps evicted for the budget.", "counter",
                         [cache] { return static_cast<double>(cache->stats().evictions); });
  impl->metrics.AddGauge("covplan_cache_bytes", "Estimated bytes of cached maps.", "gauge",
                         [cache] { return static_cast<double>(cache->stats().bytes); });
  impl->metrics.AddGauge("covplan_cache_entries", "Cached maps.", "gauge",
                         [cache] { return static_cast<double>(cache->stats().entries); });
  impl->metrics.AddGauge("covplan_sessions", "Live sessions.", "gauge",
                         [sessions] { return static_cast<double>(sessions->active()); });
  if (RedisBus* bus = impl->bus.get()) {
    impl->metrics.AddGauge("covplan_relay_connected", "1 while both Redis connections of the relay are up.", "gauge",
                           [bus] { return bus->connected() ? 1.0 : 0.0; });
    impl->metrics.AddGauge("covplan_relay_dropped_total", "Messages for Redis dropped (queue full, connection lost).",
                           "counter", [bus] { return static_cast<double>(bus->dropped()); });
  }

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(absl::StrCat(c.host, ":", c.grpc_port), credentials, &impl->grpc_port);
  SetTransportOptions(builder, c);
  impl->grpc_services = std::make_unique<GrpcServices>(*impl->backend, *impl->sessions, *impl->pool, *impl->light,
                                                       impl->metrics, impl->keys.get(), impl->buffered.get());
  impl->grpc_services->Register(builder);
  GrpcServices* services = impl->grpc_services.get();
  impl->metrics.AddGauge("covplan_uploads_open", "gRPC upload streams open.", "gauge",
                         [services] { return static_cast<double>(services->uploads_open()); });
  ByteBudget* buffered = impl->buffered.get();
  impl->metrics.AddGauge("covplan_buffered_bytes", "Request bodies and upload parts held, bytes.", "gauge",
                         [buffered] { return static_cast<double>(buffered->used()); });
  impl->reflection_v1 = std::make_unique<ReflectionV1Service>(std::vector<std::string>{
      "covplan.v1.Regions", "covplan.v1.Densities", "covplan.v1.Plans", "covplan.v1.Sessions", "grpc.health.v1.Health",
      "grpc.reflection.v1alpha.ServerReflection", "grpc.reflection.v1.ServerReflection"});
  builder.RegisterService(impl->reflection_v1.get());
  // Everything above is built before gRPC starts and reaches the workers through it: gRPC's
  // threads queue the calls on the pool. That start is invisible to ThreadSanitizer (Debian's
  // gRPC is not built with it), the pool's lock is not: taking it once here orders the
  // construction before every queued call for TSan too (without it, 4 of 25 runs of
  // SharedStoreTest reported the first reads of Backend and the services as races).
  (void)impl->pool->pending();
  (void)impl->light->pending();
  impl->grpc_server = builder.BuildAndStart();
  if (!impl->grpc_server || impl->grpc_port == 0) {
    return absl::UnavailableError(absl::StrCat("--grpc-port: cannot listen on ", c.host, ":", c.grpc_port));
  }
  // Health per service too ("covplan.v1.Sessions", ...): every one NOT_SERVING until the startup
  // work is done, then all SERVING together, and NOT_SERVING again from the drain on.
  for (const char* service :
       {"covplan.v1.Regions", "covplan.v1.Densities", "covplan.v1.Plans", "covplan.v1.Sessions"}) {
    impl->grpc_server->GetHealthCheckService()->SetServingStatus(service, false);
  }
  impl->grpc_server->GetHealthCheckService()->SetServingStatus(false);  // until the startup work is done

  if (c.http_port >= 0) {
    // Before the service copies the cap: the cap, not the kernel, must refuse connections.
    const DescriptorFit fit = FitDescriptorLimit(c.max_http_connections);
    if (fit.max_connections < c.max_http_connections) {
      spdlog::warn("{}", fit.message);
    } else if (!fit.message.empty()) {
      spdlog::info("{}", fit.message);
    }
    impl->config.max_http_connections = fit.max_connections;
    impl->http = std::make_unique<HttpService>(*impl->backend, *impl->sessions, impl->metrics, c, *impl->pool,
                                               *impl->light, impl->keys.get(), tls ? &*tls : nullptr, impl->buffered);
    absl::StatusOr<int> port = impl->http->Start();
    if (!port.ok()) {
      impl->grpc_server->Shutdown();
      return port.status();
    }
    impl->http_port = *port;
    HttpService* http = impl->http.get();
    impl->metrics.AddGauge("covplan_http_descriptor_refusals_total",
                           "REST connections answered 503 and closed for want of a descriptor.", "counter",
                           [http] { return static_cast<double>(http->descriptor_refusals()); });
  }
  spdlog::info("covplan-server: gRPC{} on {}:{}, REST on http{}://{}:{}, store {}{}",
               c.tls_cert.empty() ? "" : " (TLS)", c.host, impl->grpc_port, c.tls_cert.empty() ? "" : "s", c.host,
               impl->http_port, impl->store->Describe(),
               impl->bus ? absl::StrCat(", relay redis ", impl->bus->address()) : "");
  Impl* s = impl.get();
  s->startup = std::thread([s] {
    try {
      if (!s->config.load_region.empty()) LoadExampleRegion(*s->backend, s->config.load_region);
      if (s->config.restore_sessions) {
        const int restored = s->sessions->RestoreAll([s] { return s->stopping.load(); });
        if (restored > 0) spdlog::info("{} stored sessions resumed", restored);
      }
      if (!s->stopping.load()) s->sessions->StartLeases(s->config.restore_sessions);
    } catch (const std::exception& e) {
      spdlog::error("startup: {}", e.what());
    }
    s->sessions->MarkRestoring(false);  // also where the restore never ran (an error above)
    if (s->stopping.load()) return;
    s->grpc_server->GetHealthCheckService()->SetServingStatus(true);
    if (s->http) s->http->SetReady();
    {
      MutexLock lock(&s->ready_mu);
      s->ready = true;
    }
    spdlog::info("ready");
  });
  return std::unique_ptr<CovplanServer>(new CovplanServer(std::move(impl)));
}

void CovplanServer::Drain() {
  Impl& s = *impl_;
  if (s.drained) return;
  s.drained = true;
  spdlog::info("draining: health NOT_SERVING, finishing streams, {} s for calls in flight", s.config.drain_seconds);
  s.stopping = true;
  s.grpc_server->GetHealthCheckService()->SetServingStatus(false);
  if (s.http) s.http->SetDraining();
  if (s.startup.joinable()) s.startup.join();  // a restore in progress stops between sessions
  s.sessions->Shutdown(absl::UnavailableError("server is shutting down"));
  const auto deadline =
      std::chrono::system_clock::now() + std::chrono::milliseconds(static_cast<int64_t>(s.config.drain_seconds * 1000));
  s.grpc_server->Shutdown(deadline);
  if (s.http) s.http->Stop();
  s.pool.reset();  // finishes queued work (its calls are already cancelled by Shutdown)
  s.light.reset();
  s.grpc_server->Wait();
  spdlog::info("drained");
}

bool CovplanServer::ready() const {
  MutexLock lock(&impl_->ready_mu);
  return impl_->ready;
}

bool CovplanServer::WaitUntilReady(double seconds) {
  MutexLock lock(&impl_->ready_mu);
  impl_->ready_mu.AwaitFor([this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(impl_->ready_mu) { return impl_->ready; },
                           std::chrono::duration<double>(seconds));
  return impl_->ready;
}

int CovplanServer::grpc_port() const { return impl_->grpc_port; }
int CovplanServer::http_port() const { return impl_->http_port; }
int CovplanServer::http_connections() const { return impl_->http ? impl_->http->connections() : 0; }
std::string CovplanServer::grpc_address() const { return absl::StrCat(impl_->config.host, ":", impl_->grpc_port); }
Metrics& CovplanServer::metrics() { return impl_->metrics; }
Backend& CovplanServer::backend() { return *impl_->backend; }
SessionManager& CovplanServer::sessions() { return *impl_->sessions; }
MapCache& CovplanServer::cache() { return *impl_->cache; }

}  // namespace covplan
