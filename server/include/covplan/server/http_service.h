// The REST/JSON face of the server on its own port: the same messages as gRPC in the protobuf
// JSON mapping, Server-Sent Events for session frames, /healthz and /metrics (Prometheus text).
// Errors use ErrorJson's stable body. Connections live on HttpServer's event loop (an SSE stream
// or a slow client holds no thread); store reads and writes run on the service's own handler
// threads (--http-threads, shared with gRPC's light calls), map builds, plans and session starts
// on the server's workers (shared with gRPC's heavy calls); the probes answer on the event loop.
//
//   HttpService http(backend, sessions, metrics, config, workers, light, keys, nullptr);
//   absl::StatusOr<int> port = http.Start();   // serves on its own thread
//   http.Stop();
#ifndef COVPLAN_SERVER_HTTP_SERVICE_H_
#define COVPLAN_SERVER_HTTP_SERVICE_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>

#include "absl/status/statusor.h"
#include "covplan/server/api_keys.h"
#include "covplan/server/backend.h"
#include "covplan/server/config.h"
#include "covplan/server/metrics.h"
#include "covplan/server/session_manager.h"
#include "covplan/server/thread_pool.h"
#include "covplan/server/tls_files.h"
#include "covplan/sync/byte_budget.h"

namespace covplan {

class HttpService {
 public:
  // All must outlive the service; `workers` runs the heavy routes (IsHeavyMethod), `light` the
  // others. `tls` (null: plaintext) is HTTPS's certificate, key and client CA, read while
  // constructing. `buffered` (may be null) bounds the request bodies held at once.
  HttpService(Backend& backend, SessionManager& sessions, Metrics& metrics, const ServerConfig& config,
              ThreadPool& workers, ThreadPool& light, ApiKeys* keys, const TlsFiles* tls,
              std::shared_ptr<ByteBudget> buffered);
  ~HttpService();
  // Binds config.host:config.http_port (0: any free port) and serves; returns the port.
  absl::StatusOr<int> Start();
  // /healthz answers 503 from now on; open event streams end with their sessions (Stop ends
  // the rest).
  void SetDraining();
  // /readyz answers 200 from now on (until draining).
  void SetReady();
  void Stop();
  int connections() const;
  int64_t descriptor_refusals() const;  // HttpServer::descriptor_refusals

 private:
  void CloseStreams();  // ends every open event stream
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_HTTP_SERVICE_H_
