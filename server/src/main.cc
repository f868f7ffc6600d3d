// covplan-server: parses the configuration, starts the server, waits for SIGTERM or SIGINT on
// this thread (blocked in every other one) and drains.
#include <csignal>
#include <iostream>

#include "covplan/server/server.h"
#include "spdlog/spdlog.h"

int main(int argc, char** argv) {
  absl::StatusOr<std::optional<covplan::ServerConfig>> config = covplan::ParseServerConfig(argc, argv, std::cout);
  if (!config.ok()) {
    std::cerr << "covplan-server: error: " << config.status().message() << "\n";
    return 2;
  }
  if (!*config) return 0;  // --help
  spdlog::set_level(spdlog::level::from_str((*config)->log_level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");

  // Block the signals before any thread starts, so that only sigwait below receives them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  absl::StatusOr<std::unique_ptr<covplan::CovplanServer>> server = covplan::CovplanServer::Start(**config);
  if (!server.ok()) {
    std::cerr << "covplan-server: error: " << server.status().message() << "\n";
    return 1;
  }
  std::cout << "covplan-server ready: gRPC on " << (*server)->grpc_address();
  if ((*server)->http_port() > 0) {
    std::cout << ", REST on http://" << (*config)->host << ":" << (*server)->http_port()
              << " (try /healthz, /v1/regions, /metrics)";
  }
  std::cout << std::endl;
  int received = 0;
  sigwait(&signals, &received);
  spdlog::info("signal {} received", received);
  (*server)->Drain();
  return 0;
}
