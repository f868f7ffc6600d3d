// API keys, tenants, roles, rate limits and TLS against a real server over both transports: one
// tenant's records are NOT_FOUND to another, a role below a method's is PERMISSION_DENIED, a key
// past its rate is RESOURCE_EXHAUSTED, and the same holds after a restart; TLS from the test
// certificates in tests/data/tls for gRPC (with and without client certificates) and HTTPS.
#ifndef CPPHTTPLIB_OPENSSL_SUPPORT  // Debian's cpp-httplib.pc defines it
#define CPPHTTPLIB_OPENSSL_SUPPORT
#endif
#include <httplib.h>
#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "covplan/server/api_keys.h"
#include "covplan/server/config.h"
#include "server/test_server.h"
#include "testing/raw_http.h"

namespace covplan::testing {
namespace {

using nlohmann::json;

const std::string kTls = std::string(COVPLAN_SOURCE_DIR) + "/tests/data/tls/";

// Keys: the file holds only their hashes.
constexpr const char* kAcmeAdmin = "acme-admin-9c1f4e";
constexpr const char* kAcmeReader = "acme-reader-77aa01";
constexpr const char* kGlobexOperator = "globex-op-5d2b90";
constexpr const char* kSlow = "slow-key-000001";

std::string KeysFile(const std::string& dir) {
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/keys";
  std::ofstream out(path);
  out << "# tenant role hash [rate]\n"
      << "acme admin sha256:" << Sha256Hex(kAcmeAdmin) << "\n"
      << "acme reader sha256:" << Sha256Hex(kAcmeReader) << "\n"
      << "globex operator sha256:" << Sha256Hex(kGlobexOperator) << " 1000\n"
      << "globex reader sha256:" << Sha256Hex(kSlow) << " 2\n";
  return path;
}

class SecurityTest : public ServerTest {
 protected:
  void SetUp() override {
    dir_ = FreshDataDir("security");
    config_ = TestConfig(dir_);
    config_.api_keys = KeysFile(dir_ + "-keys");
    StartServer(config_);
    http_ = std::make_unique<httplib::Client>("127.0.0.1", server_->http_port());
    http_->set_read_timeout(60);
  }

  httplib::Result Rest(const std::string& method, const std::string& path, const char* key,
                       const std::string& body = "") {
    httplib::Headers headers;
    if (key) headers.emplace("Authorization", std::string("Bearer ") + key);
    if (method == "GET") return http_->Get(path.c_str(), headers);
    if (method == "DELETE") return http_->Delete(path.c_str(), headers);
    if (method == "PATCH") return http_->Patch(path.c_str(), headers, body, "application/json");
    return http_->Post(path.c_str(), headers, body, "application/json");
  }
  int RestStatus(const std::string& method, const std::string& path, const char* key, const std::string& body = "") {
    httplib::Result r = Rest(method, path, key, body);
    return r ? r->status : -1;
  }

  std::unique_ptr<grpc::ClientContext> As(const char* key) {
    auto ctx = Deadline();
    if (key) ctx->AddMetadata("authorization", std::string("Bearer ") + key);
    return ctx;
  }

  std::string dir_;
  ServerConfig config_;
  std::unique_ptr<httplib::Client> http_;
};

TEST_F(SecurityTest, KeysRolesAndTenantsOverRest) {
  const std::string yard = ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson");
  const std::string study = ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/case_study.geojson");
  // No key, a malformed header, an unknown key: 401 with the Bearer challenge.
  httplib::Result none = Rest("GET", "/v1/regions", nullptr);
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 401);
  EXPECT_EQ(none->get_header_value("WWW-Authenticate"), "Bearer");
  EXPECT_EQ(json::parse(none->body)["error"]["status"], "UNAUTHENTICATED");
  EXPECT_EQ(RestStatus("GET", "/v1/regions", "not-a-key"), 401);
  httplib::Headers basic = {{"Authorization", "Basic YWRtaW46YWRtaW4="}};
  EXPECT_EQ(http_->Get("/v1/regions", basic)->status, 401);
  // The probes stay open to the platform's health checks.
  EXPECT_EQ(RestStatus("GET", "/healthz", nullptr), 200);

