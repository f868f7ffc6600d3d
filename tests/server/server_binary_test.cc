// covplan-server as its users run it: flags and their environment variables, and SIGTERM
// draining the process to a clean exit.
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include "covplan/server/server_flags.h"
#include "server/server_process.h"
#include "server/test_server.h"
#include "testing/raw_http.h"
#include "testing/store_sql.h"

namespace covplan::testing {
namespace {

absl::StatusOr<std::optional<ServerConfig>> Parse(std::vector<const char*> args) {
  args.insert(args.begin(), "covplan-server");
  std::ostringstream out;
  return ParseServerConfig(static_cast<int>(args.size()), args.data(), out);
}

TEST(ServerConfigTest, FlagsHaveEnvironmentEquivalentsAndFlagsWin) {
  setenv("COVPLAN_GRPC_PORT", "6001", 1);
  setenv("COVPLAN_DATA_DIR", "/tmp/from-env", 1);
  setenv("COVPLAN_CACHE_MB", "77", 1);
  absl::StatusOr<std::optional<ServerConfig>> c = Parse({"--grpc-port", "6002"});
  unsetenv("COVPLAN_GRPC_PORT");
  unsetenv("COVPLAN_DATA_DIR");
  unsetenv("COVPLAN_CACHE_MB");
  ASSERT_TRUE(c.ok()) << c.status();
  ASSERT_TRUE(c->has_value());
  EXPECT_EQ((*c)->grpc_port, 6002);
  EXPECT_EQ((*c)->data_dir, "/tmp/from-env");
  EXPECT_EQ((*c)->cache_mb, 77);
}

TEST(ServerConfigTest, BadValuesNameTheFlag) {
  absl::StatusOr<std::optional<ServerConfig>> port = Parse({"--grpc-port", "70000"});
  EXPECT_EQ(port.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(port.status().message().find("--grpc-port"), std::string::npos) << port.status();
  absl::StatusOr<std::optional<ServerConfig>> level = Parse({"--log-level", "loud"});
  EXPECT_NE(level.status().message().find("--log-level"), std::string::npos) << level.status();
  absl::StatusOr<std::optional<ServerConfig>> unknown = Parse({"--colour", "red"});
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kInvalidArgument);
  absl::StatusOr<std::optional<ServerConfig>> help = Parse({"--help"});
  ASSERT_TRUE(help.ok());
  EXPECT_FALSE(help->has_value());
}

// A configuration mistake found at start (a TLS file here) exits 2 naming it, like a bad flag.
TEST(ServerBinaryTest, AConfigurationMistakeExitsTwoNamingIt) {
  const std::string tls = std::string(COVPLAN_SOURCE_DIR) + "/tests/data/tls/";
  const std::string command = std::string(COVPLAN_SERVER_PATH) + " --grpc-port 0 --http-port 0 --data-dir " +
                              FreshDataDir("binary_tls") + " --tls-cert " + tls + "server.pem --tls-key " + tls +
                              "other.key 2>&1";
  FILE* run = popen(command.c_str(), "r");
  ASSERT_NE(run, nullptr);
  std::string log;
  char line[1024];
  while (std::fgets(line, sizeof line, run)) log += line;
  const int status = pclose(run);
  ASSERT_TRUE(WIFEXITED(status)) << log;
  EXPECT_EQ(WEXITSTATUS(status), 2) << log;
  EXPECT_NE(log.find("covplan-server: error: --tls-key: " + tls + "other.key is not the key of the certificate"),
            std::string::npos)
      << log;
}

// CPU seconds (user and system) the process has used.
double CpuSeconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::istringstream fields(text.substr(text.rfind(')') + 2));
  std::string field;
  double ticks = 0;
  for (int i = 0; i < 13 && fields >> field; ++i) {
    if (i >= 11) ticks += std::stod(field);  // utime, stime: fields 14 and 15 of proc(5)
  }
  return ticks / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// Issue 27's reproducer: with `ulimit -n 1024`, 1,100 idle connections made accept fail with
// EMFILE, which spun a core, and /healthz timed out. Here under a limit of 256: the cap is lowered
// to fit (and the log says so), connections past the descriptors are answered 503 and closed, the
// server does not spin, /healthz answers and other routes say 503 while the cap holds, and the
// server serves again once the connections go.
TEST(ServerBinaryTest, OutOfDescriptorsAnswers503WithoutSpinningAndHealthzAnswers) {
  const std::string dir = FreshDataDir("binary_fds");
  ServerProcess server = SpawnServer(dir, {}, "server.log", 256);
  ASSERT_GT(server.http_port, 0) << server.Log();
  EXPECT_NE(server.Log().find("--max-http-connections 20000 needs 21024 descriptors with the reserve; the limit is "
                              "256 (ulimit -n, hard 256): REST takes 128 connections"),
            std::string::npos)
      << server.Log();
  std::vector<int> idle;
  for (int i = 0; i < 400; ++i) {
    const int fd = Connect(server.http_port);
    ASSERT_GE(fd, 0);
    idle.push_back(fd);
  }
  // Past the descriptors, a connection is answered 503 at once and closed.
  int refused = 0;
  const auto waiting = std::chrono::steady_clock::now();
  for (int fd : idle) {
    pollfd p = {fd, POLLIN, 0};
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        std::chrono::seconds(1) - (std::chrono::steady_clock::now() - waiting));
    if (::poll(&p, 1, static_cast<int>(std::max<int64_t>(0, left.count()))) == 1) {
      char bytes[512];
      const ssize_t n = ::recv(fd, bytes, sizeof bytes, MSG_DONTWAIT);
      if (n > 0 && StatusOf(std::string(bytes, static_cast<size_t>(n))) == 503) ++refused;
    }
  }
  EXPECT_GT(refused, 0);
  // No spinning: 2 s of wall time cost well under a core.
  const double cpu = CpuSeconds(server.pid);
  std::this_thread::sleep_for(std::chrono::seconds(2));
  EXPECT_LT(CpuSeconds(server.pid) - cpu, 0.5);
  // /healthz answers (the connections past the cap have a 2 s window for their header); a route
  // that is not a probe says 503 while the cap holds.
  std::string health;
  const auto asking = std::chrono::steady_clock::now();
  while (StatusOf(health) != 200 && std::chrono::steady_clock::now() - asking < std::chrono::seconds(10)) {
    health = Raw(server.http_port, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  }
  EXPECT_EQ(StatusOf(health), 200) << health;
  const std::string busy =
      Raw(server.http_port, "GET /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(StatusOf(busy), 503) << busy;
  EXPECT_NE(busy.find("too many connections"), std::string::npos) << busy;
  for (int fd : idle) ::close(fd);
  std::string served;
  const auto after = std::chrono::steady_clock::now();
  while (StatusOf(served) != 200 && std::chrono::steady_clock::now() - after < std::chrono::seconds(10)) {
    served = Raw(server.http_port, "GET /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  }
  EXPECT_EQ(StatusOf(served), 200) << served;
  const std::string metrics =
      Raw(server.http_port, "GET /metrics HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  EXPECT_NE(metrics.find("covplan_http_descriptor_refusals_total "), std::string::npos) << metrics.substr(0, 300);
  EXPECT_EQ(metrics.find("covplan_http_descriptor_refusals_total 0\n"), std::string::npos);
  const int status = server.Kill(SIGTERM);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << server.Log();
}

TEST(ServerBinaryTest, SigtermDrainsToACleanExit) {
  const std::string dir = FreshDataDir("binary");
  int out[2];
  ASSERT_EQ(pipe(out), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(out[1], STDOUT_FILENO);
    dup2(out[1], STDERR_FILENO);
    setenv("COVPLAN_DATA_DIR", dir.c_str(), 1);
    setenv("COVPLAN_GRPC_PORT", "0", 1);
    setenv("COVPLAN_HTTP_PORT", "0", 1);
    const std::string region = std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson";
    execl(COVPLAN_SERVER_PATH, COVPLAN_SERVER_PATH, "--load-region", region.c_str(), "--default-vertices", "3000",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  close(out[1]);
  FILE* in = fdopen(out[0], "r");
  std::string log, ready;
  char line[1024];
  while (std::fgets(line, sizeof line, in)) {
    log += line;
    if (std::strstr(line, "covplan-server ready")) {
      ready = line;
      break;
    }
  }
  ASSERT_FALSE(ready.empty()) << log;
  // "ready: gRPC on 127.0.0.1:P, REST on http://127.0.0.1:H (...)"
  const size_t at = ready.find("http://127.0.0.1:");
  ASSERT_NE(at, std::string::npos) << ready;
  const int http_port = std::atoi(ready.c_str() + at + std::strlen("http://127.0.0.1:"));
  httplib::Client http("127.0.0.1", http_port);
  httplib::Result regions = http.Get("/v1/regions");
  ASSERT_TRUE(regions);
  EXPECT_NE(regions->body.find("rgn_"), std::string::npos) << "the example region is loaded";
  EXPECT_EQ(http.Get("/healthz")->status, 200);

  ASSERT_EQ(kill(pid, SIGTERM), 0);
  while (std::fgets(line, sizeof line, in)) log += line;
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  fclose(in);
  ASSERT_TRUE(WIFEXITED(status)) << log;
  EXPECT_EQ(WEXITSTATUS(status), 0) << log;
  EXPECT_NE(log.find("signal 15 received"), std::string::npos) << log;
  EXPECT_NE(log.find("drained"), std::string::npos) << log;
}

TEST(ServerBinaryTest, KillNineResumesSessionsFromTheirLastSave) {
  const std::string dir = FreshDataDir("kill9");
  const std::string region = std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson";
  ServerProcess first =
      SpawnServer(dir, {"--load-region", region, "--default-vertices", "3000", "--session-save-seconds", "0.2"});
  ASSERT_GT(first.http_port, 0) << first.Log();
  httplib::Client http("127.0.0.1", first.http_port);
  const nlohmann::json regions = GetJson(http, "/v1/regions");
  ASSERT_EQ(regions["regions"].size(), 1u) << regions.dump();
  const std::string region_id = regions["regions"][0]["id"];
  httplib::Result created = http.Post(
      "/v1/sessions",
      R"({"regionId": ")" + region_id + R"(", "agents": [{"id": "a"}, {"id": "b"}, {"id": "c"}], "rateHz": 20})",
      "application/json");
  ASSERT_TRUE(created && created->status == 200) << (created ? created->body : "no answer");
  const std::string id = nlohmann::json::parse(created->body)["id"];
  // Let it run past tick 15, read where it stands, wait until the store holds a save at least
  // that far on (read from the database file beside the server, as a restart will), and kill -9.
  const auto tick_of = [](const nlohmann::json& session) {
    return std::stoll(session["state"]["tick"].get<std::string>());
  };
  const auto waiting = std::chrono::steady_clock::now();
  nlohmann::json before = GetJson(http, "/v1/sessions/" + id);
  while (tick_of(before) <= 15 && std::chrono::steady_clock::now() - waiting < std::chrono::seconds(30)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // polling the event, not a delay
    before = GetJson(http, "/v1/sessions/" + id);
  }
  const int64_t tick_before = tick_of(before);
  ASSERT_GT(tick_before, 15) << before.dump();
  const std::string saved_tick_sql =
      "SELECT COALESCE(MAX(CAST(json_extract(body, '$.state.tick') AS INTEGER)), -1) FROM sessions WHERE id LIKE '%" +
      id + "'";
  int64_t saved = -1;
  while (saved < tick_before && std::chrono::steady_clock::now() - waiting < std::chrono::seconds(30)) {
    saved = std::stoll(SqliteSql(dir + "/covplan.sqlite3", saved_tick_sql));
    if (saved < tick_before) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_GE(saved, tick_before) << "no save at or after tick " << tick_before << " in 30 s";
  // GetSession tells the live tick from the stored one.
  const nlohmann::json at_kill = GetJson(http, "/v1/sessions/" + id);
  const auto int_of = [](const nlohmann::json& state, const char* field) {
    return state.contains(field) ? std::stoll(state[field].get<std::string>()) : int64_t{0};
  };
  EXPECT_GE(int_of(at_kill["state"], "savedTick"), tick_before);
  EXPECT_LE(int_of(at_kill["state"], "savedTick"), tick_of(at_kill));
  const int status = first.Kill(SIGKILL);
  ASSERT_TRUE(WIFSIGNALED(status)) << first.Log();

  ServerProcess second = SpawnServer(dir, {"--default-vertices", "3000"}, "second.log");
  ASSERT_GT(second.http_port, 0) << second.Log();
  httplib::Client again("127.0.0.1", second.http_port);
  const nlohmann::json after = GetJson(again, "/v1/sessions/" + id);
  ASSERT_TRUE(after.contains("state")) << after.dump() << second.Log();
  // Resumed from the last save before the kill (at or after tick_before), not from tick 0.
  const int64_t tick_after = tick_of(after);
  EXPECT_GE(tick_after, saved) << second.Log();
  // It says so, and numbers no frame as one the killed server may have published: frames went on
  // after its last save, so the ticks they could have had are skipped.
  const int64_t resumed_from = int_of(after["state"], "resumedFromTick");
  const int64_t resumed_at = int_of(after["state"], "resumedAtTick");
  EXPECT_GE(resumed_from, saved);
  EXPECT_GT(resumed_at, tick_of(at_kill));
  EXPECT_GE(tick_after, resumed_at - 1);
  std::printf("kill -9: saved tick %lld, live tick %lld at the kill; resumed from %lld at %lld\n",
              static_cast<long long>(saved), static_cast<long long>(tick_of(at_kill)),
              static_cast<long long>(resumed_from), static_cast<long long>(resumed_at));
  EXPECT_GT(after["state"]["simTime"].get<double>(), before["state"]["simTime"].get<double>());
  EXPECT_EQ(after["revision"], before["revision"]);
  EXPECT_TRUE(WIFEXITED(second.Kill(SIGTERM)));
}

}  // namespace
}  // namespace covplan::testing
