// covplan-server as its users run it: flags and their environment variables, and SIGTERM
// draining the process to a clean exit.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <httplib.h>

#include "covplan/server/config.h"
#include "server/test_server.h"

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

}  // namespace
}  // namespace covplan::testing
