// The REST/JSON face of the server on its own port: the same messages as gRPC in the protobuf
// JSON mapping, Server-Sent Events for session frames, /healthz and /metrics (Prometheus text).
// Errors use ErrorJson's stable body. Handlers run on cpp-httplib's thread pool, where blocking
// is allowed (an SSE stream holds one thread while it is open).
//
//   HttpService http(backend, sessions, metrics, config);
//   absl::StatusOr<int> port = http.Start();   // serves on its own thread
//   http.Stop();
#ifndef COVPLAN_SERVER_HTTP_SERVICE_H_
#define COVPLAN_SERVER_HTTP_SERVICE_H_

#include <atomic>
#include <memory>
#include <thread>

#include "absl/status/statusor.h"
#include "covplan/server/backend.h"
#include "covplan/server/config.h"
#include "covplan/server/metrics.h"
#include "covplan/server/session_manager.h"

namespace covplan {

class HttpService {
 public:
  HttpService(Backend& backend, SessionManager& sessions, Metrics& metrics, const ServerConfig& config);
  ~HttpService();
  // Binds config.host:config.http_port (0: any free port) and serves; returns the port.
  absl::StatusOr<int> Start();
  // /healthz answers 503 from now on; open event streams end.
  void SetDraining();
  // /readyz answers 200 from now on (until draining).
  void SetReady();
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_HTTP_SERVICE_H_
