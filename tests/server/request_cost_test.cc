// What one request or stream may cost the server, against a real one: the reproducers of issue 27
// (a report request of 300,000 reports, a Drive stream that sends faster than it reads, bodies
// sent by callers without a key). Each is answered with its own error at once and leaves the
// server's memory where it was; no figure here is a latency bound.
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "server/test_server.h"
#include "testing/raw_http.h"

namespace covplan::testing {
namespace {

using nlohmann::json;

// This process's resident memory, MiB (the server runs in it).
double RssMib() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024;
  }
  return -1;
}

// n reports of agent `agent` at (x, y), as the REST route takes them.
std::string ReportsJson(int n, const std::string& agent, double x = 10, double y = 10) {
  std::string out = "{\"reports\": [";
  for (int i = 0; i < n; ++i) {
    if (i) out += ",";
    out += "{\"agentId\": \"" + agent + "\", \"position\": {\"x\": " + std::to_string(x) +
           ", \"y\": " + std::to_string(y) + "}}";
  }
  return out + "]}";
}

// n reports of agent a at (10, 10) for `session`, as gRPC takes them.
v1::DriveRequest DriveReports(const std::string& session, int n) {
  v1::DriveRequest request;
  request.set_session_id(session);
  for (int i = 0; i < n; ++i) {
    v1::AgentReport* r = request.add_reports();
    r->set_agent_id("a");
    r->mutable_position()->set_x(10);
    r->mutable_position()->set_y(10);
  }
  return request;
}

class RequestCostTest : public ServerTest {
 protected:
  void Start(const ServerConfig& config) {
    // A client whose body the server stopped reading gets EPIPE, not a signal.
    std::signal(SIGPIPE, SIG_IGN);
    StartServer(config);
    http_ = std::make_unique<httplib::Client>("127.0.0.1", server_->http_port());
    http_->set_read_timeout(60);
  }

  // A session of agents a, b, c, d on the yard (the limit of a message: 16 reports).
  std::string FourAgentSession(double rate_hz = 10) {
    v1::CreateSessionRequest create;
    create.set_region_id(UploadYard());
    for (const char* id : {"a", "b", "c", "d"}) create.add_agents()->set_id(id);
    create.set_rate_hz(rate_hz);
    v1::Session session;
    const grpc::Status s = client_->sessions->CreateSession(Deadline().get(), create, &session);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return session.id();
  }

  std::unique_ptr<httplib::Client> http_;
};