  // Roles: a reader cannot upload; an operator cannot delete a region; an admin can.
  httplib::Result denied = Rest("POST", "/v1/regions", kAcmeReader, yard);
  ASSERT_TRUE(denied);
  EXPECT_EQ(denied->status, 403);
  EXPECT_NE(denied->body.find("CreateRegion: needs the operator role"), std::string::npos) << denied->body;
  httplib::Result acme_region = Rest("POST", "/v1/regions", kAcmeAdmin, study);
  ASSERT_EQ(acme_region->status, 200) << acme_region->body;
  const std::string acme_id = json::parse(acme_region->body)["id"];
  EXPECT_EQ(RestStatus("GET", "/v1/regions/" + acme_id, kAcmeReader), 200);

  // Tenants: acme's region does not exist for globex, in reads, lists, maps, plans and deletes.
  EXPECT_EQ(RestStatus("GET", "/v1/regions/" + acme_id, kGlobexOperator), 404);
  EXPECT_EQ(RestStatus("GET", "/v1/regions/" + acme_id + "/map", kGlobexOperator), 404);
  EXPECT_EQ(RestStatus("POST", "/v1/plans", kGlobexOperator, R"({"regionId": ")" + acme_id + R"(", "agents": 2})"),
            404);
  EXPECT_EQ(json::parse(Rest("GET", "/v1/regions", kGlobexOperator)->body)["regions"].size(), 0u);
  EXPECT_EQ(json::parse(Rest("GET", "/v1/regions", kAcmeReader)->body)["regions"].size(), 1u);

  // The same content uploaded by both: one id, two records; deleting acme's leaves globex's.
  httplib::Result acme_yard = Rest("POST", "/v1/regions", kAcmeAdmin, yard);
  httplib::Result globex_yard = Rest("POST", "/v1/regions", kGlobexOperator, yard);
  ASSERT_EQ(globex_yard->status, 200) << globex_yard->body;
  const std::string yard_id = json::parse(acme_yard->body)["id"];
  EXPECT_EQ(json::parse(globex_yard->body)["id"], yard_id);
  EXPECT_TRUE(json::parse(globex_yard->body)["created"].get<bool>());
  EXPECT_EQ(RestStatus("DELETE", "/v1/regions/" + yard_id, kGlobexOperator), 403);
  EXPECT_EQ(RestStatus("DELETE", "/v1/regions/" + yard_id, kAcmeAdmin), 200);
  EXPECT_EQ(RestStatus("GET", "/v1/regions/" + yard_id, kAcmeAdmin), 404);
  EXPECT_EQ(RestStatus("GET", "/v1/regions/" + yard_id, kGlobexOperator), 200);

  // Sessions: acme's session is NOT_FOUND to globex for every verb, and absent from its list.
  httplib::Result session = Rest("POST", "/v1/sessions", kAcmeAdmin,
                                 R"({"regionId": ")" + acme_id + R"(", "agents": [{"id": "a"}, {"id": "b"}]})");
  ASSERT_EQ(session->status, 200) << session->body;
  const std::string sid = json::parse(session->body)["id"];
  EXPECT_EQ(RestStatus("GET", "/v1/sessions/" + sid, kGlobexOperator), 404);
  EXPECT_EQ(RestStatus("PATCH", "/v1/sessions/" + sid, kGlobexOperator, R"({"leave": "a"})"), 404);
  EXPECT_EQ(RestStatus("POST", "/v1/sessions/" + sid + "/reports", kGlobexOperator,
                       R"({"reports": [{"agentId": "a", "position": {"x": 5, "y": 5}}]})"),
            404);
  EXPECT_EQ(RestStatus("GET", "/v1/sessions/" + sid + "/events", kGlobexOperator), 404);
  EXPECT_EQ(RestStatus("DELETE", "/v1/sessions/" + sid, kGlobexOperator), 404);
  EXPECT_EQ(RestStatus("DELETE", "/v1/sessions/" + sid, kAcmeReader), 403);
  EXPECT_EQ(json::parse(Rest("GET", "/v1/sessions", kGlobexOperator)->body)["sessions"].size(), 0u);
  EXPECT_EQ(json::parse(Rest("GET", "/v1/sessions", kAcmeReader)->body)["sessions"].size(), 1u);
  EXPECT_EQ(RestStatus("GET", "/v1/sessions/" + sid, kAcmeReader), 200);

