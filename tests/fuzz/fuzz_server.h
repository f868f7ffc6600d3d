// One covplan-server for a fuzz target's whole run: in the process, on free ports, with a fresh
// data directory, the yard example uploaded and one session on it; logs off. It is drained at
// the process's exit, before the static destructors: libFuzzer ends a timed run with exit(), and
// a server thread still logging then read spdlog's logger after its registry had freed it (a
// heap-use-after-free in the CI run of 49907c7, at the end of drive_stream's 30 s).
//
//   static covplan::fuzz::FuzzServer& s = covplan::fuzz::FuzzServer::Get();
#ifndef COVPLAN_TESTS_FUZZ_FUZZ_SERVER_H_
#define COVPLAN_TESTS_FUZZ_FUZZ_SERVER_H_

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include <grpcpp/grpcpp.h>

#include "covplan/server/server.h"
#include "covplan/v1/covplan.grpc.pb.h"
#include "spdlog/spdlog.h"

namespace covplan::fuzz {

class FuzzServer {
 public:
  static FuzzServer& Get() {
    static FuzzServer* server = [] {
      auto* s = new FuzzServer();
      // Registered after spdlog's registry was made (the constructor set its level), so this runs
      // before the registry's destructor: no server thread is left to log into a freed logger.
      std::atexit([] { Get().server_.reset(); });
      return s;
    }();
    return *server;
  }
  CovplanServer& server() { return *server_; }
  v1::Sessions::Stub& sessions() { return *sessions_; }
  const std::string& session_id() const { return session_id_; }
  const std::string& region_id() const { return region_id_; }

 private:
  FuzzServer() {
    spdlog::set_level(spdlog::level::off);
    ServerConfig c;
    c.grpc_port = 0;
    c.http_port = 0;
    c.data_dir = std::filesystem::temp_directory_path() / ("covplan_fuzz_" + std::to_string(::getpid()));
    std::filesystem::remove_all(c.data_dir);
    c.default_vertices = 1000;
    c.log_level = "off";
    c.http_header_timeout_s = 1;
    c.http_body_timeout_s = 1;
    server_ = std::move(CovplanServer::Start(c).value());
    server_->WaitUntilReady(60);
    auto channel = grpc::CreateChannel(server_->grpc_address(), grpc::InsecureChannelCredentials());
    sessions_ = v1::Sessions::NewStub(channel);
    auto regions = v1::Regions::NewStub(channel);
    std::ifstream in(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson");
    std::stringstream text;
    text << in.rdbuf();
    v1::CreateRegionRequest upload;
    upload.set_geojson(text.str());
    v1::Region region;
    grpc::ClientContext ctx;
    if (!regions->CreateRegion(&ctx, upload, &region).ok()) std::abort();
    region_id_ = region.id();
    v1::CreateSessionRequest create;
    create.set_region_id(region_id_);
    create.add_agents()->set_id("a");
    create.add_agents()->set_id("b");
    v1::Session session;
    grpc::ClientContext ctx2;
    if (!sessions_->CreateSession(&ctx2, create, &session).ok()) std::abort();
    session_id_ = session.id();
  }
  std::unique_ptr<CovplanServer> server_;
  std::unique_ptr<v1::Sessions::Stub> sessions_;
  std::string region_id_, session_id_;
};

// Sends `bytes` on a fresh REST connection to 127.0.0.1:port, half-closes, and returns all the
// server answers; aborts (a hang) when it neither answers nor closes in 2 minutes. Not less: a
// request may be real work (a plan of 2 agents on the 1,000-vertex yard took 10.5 s under ASan).
inline std::string Exchange(int port, const std::string& bytes) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) std::abort();
  size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = ::send(fd, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += static_cast<size_t>(n);
  }
  ::shutdown(fd, SHUT_WR);
  std::string out;
  char buffer[16384];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 120000) <= 0) std::abort();
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) break;
    out.append(buffer, static_cast<size_t>(n));
  }
  ::close(fd);
  return out;
}

}  // namespace covplan::fuzz

#endif  // COVPLAN_TESTS_FUZZ_FUZZ_SERVER_H_