TEST_F(RequestCostTest, AReportRequestPastItsLimitIsRefusedWholeBeforeItCostsAnything) {
  Start(TestConfig(FreshDataDir("cost_reports")));
  const std::string session = FourAgentSession();
  const std::string path = "/v1/sessions/" + session + "/reports";

  httplib::Result ok = http_->Post(path.c_str(), ReportsJson(16, "a"), "application/json");
  ASSERT_TRUE(ok);
  ASSERT_EQ(ok->status, 200) << ok->body;
  EXPECT_EQ(json::parse(ok->body)["results"].size(), 16u);

  httplib::Result over = http_->Post(path.c_str(), ReportsJson(17, "a"), "application/json");
  ASSERT_TRUE(over);
  EXPECT_EQ(over->status, 400) << over->body;
  const std::string message = json::parse(over->body)["error"]["message"];
  EXPECT_NE(message.find("reports: 17 in one message"), std::string::npos) << message;
  EXPECT_NE(message.find("a session of 4 agents takes at most 16"), std::string::npos) << message;

  // The body: 300,000 reports (13 MB) answered 200 after 5.5 s with a 45 MB reply and
  // RSS +926 MiB. Now its length alone refuses it (413), before a byte of it is read.
  // Sent on a raw socket from one string made beforehand, so that the client copies nothing and
  // the process's RSS is the server's (an HTTP library's copies, kept by ASan's quarantine, grew
  // it by 68 MiB).
  const std::string huge = ReportsJson(300000, "x");
  ASSERT_GT(huge.size(), 13u << 20);
  const std::string head = "POST " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n" +
                           "Content-Length: " + std::to_string(huge.size()) + "\r\n\r\n";
  const double before = RssMib();
  const int fd = Connect(server_->http_port());
  ASSERT_GE(fd, 0);
  SendAll(fd, head);
  SendAll(fd, huge);  // drained and dropped after the answer, or cut off
  const std::string refused = ReadUntilClose(fd, 30);
  ::close(fd);
  EXPECT_EQ(StatusOf(refused), 413) << refused.substr(0, 300);
  EXPECT_NE(BodyOf(refused).find("body: larger than 4194304 bytes"), std::string::npos) << refused.substr(0, 300);
  EXPECT_LT(RssMib() - before, 64) << "MiB grown while refusing one body";

  // gRPC's unary Report: the same limit, its own code.
  v1::DriveRequest request = DriveReports(session, 17);
  v1::ReportResponse response;
  grpc::Status st = client_->sessions->Report(Deadline().get(), request, &response);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_NE(st.error_message().find("reports: 17 in one message"), std::string::npos) << st.error_message();
  while (request.reports_size() < 5000) *request.add_reports() = request.reports(0);
  st = client_->sessions->Report(Deadline().get(), request, &response);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_NE(st.error_message().find("reports: 5000 in one message"), std::string::npos) << st.error_message();

  // The session goes on and takes reports within its limit.
  ok = http_->Post(path.c_str(), ReportsJson(1, "b", 12, 12), "application/json");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200) << ok->body;
}

TEST_F(RequestCostTest, ADriveMessagePastItsLimitGetsOneResultAndTheStreamGoesOn) {
  Start(TestConfig(FreshDataDir("cost_drive")));
  const std::string session = FourAgentSession(20);
  auto ctx = Deadline(60);
  auto stream = client_->sessions->Drive(ctx.get());
  v1::DriveRequest message = DriveReports(session, 17);
  ASSERT_TRUE(stream->Write(message));
  // Past any session's limit and for another session: still one result, not 5000.
  v1::DriveRequest wrong = message;
  wrong.set_session_id("ses_nothere");
  while (wrong.reports_size() < 5000) *wrong.add_reports() = wrong.reports(0);
  ASSERT_TRUE(stream->Write(wrong));
  v1::DriveRequest good;
  *good.add_reports() = message.reports(0);
  ASSERT_TRUE(stream->Write(good));

  std::vector<v1::ReportResult> results;
  v1::Frame frame;
  while (results.size() < 3 && stream->Read(&frame)) {
    for (const v1::ReportResult& r : frame.report_results()) results.push_back(r);
  }
  ASSERT_EQ(results.size(), 3u);
  EXPECT_EQ(results[0].message(), 1);
  EXPECT_EQ(results[0].index(), -1);
  EXPECT_EQ(results[0].outcome(), v1::REPORT_REJECTED);
  EXPECT_NE(results[0].error().find("reports: 17 in one message"), std::string::npos) << results[0].error();
  EXPECT_EQ(results[1].message(), 2);
  EXPECT_EQ(results[1].index(), -1);
  EXPECT_NE(results[1].error().find("reports: 5000 in one message; a message takes at most 4096"), std::string::npos)
      << results[1].error();
  EXPECT_EQ(results[2].message(), 3);
  EXPECT_EQ(results[2].index(), 0);
  EXPECT_EQ(results[2].outcome(), v1::REPORT_ACCEPTED) << results[2].error();
  stream->WritesDone();
  while (stream->Read(&frame)) {
  }
  EXPECT_TRUE(stream->Finish().ok());
}

