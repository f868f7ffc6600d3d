// REST calls' deadlines and cancellation (issue 27): four literal-search plans whose client left
// after a second ran on for 63 s on the workers, and gRPC reads waited behind them; a REST call
// had no deadline; a drain answered DEADLINE_EXCEEDED or 499. Here a client that closes its
// connection stops its plan and frees the worker, X-Request-Timeout and --http-deadline-s stop
// it with 504, a malformed timeout is refused by name, and a drain answers 503 UNAVAILABLE.
#include <httplib.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <future>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "server/test_server.h"
#include "testing/raw_http.h"

namespace covplan::testing {
namespace {

using nlohmann::json;

class RestDeadlineTest : public ServerTest {
 protected:
  void Start(double deadline_s = 600) {
    ServerConfig c = TestConfig(FreshDataDir("rest_deadline"));
    c.http_deadline_s = deadline_s;
    c.default_vertices = 4000;
    StartServer(c);
    region_ = UploadYard();
    ASSERT_FALSE(region_.empty());
  }
  // A plan that takes minutes: the literal search over 400 rotations for 16 agents.
  std::string LongPlan(const std::string& headers = "") const {
    const std::string body = json({{"regionId", region_},
                                   {"agents", 16},
                                   {"strategy", "sectorial"},
                                   {"parameters", {{"search", "literal"}, {"kStar", 400}}}})
                                 .dump();
    return "POST /v1/plans HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n" + headers +
           "Content-Length: " + std::to_string(body.size()) + "\r\nConnection: close\r\n\r\n" + body;
  }
  // The count of REST CreatePlan calls answered with `code`, from /metrics.
  int Answered(const std::string& code) const {
    const std::string metrics =
        Raw(server_->http_port(), "GET /metrics HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
    const std::string key = "covplan_requests_total{transport=\"http\",method=\"CreatePlan\",code=\"" + code + "\"} ";
    const size_t at = metrics.find(key);
    return at == std::string::npos ? 0 : std::atoi(metrics.c_str() + at + key.size());
  }
  std::string region_;
};

TEST_F(RestDeadlineTest, APlanWhoseClientLeavesStopsAndFreesTheWorkers) {
  Start();
  std::vector<int> clients;
  for (int i = 0; i < 4; ++i) {  // as many as the workers
    const int fd = Connect(server_->http_port());
    ASSERT_GE(fd, 0);
    ASSERT_TRUE(SendAll(fd, LongPlan()));
    clients.push_back(fd);
  }
  std::this_thread::sleep_for(std::chrono::seconds(1));
  for (int fd : clients) ::close(fd);
  // Every plan stops as cancelled (499: nobody reads it), and the workers answer again: a map
  // read, which runs on them, within a deadline far shorter than the plans' minutes.
  const auto waiting = std::chrono::steady_clock::now();
  while (Answered("CANCELLED") < 4 && std::chrono::steady_clock::now() - waiting < std::chrono::seconds(60)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(Answered("CANCELLED"), 4);
  v1::GetMapRequest map;
  map.set_region_id(region_);
  v1::MapSummary summary;
  const grpc::Status s = client_->regions->GetMap(Deadline(30).get(), map, &summary);
  EXPECT_TRUE(s.ok()) << s.error_message();
}

TEST_F(RestDeadlineTest, TheRequestsTimeoutStopsItsPlanWith504AndAMalformedOneIsRefused) {
  Start();
  std::string answer = Raw(server_->http_port(), LongPlan("X-Request-Timeout: 1\r\n"), 120);
  EXPECT_EQ(StatusOf(answer), 504) << answer.substr(0, 400);
  EXPECT_EQ(json::parse(BodyOf(answer))["error"]["status"], "DEADLINE_EXCEEDED") << answer;
  for (const char* bad : {"soon", "-1", "0", "nan"}) {
    answer = Raw(server_->http_port(), LongPlan(std::string("X-Request-Timeout: ") + bad + "\r\n"));
    EXPECT_EQ(StatusOf(answer), 400) << bad << ": " << answer.substr(0, 400);
    EXPECT_NE(BodyOf(answer).find("x-request-timeout: must be a number of seconds above 0"), std::string::npos)
        << answer;
  }
}

TEST_F(RestDeadlineTest, TheServersDeadlineStopsAPlanWhateverTheRequestAsks) {
  Start(/*deadline_s=*/1);
  const std::string answer = Raw(server_->http_port(), LongPlan("X-Request-Timeout: 1000\r\n"), 120);
  EXPECT_EQ(StatusOf(answer), 504) << answer.substr(0, 400);
  EXPECT_EQ(Answered("DEADLINE_EXCEEDED"), 1);
}

TEST_F(RestDeadlineTest, ADrainAnswersUnavailable) {
  Start();
  std::future<std::string> plan =
      std::async(std::launch::async, [this] { return Raw(server_->http_port(), LongPlan(), 120); });
  std::this_thread::sleep_for(std::chrono::seconds(1));
  server_->Drain();
  const std::string answer = plan.get();
  EXPECT_EQ(StatusOf(answer), 503) << answer.substr(0, 400);
  EXPECT_EQ(json::parse(BodyOf(answer))["error"]["status"], "UNAVAILABLE") << answer;
  EXPECT_NE(BodyOf(answer).find("server is shutting down"), std::string::npos) << answer;
}

}  // namespace
}  // namespace covplan::testing
