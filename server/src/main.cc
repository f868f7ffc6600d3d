// covplan-server: parses the configuration, starts the server, waits for SIGTERM or SIGINT on
// this thread (blocked in every other one) and drains.
#include <atomic>
#include <csignal>
#include <iostream>
#include <string>
#include <thread>

#include "absl/synchronization/mutex.h"
#include "covplan/server/server.h"
#include "covplan/server/server_flags.h"
#include "spdlog/spdlog.h"

int main(int argc, char** argv) {
  absl::StatusOr<std::optional<covplan::ServerConfig>> config = covplan::ParseServerConfig(argc, argv, std::cout);
  if (!config.ok()) {
    std::cerr << "covplan-server: error: " << config.status().message() << "\n";
    return 2;
  }
  if (!*config) return 0;  // --help
  spdlog::set_level(spdlog::level::from_str((*config)->log_level));
  // Debian's Abseil keeps absl::Mutex's deadlock detection on, and gRPC's locks pay for its lock
  // graph on every acquisition (covplan's own locks are std::mutex: covplan/sync/mutex.h). The
  // tests keep it; the binary serves.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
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
    // A configuration mistake (a flag's value, a TLS file) exits 2 like a bad flag; a port that
    // cannot listen or a store that cannot be opened exits 1.
    return server.status().code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
  }
  std::string where = "gRPC on " + (*server)->grpc_address();
  if ((*server)->http_port() > 0) {
    const std::string base = "http://" + (*config)->host + ":" + std::to_string((*server)->http_port());
    where += ", REST on " + base + " (web view: " + base + "/ui/; try /healthz, /v1/regions, /metrics)";
  }
  // The ports serve at once; the example region and the stored sessions load behind them.
  std::cout << "covplan-server listening: " << where << std::endl;
  std::atomic<bool> stop{false};
  std::thread announce([&] {
    while (!stop.load() && !(*server)->WaitUntilReady(0.2)) {
    }
    if (!stop.load()) std::cout << "covplan-server ready: " << where << std::endl;
  });
  int received = 0;
  sigwait(&signals, &received);
  stop = true;
  announce.join();
  spdlog::info("signal {} received", received);
  (*server)->Drain();
  return 0;
}