TEST_F(RequestCostTest, ADriveStreamThatSendsFasterThanItReadsKeepsAFramesWorthOfResults) {
  // The stream: 40 messages of 400,000 reports never read took RSS from 98 MB to 3.8 GB.
  // Now a message takes at most 4 reports an agent, and a frame carries at most 8192 results: the
  // oldest past that are dropped and counted (report_results_dropped), so none is lost unsaid.
  Start(TestConfig(FreshDataDir("cost_unread")));
  const std::string session = FourAgentSession(0.5);  // a frame every 2 s
  auto ctx = Deadline(120);
  auto stream = client_->sessions->Drive(ctx.get());
  constexpr int kMessages = 2000, kPerMessage = 16;
  v1::DriveRequest message;
  message.set_session_id(session);
  for (int i = 0; i < kPerMessage; ++i) message.add_reports()->set_agent_id("nobody");  // each rejected
  for (int i = 0; i < kMessages; ++i) ASSERT_TRUE(stream->Write(message)) << "message " << i + 1;
  int64_t carried = 0, dropped = 0, most = 0;
  v1::Frame frame;
  while (carried + dropped < int64_t{kMessages} * kPerMessage && stream->Read(&frame)) {
    carried += frame.report_results_size();
    dropped += frame.report_results_dropped();
    most = std::max<int64_t>(most, frame.report_results_size());
  }
  EXPECT_EQ(carried + dropped, int64_t{kMessages} * kPerMessage) << "every result carried or counted";
  EXPECT_LE(most, 8192);
  EXPECT_GT(dropped, 0) << "32,000 results within a few 2 s frames: some frame had more than 8192";
  stream->WritesDone();
  ctx->TryCancel();
  stream->Finish();
}

TEST_F(RequestCostTest, ACallerWithoutAKeyIsRefusedBeforeItsBodyIsRead) {
  ServerConfig config = TestConfig(FreshDataDir("cost_keys"));
  const std::string keys = config.data_dir + "-keys";
  std::filesystem::create_directories(keys);
  {
    std::ofstream out(keys + "/keys");
    out << "acme reader sha256:" << Sha256Hex("reader-key-0001") << "\n";
  }
  config.api_keys = keys + "/keys";
  Start(config);
  const int port = server_->http_port();

  // Only the header of a 15 MB upload: the answer comes without the body (before, the server
  // waited for all of it, then checked the key).
  const std::string head =
      "POST /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
      "Content-Length: 15000000\r\n";
  std::string answer = Raw(port, head + "\r\n", 10);
  EXPECT_EQ(StatusOf(answer), 401) << answer.substr(0, 300);
  EXPECT_EQ(HeaderOf(answer, "WWW-Authenticate"), "Bearer");
  EXPECT_NE(BodyOf(answer).find("authorization: missing"), std::string::npos) << answer;
  // A reader's key may not upload: 403, and no 100 Continue asked the client for the body.
  answer = Raw(port, head + "Authorization: Bearer reader-key-0001\r\nExpect: 100-continue\r\n\r\n", 10);
  EXPECT_EQ(StatusOf(answer), 403) << answer.substr(0, 300);
  EXPECT_NE(BodyOf(answer).find("operator"), std::string::npos) << answer;

  // The 48 connections without a key, each sending 15 MiB, took RSS from 33 to 753 MiB.
  const std::string body(15 << 20, 'x');
  const double before = RssMib();
  std::vector<std::thread> senders;
  std::vector<int> statuses(48, 0);
  for (int i = 0; i < 48; ++i) {
    senders.emplace_back([&, i] {
      const int fd = Connect(port);
      if (fd < 0) return;
      SendAll(fd, "POST /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: " + std::to_string(body.size()) +
                      "\r\n\r\n");
      SendAll(fd, body);  // the server stops taking it: the send fails
      statuses[i] = StatusOf(ReadUntilClose(fd, 10));
      ::close(fd);
    });
  }
  for (std::thread& t : senders) t.join();
  for (int i = 0; i < 48; ++i) EXPECT_EQ(statuses[i], 401) << "connection " << i;
  EXPECT_LT(RssMib() - before, 100) << "MiB grown by 48 refused 15 MiB bodies";

  // The server serves a caller with a key.
  answer = Raw(port,
               "GET /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\nAuthorization: Bearer "
               "reader-key-0001\r\n\r\n");
  EXPECT_EQ(StatusOf(answer), 200) << answer.substr(0, 300);
}

