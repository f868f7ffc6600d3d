// The client examples against a real in-process server: the Python fleet (stubs generated with
// Debian's protoc and grpc_python_plugin, run by Debian's python3 with python3-grpcio) and the
// C++ watcher built on the generated stubs.
#include <cstdio>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "server/test_server.h"

namespace covplan::testing {
namespace {

// Runs `command`, returning its exit status and its standard output.
std::pair<int, std::string> Shell(const std::string& command) {
  std::string out;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return {-1, ""};
  char buffer[4096];
  while (std::fgets(buffer, sizeof buffer, pipe)) out += buffer;
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

class ExamplesTest : public ServerTest {};

TEST_F(ExamplesTest, PythonFleetFromGeneratedStubs) {
  StartServer("python_example");
  const std::string src = COVPLAN_SOURCE_DIR;
  const std::string stubs = FreshDataDir("python_stubs");
  auto [gen, gen_out] = Shell("bash " + src + "/client/examples/python/gen_stubs.sh " + stubs + " 2>&1");
  ASSERT_EQ(gen, 0) << gen_out;
  auto [code, out] =
      Shell("PYTHONPATH=" + stubs + " /usr/bin/python3 " + src + "/client/examples/python/fleet.py --server " +
            server_->grpc_address() + " --region " + src + "/examples/yard.geojson --frames 30 2>&1");
  EXPECT_EQ(code, 0) << out;
  EXPECT_NE(out.find("\"frames\": 30"), std::string::npos) << out;
  EXPECT_NE(out.find("\"refusedReports\": 0"), std::string::npos) << out;
}

TEST_F(ExamplesTest, PythonFleetOverTlsWithAnApiKey) {
  const std::string src = COVPLAN_SOURCE_DIR;
  const std::string tls = src + "/tests/data/tls/";
  const ServerConfig c = TlsConfigWithKey("python_tls", "py-key-42", "fleet");
  absl::StatusOr<std::unique_ptr<CovplanServer>> server = CovplanServer::Start(c);
  ASSERT_TRUE(server.ok()) << server.status();
  ASSERT_TRUE((*server)->WaitUntilReady(60));
  const std::string stubs = FreshDataDir("python_tls_stubs");
  auto [gen, gen_out] = Shell("bash " + src + "/client/examples/python/gen_stubs.sh " + stubs + " 2>&1");
  ASSERT_EQ(gen, 0) << gen_out;
  const std::string run =
      "PYTHONPATH=" + stubs + " /usr/bin/python3 " + src +
      "/client/examples/python/fleet.py --server localhost:" + std::to_string((*server)->grpc_port()) + " --ca " + tls +
      "ca.pem --region " + src + "/examples/yard.geojson --frames 10";
  auto [code, out] = Shell("COVPLAN_API_KEY=py-key-42 " + run + " 2>&1");
  EXPECT_EQ(code, 0) << out;
  EXPECT_NE(out.find("\"frames\": 10"), std::string::npos) << out;
  auto [denied, denied_out] = Shell(run + " --api-key wrong 2>&1");
  EXPECT_NE(denied, 0);
  EXPECT_NE(denied_out.find("UNAUTHENTICATED"), std::string::npos) << denied_out;
}

TEST_F(ExamplesTest, CppWatcherFromGeneratedStubs) {
  StartServer("cpp_example");
  auto [code, out] = Shell(std::string(COVPLAN_WATCH_EXAMPLE) + " " + server_->grpc_address() + " " +
                           COVPLAN_SOURCE_DIR + "/examples/yard.geojson 3 5 2>&1");
  EXPECT_EQ(code, 0) << out;
  int lines = 0;
  for (char c : out) lines += c == '\n';
  EXPECT_EQ(lines, 5) << out;
  EXPECT_NE(out.find("\"id\": \"a3\""), std::string::npos) << out;
}

}  // namespace
}  // namespace covplan::testing
