// covplan-server assembled: the store, the map cache, the backend, the sessions, the gRPC
// services (with health checking and reflection) and the REST port, started and drained as one.
// Tests start it in-process on port 0 and read the ports back.
//
//   absl::StatusOr<std::unique_ptr<CovplanServer>> server = CovplanServer::Start(config);
//   std::cout << "gRPC on " << (*server)->grpc_address() << "\n";
//   (*server)->Drain();
#ifndef COVPLAN_SERVER_SERVER_H_
#define COVPLAN_SERVER_SERVER_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "covplan/server/config.h"
#include "covplan/server/metrics.h"

namespace covplan {

class Backend;
class SessionManager;
class MapCache;

class CovplanServer {
 public:
  static absl::StatusOr<std::unique_ptr<CovplanServer>> Start(const ServerConfig& config);
  ~CovplanServer();  // drains when still running

  // SIGTERM's work: health NOT_SERVING, every stream finished with UNAVAILABLE, then the gRPC
  // server shut down with config.drain_seconds for calls in flight. Idempotent.
  void Drain();
  // The ports open first; the example region (--load-region) and the stored sessions are loaded
  // behind them, and health (gRPC and /readyz) says SERVING once that is done.
  bool ready() const;
  // Waits until ready (or `seconds` pass); returns ready().
  bool WaitUntilReady(double seconds);

  int grpc_port() const;
  int http_port() const;
  int http_connections() const;      // REST connections open now (0 when REST is off)
  std::string grpc_address() const;  // host:port
  Metrics& metrics();
  Backend& backend();
  SessionManager& sessions();
  MapCache& cache();

 private:
  struct Impl;
  explicit CovplanServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_SERVER_H_