// Issue 27: a 700 x 700 raster density's four concurrent plans peaked at 12.3 GB. A raster's
// cells are bounded (--max-raster-cells), stored or given inline with a plan.
TEST_F(RequestCostTest, ARasterDensityPastTheCellLimitIsRefusedByName) {
  ServerConfig config = TestConfig(FreshDataDir("cost_raster"));
  config.max_raster_cells = 100;
  Start(config);
  auto raster = [](int w, int h) {
    return json(
        {{"raster",
          {{"bounds", {0, 0, 120, 60}}, {"width", w}, {"height", h}, {"values", std::vector<double>(w * h, 1.0)}}}});
  };
  httplib::Result ok = http_->Post("/v1/densities", raster(10, 10).dump(), "application/json");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200) << ok->body;
  httplib::Result over = http_->Post("/v1/densities", raster(11, 10).dump(), "application/json");
  ASSERT_TRUE(over);
  EXPECT_EQ(over->status, 400) << over->body;
  EXPECT_NE(
      over->body.find("density: a raster of 11 x 10 = 110 cells, more than the server's 100 (--max-raster-cells)"),
      std::string::npos)
      << over->body;
  httplib::Result plan =
      http_->Post("/v1/plans", json({{"regionId", UploadYard()}, {"agents", 2}, {"density", raster(20, 20)}}).dump(),
                  "application/json");
  ASSERT_TRUE(plan);
  EXPECT_EQ(plan->status, 400) << plan->body;
  EXPECT_NE(plan->body.find("--max-raster-cells"), std::string::npos) << plan->body;
}

// A plan's model refines the density's elements within --max-mass-elements (its memory): a
// budget near the mesh's one a triangle leaves a larger quadrature error, which the plan states.
TEST_F(RequestCostTest, TheDensityElementBudgetBoundsAPlansModelAndItsErrorIsStated) {
  constexpr int kN = 64;
  std::vector<double> values(kN * kN);
  for (int i = 0; i < kN * kN; ++i) values[i] = 1 + 40 * ((i * 7919) % 13 == 0) + (i % kN) * 0.1;  // sharp spikes
  const json raster = {{"raster", {{"bounds", {0, 0, 120, 60}}, {"width", kN}, {"height", kN}, {"values", values}}}};
  double error[2] = {0, 0};
  int i = 0;
  for (int budget : {10000, 100000}) {
    ServerConfig config = TestConfig(FreshDataDir("cost_elements_" + std::to_string(budget)));
    config.max_mass_elements = budget;
    Start(config);
    httplib::Result plan = http_->Post(
        "/v1/plans",
        json({{"regionId", UploadYard()}, {"agents", 2}, {"targetVertices", 3000}, {"density", raster}}).dump(),
        "application/json");
    ASSERT_TRUE(plan);
    ASSERT_EQ(plan->status, 200) << plan->body;
    error[i++] = json::parse(plan->body).value("massError", 0.0);
    server_.reset();
  }
  EXPECT_GT(error[0], 0);
  EXPECT_GT(error[0], 2 * error[1]) << "the budget of 10000 elements: " << error[0] << ", of 100000: " << error[1];
  std::printf("mass error with 10000 elements %.3g, with 100000 %.3g\n", error[0], error[1]);
}

