// Quotas per tenant (issue 27: one tenant's reader key holding --max-streams event streams made
// another tenant's Drive RESOURCE_EXHAUSTED and its CreateSession 429): the counts and their
// refusals, the API keys file's quota fields, and a real server where a tenant at each of its
// quotas (sessions, streams, plans) is refused by name while another tenant is served.
#include "covplan/server/tenant_quotas.h"

#include <httplib.h>
#include <poll.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "covplan/server/api_keys.h"
#include "server/test_server.h"
#include "testing/raw_http.h"

namespace covplan::testing {
namespace {

using nlohmann::json;

TEST(TenantQuotasTest, CountsEachKindPerTenantAndNamesTheQuotaWhenFull) {
  TenantQuotas quotas({2, 3, 1});
  quotas.Set("big", {10, 10, 5});
  EXPECT_TRUE(quotas.Acquire(QuotaKind::kPlans, "acme").ok());
  const absl::Status full = quotas.Acquire(QuotaKind::kPlans, "acme");
  EXPECT_EQ(full.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(full.message(),
            "plans: tenant acme holds its quota of 1 plans running; end one, or raise it on the tenant's key line "
            "(plans=N in the API keys file)");
  EXPECT_TRUE(quotas.Acquire(QuotaKind::kPlans, "globex").ok());  // another tenant's own
  EXPECT_TRUE(quotas.Acquire(QuotaKind::kStreams, "acme").ok());  // another kind
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(quotas.Acquire(QuotaKind::kPlans, "big").ok()) << i;
  EXPECT_FALSE(quotas.Acquire(QuotaKind::kPlans, "big").ok());
  quotas.Release(QuotaKind::kPlans, "acme");
  EXPECT_EQ(quotas.Held(QuotaKind::kPlans, "acme"), 0);
  EXPECT_TRUE(quotas.Acquire(QuotaKind::kPlans, "acme").ok());
  // Counted by the caller.
  EXPECT_TRUE(quotas.Check(QuotaKind::kSessions, "acme", 1).ok());
  EXPECT_NE(quotas.Check(QuotaKind::kSessions, "acme", 2).message().find("quota of 2 live sessions"),
            std::string::npos);
  // The default tenant (no keys) has only the global caps.
  for (int i = 0; i < 100; ++i) EXPECT_TRUE(quotas.Acquire(QuotaKind::kPlans, "").ok());
  EXPECT_TRUE(quotas.Check(QuotaKind::kSessions, "", 1000).ok());
}

TEST(TenantQuotasTest, TheKeysFileSetsATenantsQuotasOnItsLines) {
  const std::string hash = "sha256:" + Sha256Hex("k");
  absl::StatusOr<std::shared_ptr<ApiKeys>> keys =
      ApiKeys::Parse("acme operator " + hash + " 100 sessions=4 plans=1\nacme reader " + hash +
                         " streams=20\nglobex operator " + hash + "\n",
                     "keys");
  ASSERT_TRUE(keys.ok()) << keys.status();
  const ApiKeys::KeyQuotas& acme = (*keys)->quotas().at("acme");
  EXPECT_EQ(acme.sessions, 4);
  EXPECT_EQ(acme.streams, 20);
  EXPECT_EQ(acme.plans, 1);
  EXPECT_FALSE((*keys)->quotas().at("globex").sessions.has_value());
  for (const auto& [line, message] : std::vector<std::pair<std::string, std::string>>{
           {"acme operator " + hash + " sessions=0",
            "keys:1: sessions: must be a whole number, 1 to 1000000, got \"0\""},
           {"acme operator " + hash + " plans=x", "plans: must be a whole number"},
           {"acme operator " + hash + " cpu=3", "unexpected \"cpu=3\"; after the key: [<rate>] [sessions=N]"},
           {"acme operator " + hash + " 10 20", "unexpected \"20\""},
           {"acme operator " + hash + " plans=1\nacme reader " + hash + " plans=2",
            "keys:2: tenant acme's plans quota is 2 here and 1 on an earlier line"}}) {
    absl::StatusOr<std::shared_ptr<ApiKeys>> bad = ApiKeys::Parse(line, "keys");
    ASSERT_FALSE(bad.ok()) << line;
    EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(bad.status().message().find(message), std::string::npos) << bad.status();
  }
}

constexpr const char* kAcme = "acme-op-31f5";
constexpr const char* kGlobex = "globex-op-77c2";

class TenantQuotaServerTest : public ServerTest {
 protected:
  void SetUp() override {
    ServerConfig c = TestConfig(FreshDataDir("tenant_quotas"));
    std::filesystem::create_directories(c.data_dir);
    c.api_keys = c.data_dir + "/keys";
    std::ofstream(c.api_keys) << "acme operator sha256:" << Sha256Hex(kAcme) << " 1000 sessions=1 streams=3 plans=1\n"
                              << "globex operator sha256:" << Sha256Hex(kGlobex) << " 1000\n";
    c.default_vertices = 3000;
    StartServer(c);
    port_ = server_->http_port();
  }
  std::string Request(const char* key, const std::string& method, const std::string& path,
                      const std::string& body = "") const {
    return method + " " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " + key +
           "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
           "\r\nConnection: close\r\n\r\n" + body;
  }
  json Call(const char* key, const std::string& method, const std::string& path, const std::string& body,
            int expect) const {
    const std::string answer = Raw(port_, Request(key, method, path, body), 60);
    EXPECT_EQ(StatusOf(answer), expect) << method << " " << path << ": " << answer.substr(0, 400);
    return json::parse(BodyOf(answer), nullptr, false);
  }
  // An event stream opened with `key`: its socket once the answer's header says `status`.
  int OpenEvents(const char* key, const std::string& session, int* status) const {
    const int fd = Connect(port_);
    SendAll(fd, Request(key, "GET", "/v1/sessions/" + session + "/events"));
    std::string head;
    char c = 0;
    while (head.find("\r\n\r\n") == std::string::npos && ::read(fd, &c, 1) == 1) head += c;
    *status = StatusOf(head);
    return fd;
  }
  std::string Region(const char* key) const {
    const json region = Call(
        key, "POST", "/v1/regions",
        json({{"geojson", ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson")}, {"buildMap", false}})
            .dump(),
        200);
    return region.value("id", "");
  }
  int port_ = 0;
};

TEST_F(TenantQuotaServerTest, ATenantAtItsQuotasIsRefusedByNameWhileAnotherIsServed) {
  const std::string acme_region = Region(kAcme);
  const std::string globex_region = Region(kGlobex);
  auto session_body = [&](const std::string& region) {
    return json({{"regionId", region}, {"agents", {{{"id", "a"}}}}, {"targetVertices", 3000}}).dump();
  };
  // Sessions: acme's quota is 1.
  const std::string acme_session = Call(kAcme, "POST", "/v1/sessions", session_body(acme_region), 200).value("id", "");
  json refused = Call(kAcme, "POST", "/v1/sessions", session_body(acme_region), 429);
  EXPECT_NE(refused.dump().find("sessions: tenant acme holds its quota of 1 live sessions"), std::string::npos)
      << refused.dump();
  const std::string globex_session =
      Call(kGlobex, "POST", "/v1/sessions", session_body(globex_region), 200).value("id", "");
  // Streams: acme's quota is 3; globex opens its own past them.
  std::vector<int> acme_streams;
  for (int i = 0; i < 3; ++i) {
    int status = 0;
    acme_streams.push_back(OpenEvents(kAcme, acme_session, &status));
    EXPECT_EQ(status, 200) << i;
  }
  int status = 0;
  int fd = OpenEvents(kAcme, acme_session, &status);
  EXPECT_EQ(status, 429);
  const std::string body = ReadUntilClose(fd, 5);
  ::close(fd);
  EXPECT_NE(body.find("streams: tenant acme holds its quota of 3 open streams"), std::string::npos) << body;
  const int globex_stream = OpenEvents(kGlobex, globex_session, &status);
  EXPECT_EQ(status, 200);
  ::close(globex_stream);
  // A stream closed gives its slot back.
  ::close(acme_streams.back());
  acme_streams.pop_back();
  const auto waiting = std::chrono::steady_clock::now();
  do {
    fd = OpenEvents(kAcme, acme_session, &status);
    if (status != 200) ::close(fd);
  } while (status != 200 && std::chrono::steady_clock::now() - waiting < std::chrono::seconds(10));
  EXPECT_EQ(status, 200);
  acme_streams.push_back(fd);
  for (int s : acme_streams) ::close(s);
  // Plans: acme's quota is 1. A long one holds it (the literal search over 400 rotations).
  const std::string long_plan = json({{"regionId", acme_region},
                                      {"agents", 16},
                                      {"strategy", "sectorial"},
                                      {"parameters", {{"search", "literal"}, {"kStar", 400}}}})
                                    .dump();
  int running = Connect(port_);
  ASSERT_TRUE(SendAll(running, Request(kAcme, "POST", "/v1/plans", long_plan)));
  // A probe that holds the quota only for an instant (a plan of a region nobody has: 404 once
  // admitted) is answered 404 until the long plan holds the quota, then 429 by name. Should the
  // long plan have met a probe's instant (its answer is then already there), it is sent again.
  const std::string probe = json({{"regionId", "rgn_0000000000000000"}, {"agents", 2}}).dump();
  std::string answer;
  const auto started = std::chrono::steady_clock::now();
  do {
    pollfd p = {running, POLLIN, 0};
    if (::poll(&p, 1, 0) == 1) {
      ::close(running);
      running = Connect(port_);
      ASSERT_TRUE(SendAll(running, Request(kAcme, "POST", "/v1/plans", long_plan)));
    }
    answer = Raw(port_, Request(kAcme, "POST", "/v1/plans", probe), 60);
  } while (StatusOf(answer) == 404 && std::chrono::steady_clock::now() - started < std::chrono::seconds(30));
  EXPECT_EQ(StatusOf(answer), 429) << answer.substr(0, 400);
  EXPECT_NE(BodyOf(answer).find("plans: tenant acme holds its quota of 1 plans running"), std::string::npos) << answer;
  const json plan =
      Call(kGlobex, "POST", "/v1/plans",
           json({{"regionId", globex_region}, {"agents", 2}, {"parameters", {{"kStar", 2}}}}).dump(), 200);
  EXPECT_EQ(plan.value("agents", 0), 2) << plan.dump().substr(0, 200);
  ::close(running);  // the long plan stops (its client left) and gives the quota back
  const auto stopping = std::chrono::steady_clock::now();
  do {
    answer = Raw(port_, Request(kAcme, "POST", "/v1/plans", probe), 60);
  } while (StatusOf(answer) == 429 && std::chrono::steady_clock::now() - stopping < std::chrono::seconds(60));
  EXPECT_EQ(StatusOf(answer), 404) << answer.substr(0, 400);
}

}  // namespace
}  // namespace covplan::testing