  // After a restart the session resumes in its tenant, still invisible to the other.
  http_.reset();
  server_.reset();
  StartServer(config_);
  http_ = std::make_unique<httplib::Client>("127.0.0.1", server_->http_port());
  EXPECT_EQ(RestStatus("GET", "/v1/sessions/" + sid, kAcmeReader), 200);
  EXPECT_EQ(RestStatus("GET", "/v1/sessions/" + sid, kGlobexOperator), 404);
  EXPECT_EQ(json::parse(Rest("GET", "/v1/sessions", kGlobexOperator)->body)["sessions"].size(), 0u);
  EXPECT_EQ(RestStatus("DELETE", "/v1/sessions/" + sid, kAcmeAdmin), 200);
}

TEST_F(SecurityTest, KeysRolesAndTenantsOverGrpcAndRateLimits) {
  v1::CreateRegionRequest upload;
  upload.set_geojson(ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/case_study.geojson"));
  v1::Region region;
  EXPECT_EQ(client_->regions->CreateRegion(Deadline().get(), upload, &region).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(client_->regions->CreateRegion(As(kAcmeReader).get(), upload, &region).error_code(),
            grpc::StatusCode::PERMISSION_DENIED);
  ASSERT_TRUE(client_->regions->CreateRegion(As(kAcmeAdmin).get(), upload, &region).ok());

  v1::GetRegionRequest get;
  get.set_id(region.id());
  v1::Region got;
  EXPECT_TRUE(client_->regions->GetRegion(As(kAcmeReader).get(), get, &got).ok());
  EXPECT_EQ(client_->regions->GetRegion(As(kGlobexOperator).get(), get, &got).error_code(),
            grpc::StatusCode::NOT_FOUND);

  v1::CreateSessionRequest create;
  create.set_region_id(region.id());
  create.add_agents()->set_id("a");
  v1::Session session;
  EXPECT_EQ(client_->sessions->CreateSession(As(kGlobexOperator).get(), create, &session).error_code(),
            grpc::StatusCode::NOT_FOUND);
  ASSERT_TRUE(client_->sessions->CreateSession(As(kAcmeAdmin).get(), create, &session).ok());
  // Watching another tenant's session: NOT_FOUND; one's own: frames.
  v1::WatchSessionRequest watch;
  watch.set_id(session.id());
  v1::Frame frame;
  auto foreign_ctx = As(kGlobexOperator);
  auto foreign = client_->sessions->WatchSession(foreign_ctx.get(), watch);
  EXPECT_FALSE(foreign->Read(&frame));
  EXPECT_EQ(foreign->Finish().error_code(), grpc::StatusCode::NOT_FOUND);
  auto ctx = As(kAcmeReader);
  auto own = client_->sessions->WatchSession(ctx.get(), watch);
  EXPECT_TRUE(own->Read(&frame));
  EXPECT_EQ(frame.session_id(), session.id());
  ctx->TryCancel();
  // Driving is an operator's: a reader's Drive stream ends at once.
  auto reader_ctx = As(kAcmeReader);
  auto drive = client_->sessions->Drive(reader_ctx.get());
  EXPECT_FALSE(drive->Read(&frame));
  EXPECT_EQ(drive->Finish().error_code(), grpc::StatusCode::PERMISSION_DENIED);

  // The slow key allows 2 requests a second (a burst of 4): the 5th at once is refused.
  v1::ListRequest list;
  v1::ListRegionsResponse listed;
  int refused = 0;
  for (int i = 0; i < 8; ++i) {
    const grpc::Status s = client_->regions->ListRegions(As(kSlow).get(), list, &listed);
    if (s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) ++refused;
  }
  EXPECT_GE(refused, 3);
  EXPECT_LE(refused, 4);
  // And over REST the same key is refused with 429 until its bucket refills.
  EXPECT_EQ(RestStatus("GET", "/v1/regions", kSlow), 429);
  // Refilled at 2 a second: allowed again within about half a second (polled, 10 s at most).
  const auto refused_at = std::chrono::steady_clock::now();
  int status = 429;
  while (status == 429 && std::chrono::steady_clock::now() - refused_at < std::chrono::seconds(10)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    status = RestStatus("GET", "/v1/regions", kSlow);
  }
  EXPECT_EQ(status, 200);
}

TEST(ApiKeys, TheFileHoldsHashesAndErrorsNameTheLine) {
  EXPECT_TRUE(ApiKeys::Parse("acme admin sha256:" + Sha256Hex("k") + "\n", "keys").ok());
  absl::StatusOr<std::shared_ptr<ApiKeys>> plain = ApiKeys::Parse("# keys\nacme admin my-secret-key\n", "keys");
  ASSERT_FALSE(plain.ok());
  EXPECT_NE(plain.status().message().find("keys:2: the key must be given as sha256:"), std::string::npos)
      << plain.status();
  EXPECT_NE(ApiKeys::Parse("Acme admin sha256:" + Sha256Hex("k"), "f").status().message().find("tenant"),
            std::string::npos);
  EXPECT_NE(ApiKeys::Parse("acme root sha256:" + Sha256Hex("k"), "f").status().message().find("role \"root\""),
            std::string::npos);
  EXPECT_NE(ApiKeys::Parse("acme admin sha256:" + Sha256Hex("k") + " -1", "f").status().message().find("rate"),
            std::string::npos);
  EXPECT_FALSE(ApiKeys::Parse("# nothing\n", "f").ok());
  EXPECT_EQ(RequiredRole("GetRegion"), Role::kReader);
  EXPECT_EQ(RequiredRole("CreateSession"), Role::kOperator);
  EXPECT_EQ(RequiredRole("DeleteDensity"), Role::kAdmin);
  EXPECT_EQ(RequiredRole("GetMapMesh"), Role::kReader);
  EXPECT_EQ(RequiredRole("SomethingNew"), Role::kAdmin);
}

TEST(ApiKeys, WithoutKeysOnlyLoopbackUnlessInsecure) {
  ServerConfig c;
  c.host = "0.0.0.0";
  absl::Status s = ValidateServerConfig(c);
  EXPECT_TRUE(absl::IsInvalidArgument(s));
  EXPECT_NE(s.message().find("--host: 0.0.0.0 is not a loopback address"), std::string::npos) << s;
  c.insecure = true;
  EXPECT_TRUE(ValidateServerConfig(c).ok());
  c.insecure = false;
  c.api_keys = "/etc/covplan/keys";
  EXPECT_TRUE(ValidateServerConfig(c).ok());
  c.host = "127.0.0.1";
  c.api_keys.clear();
  EXPECT_TRUE(ValidateServerConfig(c).ok());
}

// A server without keys on loopback, as the main job runs it, against a browser page of another
// site: its cross-site requests (a text/plain POST needs no preflight) and DNS rebinding (a page
// whose name now resolves to 127.0.0.1 sends its own Host) are refused with 403; the server's
// own pages and clients that send no Origin are served.
std::string ErrorMessage(const std::string& response) {
  const json body = json::parse(BodyOf(response), nullptr, false);
  return body.is_object() && body.contains("error") ? body["error"].value("message", "") : "";
}

TEST_F(ServerTest, WithoutKeysPagesOfOtherSitesAreRefused) {
  StartServer("browser_guard");
  const int port = server_->http_port();
  const std::string self = "127.0.0.1:" + std::to_string(port);
  const std::string create = R"({"regionId": ")" + UploadYard() + R"(", "agents": [{"id": "a"}]})";
  auto post = [&](const std::string& headers, const std::string& type = "Content-Type: text/plain\r\n") {
    return Raw(port, "POST /v1/sessions HTTP/1.1\r\nConnection: close\r\n" + type +
                         "Content-Length: " + std::to_string(create.size()) + "\r\n" + headers + "\r\n" + create);
  };
  const std::string json_type = "Content-Type: application/json; charset=utf-8\r\n";
  std::string answer = post("Host: " + self + "\r\nOrigin: http://evil.example\r\n");
  EXPECT_EQ(StatusOf(answer), 403) << answer.substr(0, 300);
  EXPECT_NE(ErrorMessage(answer).find("origin: \"http://evil.example\" is another site"), std::string::npos) << answer;
  EXPECT_EQ(StatusOf(post("Host: " + self + "\r\nOrigin: null\r\n")), 403);
  answer = Raw(
      port, "GET /v1/regions HTTP/1.1\r\nHost: evil.example:" + std::to_string(port) + "\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(StatusOf(answer), 403) << answer.substr(0, 300);
  EXPECT_NE(ErrorMessage(answer).find("host: \"evil.example:"), std::string::npos) << answer;
  EXPECT_EQ(StatusOf(Raw(port, "GET /ui/ HTTP/1.1\r\nHost: evil.example\r\nConnection: close\r\n\r\n")), 403);
  // Nothing was created.
  answer = Raw(port, "GET /v1/sessions HTTP/1.1\r\nHost: " + self + "\r\nConnection: close\r\n\r\n");
  ASSERT_EQ(StatusOf(answer), 200) << answer.substr(0, 300);
  EXPECT_EQ(json::parse(BodyOf(answer)).value("sessions", json::array()).size(), 0u) << answer;
  // A body a page elsewhere can send without a preflight (text/plain, form data, no type) is
  // refused whatever its Origin says, before it is read.
  for (const std::string& type : {std::string("Content-Type: text/plain\r\n"), std::string(""),
                                  std::string("Content-Type: application/x-www-form-urlencoded\r\n"),
                                  std::string("Content-Type: multipart/form-data; boundary=x\r\n")}) {
    answer = post("Host: " + self + "\r\n", type);
    EXPECT_EQ(StatusOf(answer), 403) << type << answer.substr(0, 300);
    EXPECT_NE(ErrorMessage(answer).find("is not application/json"), std::string::npos) << answer;
  }
  // The server's own page (same origin), localhost, and a client without Origin are served.
  EXPECT_EQ(StatusOf(post("Host: " + self + "\r\nOrigin: http://" + self + "\r\n", json_type)), 200);
  EXPECT_EQ(StatusOf(post("Host: localhost:" + std::to_string(port) + "\r\n", json_type)), 200);
  EXPECT_EQ(StatusOf(post("Host: " + self + "\r\n", "Content-Type: application/geo+json\r\n")), 200);
  EXPECT_EQ(StatusOf(Raw(port, "GET /healthz HTTP/1.1\r\nHost: " + self + "\r\nConnection: close\r\n\r\n")), 200);
}

class TlsTest : public ServerTest {
 protected:
  ServerConfig TlsConfig(const std::string& name) {
    ServerConfig c = TestConfig(FreshDataDir(name));
    c.tls_cert = kTls + "server.pem";
    c.tls_key = kTls + "server.key";
    return c;
  }
  static std::shared_ptr<grpc::Channel> TlsChannel(int port, bool client_cert) {
    grpc::SslCredentialsOptions options;
    options.pem_root_certs = ReadFile(kTls + "ca.pem");
    if (client_cert) {
      options.pem_private_key = ReadFile(kTls + "client.key");
      options.pem_cert_chain = ReadFile(kTls + "client.pem");
    }
    return grpc::CreateChannel("localhost:" + std::to_string(port), grpc::SslCredentials(options));
  }
};

TEST_F(TlsTest, GrpcAndHttpsServeTlsAndRefusePlaintext) {
  // The test server's channel is plaintext: start without the helper's readiness client.
  absl::StatusOr<std::unique_ptr<CovplanServer>> server = CovplanServer::Start(TlsConfig("tls"));
  ASSERT_TRUE(server.ok()) << server.status();
  ASSERT_TRUE((*server)->WaitUntilReady(60));
  const int grpc_port = (*server)->grpc_port();
  auto stub = v1::Regions::NewStub(TlsChannel(grpc_port, false));
  v1::CreateRegionRequest upload;
  upload.set_geojson(ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson"));
  v1::Region region;
  grpc::Status s = stub->CreateRegion(Deadline().get(), upload, &region);
  ASSERT_TRUE(s.ok()) << s.error_message();
  // Plaintext to the TLS port fails.
  auto plain = v1::Regions::NewStub(
      grpc::CreateChannel("127.0.0.1:" + std::to_string(grpc_port), grpc::InsecureChannelCredentials()));
  v1::ListRegionsResponse listed;
  EXPECT_EQ(plain->ListRegions(Deadline(5).get(), v1::ListRequest(), &listed).error_code(),
            grpc::StatusCode::UNAVAILABLE);

  httplib::SSLClient https("localhost", (*server)->http_port());
  https.set_ca_cert_path((kTls + "ca.pem").c_str());
  https.enable_server_certificate_verification(true);
  httplib::Result got = https.Get(("/v1/regions/" + region.id()).c_str());
  ASSERT_TRUE(got) << httplib::to_string(got.error());
  EXPECT_EQ(got->status, 200);
  EXPECT_EQ(json::parse(got->body)["id"], region.id());
  httplib::Client plaintext("127.0.0.1", (*server)->http_port());
  plaintext.set_read_timeout(5);
  httplib::Result refused = plaintext.Get("/healthz");
  EXPECT_TRUE(!refused || refused->status != 200);
}

TEST_F(TlsTest, ClientCertificatesAreRequiredWhenAskedFor) {
  ServerConfig c = TlsConfig("mtls");
  c.tls_client_ca = kTls + "ca.pem";
  absl::StatusOr<std::unique_ptr<CovplanServer>> server = CovplanServer::Start(c);
  ASSERT_TRUE(server.ok()) << server.status();
  ASSERT_TRUE((*server)->WaitUntilReady(60));
  v1::ListRegionsResponse listed;
  auto without = v1::Regions::NewStub(TlsChannel((*server)->grpc_port(), false));
  EXPECT_EQ(without->ListRegions(Deadline(5).get(), v1::ListRequest(), &listed).error_code(),
            grpc::StatusCode::UNAVAILABLE);
  auto with = v1::Regions::NewStub(TlsChannel((*server)->grpc_port(), true));
  grpc::Status s = with->ListRegions(Deadline().get(), v1::ListRequest(), &listed);
  EXPECT_TRUE(s.ok()) << s.error_message();

  httplib::SSLClient no_cert("localhost", (*server)->http_port());
  no_cert.set_ca_cert_path((kTls + "ca.pem").c_str());
  EXPECT_FALSE(no_cert.Get("/healthz"));
  httplib::SSLClient cert("localhost", (*server)->http_port(), kTls + "client.pem", kTls + "client.key");
  cert.set_ca_cert_path((kTls + "ca.pem").c_str());
  httplib::Result ok = cert.Get("/healthz");
  ASSERT_TRUE(ok) << httplib::to_string(ok.error());
  EXPECT_EQ(ok->status, 200);
}

TEST(TlsConfig, UnreadableFilesAreNamed) {
  ServerConfig c = TestConfig(FreshDataDir("tls_bad"));
  c.tls_cert = kTls + "missing.pem";
  c.tls_key = kTls + "server.key";
  absl::StatusOr<std::unique_ptr<CovplanServer>> server = CovplanServer::Start(c);
  ASSERT_FALSE(server.ok());
  EXPECT_NE(server.status().message().find("--tls-cert"), std::string::npos) << server.status();
  c.tls_cert = kTls + "server.pem";
  c.tls_key.clear();
  EXPECT_NE(ValidateServerConfig(c).message().find("--tls-key"), std::string::npos);
}

}  // namespace
}  // namespace covplan::testing
