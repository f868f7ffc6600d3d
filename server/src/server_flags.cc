#include "covplan/server/server_flags.h"

#include <sstream>

#include <CLI/CLI.hpp>

#include "absl/strings/str_cat.h"

namespace covplan {

absl::StatusOr<std::optional<ServerConfig>> ParseServerConfig(int argc, const char* const* argv, std::ostream& out) {
  ServerConfig c;
  CLI::App app("covplan-server: coverage planning for robot fleets over gRPC and REST", "covplan-server");
  app.option_defaults()->always_capture_default();
  app.add_option("--host", c.host, "Listen address")->envname("COVPLAN_HOST");
  app.add_option("--grpc-port", c.grpc_port, "gRPC port (0: any free port)")->envname("COVPLAN_GRPC_PORT");
  app.add_option("--http-port", c.http_port, "REST/JSON port (0: any free port, -1: off)")
      ->envname("COVPLAN_HTTP_PORT");
  app.add_option("--data-dir", c.data_dir, "Directory of the embedded database")->envname("COVPLAN_DATA_DIR");
  app.add_option("--store", c.store, "A postgresql:// URL: the database several servers share (default: embedded)")
      ->envname("COVPLAN_STORE");
  app.add_option("--redis", c.redis,
                 "host:port of Redis: with --store, any server serves any session (frames and calls relayed)")
      ->envname("COVPLAN_REDIS");
  app.add_option("--cache-mb", c.cache_mb, "Map cache budget, MiB")->envname("COVPLAN_CACHE_MB");
  app.add_option("--max-sessions", c.max_sessions, "Live sessions at once")->envname("COVPLAN_MAX_SESSIONS");
  app.add_option("--max-streams", c.max_streams, "Open watch, drive and event streams")->envname("COVPLAN_MAX_STREAMS");
  app.add_option("--max-inflight", c.max_inflight, "Unary requests served at once")->envname("COVPLAN_MAX_INFLIGHT");
  app.add_option("--tenant-max-sessions", c.tenant_max_sessions,
                 "With API keys: a tenant's live sessions (a key line's sessions=N sets its own)")
      ->envname("COVPLAN_TENANT_MAX_SESSIONS");
  app.add_option("--tenant-max-streams", c.tenant_max_streams,
                 "With API keys: a tenant's open streams (a key line's streams=N sets its own)")
      ->envname("COVPLAN_TENANT_MAX_STREAMS");
  app.add_option("--tenant-max-plans", c.tenant_max_plans,
                 "With API keys: a tenant's plans running at once (a key line's plans=N sets its own)")
      ->envname("COVPLAN_TENANT_MAX_PLANS");
  app.add_option("--max-message-mb", c.max_message_mb, "Largest request, MiB")->envname("COVPLAN_MAX_MESSAGE_MB");
  app.add_option("--max-buffered-mb", c.max_buffered_mb,
                 "Request bodies and upload parts held at once, both ports, MiB; past it 429")
      ->envname("COVPLAN_MAX_BUFFERED_MB");
  app.add_option("--max-raster-cells", c.max_raster_cells, "A raster density's cells (width x height) at most")
      ->envname("COVPLAN_MAX_RASTER_CELLS");
  app.add_option("--max-mass-elements", c.max_mass_elements,
                 "Density elements refined for one plan's or session's model, past one a mesh triangle (its memory)")
      ->envname("COVPLAN_MAX_MASS_ELEMENTS");
  app.add_option("--max-uploads", c.max_uploads, "gRPC upload streams open at once; past it RESOURCE_EXHAUSTED")
      ->envname("COVPLAN_MAX_UPLOADS");
  app.add_option("--workers", c.workers, "Threads for map builds and plans")->envname("COVPLAN_WORKERS");
  app.add_option("--http-threads", c.http_threads,
                 "Threads for every call that is not a map build, plan or upload (store reads and writes), both ports")
      ->envname("COVPLAN_HTTP_THREADS");
  app.add_option("--http-deadline-s", c.http_deadline_s,
                 "Deadline of a REST call's work (a request's X-Request-Timeout may ask for less)")
      ->envname("COVPLAN_HTTP_DEADLINE_S");
  app.add_option("--http-io-threads", c.http_io_threads, "REST event-loop threads (connections, event streams)")
      ->envname("COVPLAN_HTTP_IO_THREADS");
  app.add_option("--max-http-connections", c.max_http_connections, "REST connections open at once")
      ->envname("COVPLAN_MAX_HTTP_CONNECTIONS");
  app.add_option("--http-header-timeout-s", c.http_header_timeout_s,
                 "Deadline of a request's header (not restarted per byte)")
      ->envname("COVPLAN_HTTP_HEADER_TIMEOUT_S");
  app.add_option("--http-body-timeout-s", c.http_body_timeout_s, "Deadline of a request's body after its header")
      ->envname("COVPLAN_HTTP_BODY_TIMEOUT_S");
  app.add_option("--api-keys", c.api_keys, "API keys file: <tenant> <role> sha256:<hex> [<rate>] a line")
      ->envname("COVPLAN_API_KEYS");
  app.add_flag("--insecure", c.insecure, "Serve a non-loopback --host without API keys")->envname("COVPLAN_INSECURE");
  app.add_option("--tls-cert", c.tls_cert, "PEM certificate chain; TLS on both ports (with --tls-key)")
      ->envname("COVPLAN_TLS_CERT");
  app.add_option("--tls-key", c.tls_key, "PEM private key of --tls-cert")->envname("COVPLAN_TLS_KEY");
  app.add_option("--tls-client-ca", c.tls_client_ca, "PEM CA; clients must present a certificate it signed")
      ->envname("COVPLAN_TLS_CLIENT_CA");
  app.add_option("--default-vertices", c.default_vertices, "Mesh size when a request gives none")
      ->envname("COVPLAN_DEFAULT_VERTICES");
  app.add_option("--drain-seconds", c.drain_seconds, "Shutdown deadline after SIGTERM")
      ->envname("COVPLAN_DRAIN_SECONDS");
  app.add_option("--log-level", c.log_level, "trace, debug, info, warn, error, off")->envname("COVPLAN_LOG_LEVEL");
  app.add_option("--load-region", c.load_region, "GeoJSON region to upload and map at start")
      ->envname("COVPLAN_LOAD_REGION");
  app.add_option("--session-save-seconds", c.session_save_seconds,
                 "How often a live session's state is saved, so a restart resumes it")
      ->envname("COVPLAN_SESSION_SAVE_SECONDS");
  app.add_flag("!--no-restore-sessions", c.restore_sessions, "Do not restart stored sessions")
      ->envname("COVPLAN_RESTORE_SESSIONS");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    out << app.help();
    return std::optional<ServerConfig>();
  } catch (const CLI::ParseError& e) {
    return absl::InvalidArgumentError(e.what());
  }
  if (absl::Status s = ValidateServerConfig(c); !s.ok()) return s;
  return std::optional<ServerConfig>(c);
}

}  // namespace covplan