// Issue 27: 40 concurrent UploadRegion streams of 16 MiB held 1003 MiB. Upload streams are
// bounded in number (--max-uploads) and every upload part and request body comes out of one
// budget (--max-buffered-mb): past either the caller gets RESOURCE_EXHAUSTED / 429 by name,
// and what was held is given back.
TEST_F(RequestCostTest, UploadsAndBodiesBeingReceivedAreBoundedInNumberAndBytes) {
  ServerConfig config = TestConfig(FreshDataDir("cost_uploads"));
  config.max_uploads = 2;
  config.max_buffered_mb = 3;
  Start(config);
  // Two streams open (nothing sent yet) hold the two slots: a third is refused.
  std::vector<std::unique_ptr<grpc::ClientContext>> contexts;
  std::vector<std::unique_ptr<grpc::ClientWriter<v1::UploadChunk>>> writers;
  std::vector<v1::Region> replies(3);
  auto uploads_open = [this] {
    const std::string metrics =
        Raw(server_->http_port(), "GET /metrics HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
    const size_t at = metrics.find("\ncovplan_uploads_open ");
    return at == std::string::npos ? -1 : std::atoi(metrics.c_str() + at + 22);
  };
  for (int i = 0; i < 3; ++i) {
    contexts.push_back(Deadline(30));
    writers.push_back(client_->regions->UploadRegion(contexts.back().get(), &replies[i]));
    const auto waiting = std::chrono::steady_clock::now();
    while (i < 2 && uploads_open() != i + 1 && std::chrono::steady_clock::now() - waiting < std::chrono::seconds(10)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  // The refused one ends by itself; the first two wait for their parts.
  writers[2]->WritesDone();
  grpc::Status third = writers[2]->Finish();
  EXPECT_EQ(third.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << third.error_message();
  EXPECT_NE(third.error_message().find("2 uploads are in progress, the server's limit"), std::string::npos)
      << third.error_message();
  // Parts past the byte budget (3 MiB, the bodies and parts of both transports together).
  v1::UploadChunk part;
  part.set_data(std::string(1 << 20, ' '));
  bool open = true;
  for (int i = 0; i < 4 && open; ++i) open = writers[0]->Write(part);
  writers[0]->WritesDone();
  grpc::Status over = writers[0]->Finish();
  EXPECT_EQ(over.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << over.error_message();
  EXPECT_NE(over.error_message().find("hold the server's 3 MiB for them"), std::string::npos) << over.error_message();
  // Its bytes and its slot are given back: a whole upload goes through on the freed slot.
  writers[1]->WritesDone();
  (void)writers[1]->Finish();  // an empty upload: refused as no region, which is not the point
  auto ctx = Deadline(30);
  v1::Region region;
  auto writer = client_->regions->UploadRegion(ctx.get(), &region);
  v1::UploadChunk whole;
  whole.set_data(ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson"));
  ASSERT_TRUE(writer->Write(whole));
  writer->WritesDone();
  const grpc::Status uploaded = writer->Finish();
  EXPECT_TRUE(uploaded.ok()) << uploaded.error_message();

  // REST: a body's declared length is taken from the budget before it is read. Two of 1.4 MiB
  // whose bodies have not come yet hold 2.8 of the 3 MiB: a third is refused at once, 429.
  const std::string head =
      "POST /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
      "Content-Length: 1468006\r\n\r\n";
  const int port = server_->http_port();
  std::vector<int> waiting;
  for (int i = 0; i < 2; ++i) {
    waiting.push_back(Connect(port));
    ASSERT_TRUE(SendAll(waiting.back(), head));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // both headers read
  std::string answer = Raw(port, head, 10);
  EXPECT_EQ(StatusOf(answer), 429) << answer.substr(0, 300);
  EXPECT_NE(BodyOf(answer).find("the request bodies being received hold the server's 3 MiB"), std::string::npos)
      << answer;
  for (int fd : waiting) ::close(fd);
  // Given back when those connections go: a body is taken again.
  const std::string small = ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson");
  const auto asking = std::chrono::steady_clock::now();
  do {
    answer = Raw(port,
                 "POST /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                 "Connection: close\r\nContent-Length: " +
                     std::to_string(small.size()) + "\r\n\r\n" + small,
                 10);
  } while (StatusOf(answer) == 429 && std::chrono::steady_clock::now() - asking < std::chrono::seconds(10));
  EXPECT_EQ(StatusOf(answer), 200) << answer.substr(0, 300);
}

}  // namespace
}  // namespace covplan::testing
