#include "covplan/server/config.h"

#include "absl/strings/str_cat.h"

namespace covplan {
namespace {

absl::Status Range(const char* flag, double value, double lo, double hi) {
  if (!(value >= lo && value <= hi)) {  // NaN too
    return absl::InvalidArgumentError(absl::StrCat(flag, ": must be ", lo, " to ", hi, ", got ", value));
  }
  return absl::OkStatus();
}

}  // namespace

bool IsLoopbackHost(const std::string& host) {
  return host == "127.0.0.1" || host == "::1" || host == "localhost" || host.rfind("127.", 0) == 0;
}

absl::Status ValidateServerConfig(const ServerConfig& c) {
  for (absl::Status s : {Range("--grpc-port", c.grpc_port, 0, 65535),
                         Range("--http-port", c.http_port, -1, 65535),
                         Range("--cache-mb", c.cache_mb, 1, 1 << 20),
                         Range("--max-sessions", c.max_sessions, 1, 100000),
                         Range("--max-streams", c.max_streams, 1, 1000000),
                         Range("--max-inflight", c.max_inflight, 1, 100000),
                         Range("--tenant-max-sessions", c.tenant_max_sessions, 1, 100000),
                         Range("--tenant-max-streams", c.tenant_max_streams, 1, 1000000),
                         Range("--tenant-max-plans", c.tenant_max_plans, 1, 10000),
                         Range("--max-message-mb", c.max_message_mb, 1, 1024),
                         Range("--max-buffered-mb", c.max_buffered_mb, 1, 1 << 20),
                         Range("--max-uploads", c.max_uploads, 1, 100000),
                         Range("--max-raster-cells", static_cast<double>(c.max_raster_cells), 4, 1e8),
                         Range("--max-mass-elements", c.max_mass_elements, 10000, 20000000),
                         Range("--workers", c.workers, 1, 256),
                         Range("--http-threads", c.http_threads, 1, 4096),
                         Range("--http-io-threads", c.http_io_threads, 1, 64),
                         Range("--max-http-connections", c.max_http_connections, 1, 1000000),
                         Range("--http-header-timeout-s", c.http_header_timeout_s, 0.1, 3600),
                         Range("--http-body-timeout-s", c.http_body_timeout_s, 0.1, 3600),
                         Range("--http-deadline-s", c.http_deadline_s, 0.1, 86400),
                         Range("--default-vertices", c.default_vertices, 100, 1000000),
                         Range("--drain-seconds", c.drain_seconds, 0, 600),
                         Range("--session-save-seconds", c.session_save_seconds, 0.1, 3600)}) {
    if (!s.ok()) return s;
  }
  if (!IsLoopbackHost(c.host) && c.api_keys.empty() && !c.insecure) {
    return absl::InvalidArgumentError(
        absl::StrCat("--host: ", c.host,
                     " is not a loopback address; a server reachable from other machines needs "
                     "--api-keys (and --tls-cert/--tls-key), or --insecure to serve anyone without keys"));
  }
  if (c.tls_cert.empty() != c.tls_key.empty()) {
    return absl::InvalidArgumentError("--tls-cert, --tls-key: give both or neither");
  }
  if (!c.tls_client_ca.empty() && c.tls_cert.empty()) {
    return absl::InvalidArgumentError("--tls-client-ca: needs --tls-cert and --tls-key");
  }
  if (c.data_dir.empty()) return absl::InvalidArgumentError("--data-dir: must not be empty");
  if (!c.store.empty() && c.store.rfind("postgresql://", 0) != 0 && c.store.rfind("postgres://", 0) != 0) {
    return absl::InvalidArgumentError(
        "--store: must be a postgresql:// URL (leave it out for the embedded store in --data-dir)");
  }
  if (!c.redis.empty() && c.store.empty()) {
    return absl::InvalidArgumentError(
        "--redis: relays sessions between servers of a shared store; it needs --store postgresql://...");
  }
  static const char* kLevels[] = {"trace", "debug", "info", "warn", "error", "critical", "off"};
  for (const char* level : kLevels) {
    if (c.log_level == level) return absl::OkStatus();
  }
  return absl::InvalidArgumentError(
      absl::StrCat("--log-level: must be trace, debug, info, warn, error, critical or off, got \"", c.log_level, "\""));
}

}  // namespace covplan
