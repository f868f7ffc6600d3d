// Benchmark of the REST probes beside held connections (issue 12: 64 event streams or 100 slow
// clients once took REST down): an in-process covplan-server with the yard region and one
// session at 10 Hz; W event streams on that session and S clients trickling a request header
// (one byte per sample) held open over raw sockets; then N samples, each a GET /healthz and a
// GET /v1/regions (a store read) on a fresh connection. Prints the median, 99th percentile and
// maximum of each, in milliseconds. HostileTest.HeldStreamsAndSlowClientsDoNotStarveTheProbes
// checks the same set-up for correctness (every stream gets frames, every probe answers).
//
//   probe_bench [--streams 1000] [--slow 100] [--samples 101]
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "covplan/server/server.h"
#include "spdlog/spdlog.h"
#include "testing/raw_http.h"

namespace {

using covplan::testing::BodyOf;
using covplan::testing::Connect;
using covplan::testing::SendAll;
using covplan::testing::StatusOf;
using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// One request on a fresh connection ("Connection: close"): the whole response.
std::string Exchange(int port, const std::string& request) {
  const int fd = Connect(port);
  if (fd < 0 || !SendAll(fd, request)) {
    if (fd >= 0) ::close(fd);
    return "";
  }
  std::string out;
  char buffer[65536];
  for (ssize_t n; (n = ::recv(fd, buffer, sizeof buffer, 0)) > 0;) out.append(buffer, static_cast<size_t>(n));
  ::close(fd);
  return out;
}

// The value of "id" in a JSON body (the region or session just created).
std::string IdOf(const std::string& body) {
  const size_t at = body.find("\"id\":\"");
  if (at == std::string::npos) return "";
  return body.substr(at + 6, body.find('"', at + 6) - at - 6);
}

std::string Post(int port, const std::string& target, const std::string& body) {
  return Exchange(port, "POST " + target +
                            " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\nContent-Type: application/json" +
                            "\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body);
}

struct Summary {
  double median, p99, max;
};
Summary Summarize(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) { return v[static_cast<size_t>(q * static_cast<double>(v.size() - 1))]; };
  return {at(0.5), at(0.99), v.back()};
}

[[noreturn]] void Die(const std::string& why) {
  std::fprintf(stderr, "probe_bench: %s\n", why.c_str());
  std::exit(1);
}

}  // namespace

int main(int argc, char** argv) {
  int streams = 1000, slow = 100, samples = 101;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    const int value = std::atoi(argv[i + 1]);
    if (flag == "--streams")
      streams = value;
    else if (flag == "--slow")
      slow = value;
    else if (flag == "--samples")
      samples = value;
    else
      Die("unknown flag " + flag + " (--streams, --slow, --samples)");
  }
  rlimit limit{};
  ::getrlimit(RLIMIT_NOFILE, &limit);
  limit.rlim_cur = limit.rlim_max;
  ::setrlimit(RLIMIT_NOFILE, &limit);
  if (limit.rlim_cur < static_cast<rlim_t>(2 * (streams + slow) + 400)) Die("too few file descriptors for the streams");

  spdlog::set_level(spdlog::level::warn);
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("covplan_probe_bench_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  covplan::ServerConfig config;
  config.grpc_port = 0;
  config.http_port = 0;
  config.data_dir = dir.string();
  config.default_vertices = 3000;
  config.log_level = "warn";
  config.drain_seconds = 1;
  absl::StatusOr<std::unique_ptr<covplan::CovplanServer>> server = covplan::CovplanServer::Start(config);
  if (!server.ok()) Die(std::string(server.status().message()));
  if (!(*server)->WaitUntilReady(60)) Die("the server did not get ready");
  const int port = (*server)->http_port();

  std::ifstream yard(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson");
  std::stringstream geojson;
  geojson << yard.rdbuf();
  const std::string region = IdOf(BodyOf(Post(port, "/v1/regions", geojson.str())));
  if (region.empty()) Die("the yard region was not stored");
  const std::string created =
      Post(port, "/v1/sessions",
           "{\"regionId\":\"" + region + "\",\"agents\":[{\"id\":\"a\"},{\"id\":\"b\"}],\"rateHz\":10}");
  const std::string session = IdOf(BodyOf(created));
  if (StatusOf(created) != 200 || session.empty()) Die("no session: " + created.substr(0, 300));

  std::vector<int> held;
  for (int i = 0; i < streams; ++i) {
    const int fd = Connect(port);
    if (fd < 0 || !SendAll(fd, "GET /v1/sessions/" + session + "/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")) {
      Die("event stream " + std::to_string(i) + " did not open");
    }
    held.push_back(fd);
  }
  std::vector<int> trickling;
  for (int i = 0; i < slow; ++i) {
    const int fd = Connect(port);
    if (fd < 0) Die("slow client " + std::to_string(i) + " did not connect");
    SendAll(fd, "GET /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ");
    trickling.push_back(fd);
  }
  // The streams are open once each has its response header (a burst of connects may wait in the
  // listen backlog); their frames are drained meanwhile, as a client would.
  std::vector<bool> open(held.size(), false);
  int opened = 0;
  char buffer[65536];
  const auto wait_start = Clock::now();
  while (opened < streams && MsSince(wait_start) < 20000) {
    std::vector<pollfd> polls;
    for (int fd : held) polls.push_back({fd, POLLIN, 0});
    if (::poll(polls.data(), polls.size(), 100) <= 0) continue;
    for (size_t i = 0; i < polls.size(); ++i) {
      if (!(polls[i].revents & POLLIN) || ::recv(held[i], buffer, sizeof buffer, MSG_DONTWAIT) <= 0) continue;
      if (!open[i]) ++opened, open[i] = true;
    }
  }
  if (opened < streams) Die(std::to_string(streams - opened) + " event streams got nothing in 20 s");

  std::vector<double> probe_ms, read_ms;
  for (int i = 0; i < samples; ++i) {
    for (int fd : trickling) SendAll(fd, "s");
    auto t = Clock::now();
    const std::string health = Exchange(port, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
    probe_ms.push_back(MsSince(t));
    t = Clock::now();
    const std::string list = Exchange(port, "GET /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
    read_ms.push_back(MsSince(t));
    if (StatusOf(health) != 200 || StatusOf(list) != 200) Die("a probe failed: " + health.substr(0, 200));
    // Drain the streams so that the server's writes do not back up.
    for (int fd : held) ::recv(fd, buffer, sizeof buffer, MSG_DONTWAIT);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const Summary probe = Summarize(probe_ms), read = Summarize(read_ms);
  std::printf("| with %d event streams and %d slow clients | median ms | p99 ms | max ms |\n", streams, slow);
  std::printf("|---|---|---|---|\n");
  std::printf("| GET /healthz (%d samples) | %.2f | %.2f | %.2f |\n", samples, probe.median, probe.p99, probe.max);
  std::printf("| GET /v1/regions (%d samples) | %.2f | %.2f | %.2f |\n", samples, read.median, read.p99, read.max);
  for (int fd : held) ::close(fd);
  for (int fd : trickling) ::close(fd);
  server->reset();
  std::filesystem::remove_all(dir);
  return 0;
}
