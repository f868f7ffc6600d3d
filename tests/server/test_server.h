// A real covplan-server in the test process on port 0 with a fresh data directory, and real
// gRPC stubs to it.
#ifndef COVPLAN_TESTS_SERVER_TEST_SERVER_H_
#define COVPLAN_TESTS_SERVER_TEST_SERVER_H_

#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "covplan/server/api_keys.h"
#include "covplan/server/server.h"
#include "covplan/v1/covplan.grpc.pb.h"
#include "spdlog/spdlog.h"
#include "testing/store_sql.h"

namespace covplan::testing {

inline std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

inline std::string FreshDataDir(const std::string& name) {
  // The pid keeps parallel runs of one test (ctest -j, stress loops) apart.
  const std::string dir = ::testing::TempDir() + "/covplan_e2e_" + name + "_" + std::to_string(::getpid());
  std::filesystem::remove_all(dir);
  ResetTestStore(dir);
  return dir;
}

// The store is the data directory's SQLite file, or (COVPLAN_TEST_STORE=postgresql) a database
// named after the directory: the same directory finds the same records after a restart.
inline ServerConfig TestConfig(const std::string& data_dir) {
  ServerConfig c;
  c.grpc_port = 0;
  c.http_port = 0;
  c.data_dir = data_dir;
  if (TestStoreIsPostgres()) c.store = TestStoreLocation(data_dir);
  c.default_vertices = 3000;
  c.log_level = "warn";
  c.drain_seconds = 2;
  return c;
}

struct Client {
  explicit Client(const std::string& address)
      : channel(grpc::CreateChannel(address, grpc::InsecureChannelCredentials())),
        regions(v1::Regions::NewStub(channel)),
        densities(v1::Densities::NewStub(channel)),
        plans(v1::Plans::NewStub(channel)),
        sessions(v1::Sessions::NewStub(channel)) {}
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::Regions::Stub> regions;
  std::unique_ptr<v1::Densities::Stub> densities;
  std::unique_ptr<v1::Plans::Stub> plans;
  std::unique_ptr<v1::Sessions::Stub> sessions;
};

// A context with a deadline, so that a broken server fails a test instead of hanging it.
inline std::unique_ptr<grpc::ClientContext> Deadline(double seconds = 60) {
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(static_cast<int>(seconds * 1000)));
  return ctx;
}

// grpc.health.v1 Check of a service's health ("" for the server's): "SERVING", "NOT_SERVING",
// or "error N" with the call's status code.
inline std::string HealthOf(const std::shared_ptr<grpc::Channel>& channel, const std::string& service = "") {
  grpc::GenericStub generic(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  // HealthCheckRequest{service}: field 1, length-delimited (names here are under 128 bytes).
  std::string encoded;
  if (!service.empty()) encoded = std::string("\x0a", 1) + static_cast<char>(service.size()) + service;
  grpc::Slice bytes_in(encoded);
  grpc::ByteBuffer request(&bytes_in, 1), response;
  std::promise<grpc::Status> done;
  generic.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request, &response,
                    [&](grpc::Status s) { done.set_value(s); });
  grpc::Status s = done.get_future().get();
  if (!s.ok()) return "error " + std::to_string(s.error_code());
  std::vector<grpc::Slice> slices;
  std::string bytes;
  if (response.Dump(&slices).ok()) {
    for (const auto& slice : slices) bytes.append(reinterpret_cast<const char*>(slice.begin()), slice.size());
  }
  if (bytes == std::string("\x08\x01", 2)) return "SERVING";
  if (bytes == std::string("\x08\x02", 2)) return "NOT_SERVING";
  return bytes;
}

// A server on the test certificates (tests/data/tls) that takes one API key, `key`, as the given
// tenant's operator.
inline ServerConfig TlsConfigWithKey(const std::string& name, const std::string& key, const std::string& tenant) {
  const std::string tls = std::string(COVPLAN_SOURCE_DIR) + "/tests/data/tls/";
  ServerConfig c = TestConfig(FreshDataDir(name));
  c.tls_cert = tls + "server.pem";
  c.tls_key = tls + "server.key";
  std::filesystem::create_directories(c.data_dir);
  c.api_keys = c.data_dir + "/keys";
  std::ofstream(c.api_keys) << tenant << " operator sha256:" << Sha256Hex(key) << "\n";
  return c;
}

class ServerTest : public ::testing::Test {
 protected:
  void StartServer(const ServerConfig& config) {
    spdlog::set_level(spdlog::level::warn);
    absl::StatusOr<std::unique_ptr<CovplanServer>> server = CovplanServer::Start(config);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = std::move(*server);
    // The ports are open; the startup work (stored sessions) runs behind them.
    ASSERT_TRUE(server_->WaitUntilReady(60));
    client_ = std::make_unique<Client>(server_->grpc_address());
  }
  void StartServer(const std::string& name) { StartServer(TestConfig(FreshDataDir(name))); }

  // Uploads the yard example; returns its id.
  std::string UploadYard() {
    v1::CreateRegionRequest request;
    request.set_geojson(ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson"));
    v1::Region region;
    grpc::Status s = client_->regions->CreateRegion(Deadline().get(), request, &region);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return region.id();
  }

  std::unique_ptr<CovplanServer> server_;
  std::unique_ptr<Client> client_;
};

}  // namespace covplan::testing

#endif  // COVPLAN_TESTS_SERVER_TEST_SERVER_H_
