// covplan-server's configuration: what every layer of the server reads (limits, ports, the store),
// and its check. The binary fills it from flags and environment variables (server_flags.h); tests
// and embedders fill it in code.
//
//   ServerConfig config;
//   config.grpc_port = 0;
//   if (absl::Status s = ValidateServerConfig(config); !s.ok()) ...
#ifndef COVPLAN_SERVER_CONFIG_H_
#define COVPLAN_SERVER_CONFIG_H_

#include <cstdint>
#include <functional>
#include <string>

#include "absl/status/statusor.h"

namespace covplan {

struct ServerConfig {
  std::string host = "127.0.0.1";         // listen address of both ports
  int grpc_port = 50051;                  // 0 picks a free port
  int http_port = 8080;                   // 0 picks a free port; -1 turns REST off
  std::string data_dir = "covplan-data";  // the embedded store's directory (when `store` is empty)
  std::string store;                      // a postgresql:// URL: the store several servers share
  std::string redis;                      // host:port: relays sessions between those servers
  int cache_mb = 1024;                    // map cache budget
  int max_sessions = 64;
  int max_streams = 4096;  // watch + drive + SSE streams
  int max_inflight = 64;   // unary requests being served at once
  // Each tenant's default quotas with API keys (tenant_quotas.h; a key line may set its own).
  int tenant_max_sessions = 16;
  int tenant_max_streams = 1024;
  int tenant_max_plans = 2;
  int max_message_mb = 16;            // request size, gRPC and HTTP
  int max_buffered_mb = 256;          // request bodies and upload parts held at once, both ports
  int max_uploads = 8;                // gRPC upload streams open at once
  int64_t max_raster_cells = 262144;  // a raster density's width x height (512 x 512)
  int max_mass_elements = 1000000;    // a plan's or session's density elements: its model's memory
  int workers = 4;                    // threads for map builds and plans
  int http_threads = 8;               // light calls' threads, both transports (store reads and writes)
  double http_deadline_s = 600;       // a REST call's deadline (the CLI's for gRPC); less on request
  int http_io_threads = 2;            // REST event-loop threads (every connection and SSE stream)
  int max_http_connections = 20000;   // REST connections open at once; beyond: 503
  double http_header_timeout_s = 15;  // a request's header, from the connection's last answer
  double http_body_timeout_s = 60;    // a request's body, from the end of its header
  std::string tls_cert;               // PEM certificate chain: TLS on both ports (with tls_key)
  std::string tls_key;                // PEM private key
  std::string tls_client_ca;          // PEM CA: clients must present a certificate it signed
  std::string api_keys;               // the API keys file (api_keys.h); empty: no keys, loopback only
  bool insecure = false;              // allow a non-loopback --host without API keys
  int default_vertices = 20000;       // mesh size when a request leaves it 0
  double drain_seconds = 5;           // SIGTERM: how long streams and calls get to finish
  std::string log_level = "info";     // trace, debug, info, warn, error, off
  std::string load_region;            // a GeoJSON file uploaded (and mapped) at start
  bool restore_sessions = true;       // restart the stored sessions at start (behind the open ports)
  double session_save_seconds = 1;    // how often a live session's state is saved for a restart to resume
  // Fault injection for tests (no flag sets it): called before each planning step of every live
  // session with its id and the step's tick; what it throws fails that session's loop.
  std::function<void(const std::string& session_id, int64_t tick)> step_fault;
};

// InvalidArgument naming the flag (--max-sessions) of the first value out of its range.
absl::Status ValidateServerConfig(const ServerConfig& config);

// True where `host` (a --host value) is a loopback address: 127.x.x.x, ::1, localhost.
bool IsLoopbackHost(const std::string& host);

}  // namespace covplan

#endif  // COVPLAN_SERVER_CONFIG_H_
