// Hostile clients against a real server: the reproducers of issue 12 and one case per class of bad
// input over REST (raw sockets, so malformed HTTP reaches the server as sent) and gRPC (generic
// calls with undecodable bytes). After every case the server still answers /healthz and the
// region stored before the attack is intact.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <future>
#include <thread>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "covplan/server/untrusted_text.h"
#include "server/test_server.h"
#include "testing/raw_http.h"

namespace covplan::testing {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

class HostileTest : public ServerTest {
 protected:
  void SetUp() override {
    ServerConfig c = TestConfig(FreshDataDir("hostile"));
    c.max_message_mb = 1;
    c.http_header_timeout_s = 1;
    c.http_body_timeout_s = 1;
    StartServer(c);
    port_ = server_->http_port();
    http_ = std::make_unique<httplib::Client>("127.0.0.1", port_);
    http_->set_read_timeout(60);
    region_ = UploadYard();
    ASSERT_FALSE(region_.empty());
  }

  // The server serves and the region stored before the attack is intact.
  void ExpectIntact(const std::string& after) {
    httplib::Result health = http_->Get("/healthz");
    ASSERT_TRUE(health) << "no /healthz answer after " << after;
    EXPECT_EQ(health->status, 200) << after;
    httplib::Result region = http_->Get(("/v1/regions/" + region_).c_str());
    ASSERT_TRUE(region) << after;
    EXPECT_EQ(region->status, 200) << after;
    EXPECT_EQ(json::parse(region->body)["id"], region_) << after;
  }

  // The error body's code equals the status line's, and its message names `names`.
  void ExpectErrorResponse(const std::string& response, int status, const std::string& code_name,
                           const std::string& names, const std::string& what) {
    EXPECT_EQ(StatusOf(response), status) << what << ": " << response.substr(0, 300);
    const json body = json::parse(BodyOf(response), nullptr, false);
    ASSERT_TRUE(body.is_object() && body.contains("error")) << what << ": " << response.substr(0, 300);
    EXPECT_EQ(body["error"]["code"], status) << what;
    EXPECT_EQ(body["error"]["status"], code_name) << what;
    EXPECT_NE(body["error"]["message"].get<std::string>().find(names), std::string::npos)
        << what << ": " << body.dump();
    ExpectIntact(what);
  }

  std::string Get(const std::string& target, const std::string& headers = "") {
    return Raw(port_, "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n" + headers + "\r\n");
  }

  int port_ = 0;
  std::string region_;
  std::unique_ptr<httplib::Client> http_;
};

TEST_F(HostileTest, InvalidUtf8AnywhereIsA4xxNeverACrash) {
  // Issue 12's crash: the 404 handler's JSON printer threw on the path's byte 0xFF.
  ExpectErrorResponse(Get("/nothere%FF"), 404, "NOT_FOUND", "no route for GET /nothere", "GET /nothere%FF");
  ExpectErrorResponse(Get("/v1/regions/%C0%AE"), 400, "INVALID_ARGUMENT", "id: not valid UTF-8", "overlong id");
  ExpectErrorResponse(Get("/v1/regions/%ED%A0%80"), 400, "INVALID_ARGUMENT", "id: not valid UTF-8", "surrogate id");
  ExpectErrorResponse(Get("/v1/regions?page_token=%FF"), 400, "INVALID_ARGUMENT", "page_token: not valid UTF-8",
                      "query value");
  ExpectErrorResponse(
      Raw(port_,
          "POST /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\nContent-Type: application/json\r\n"
          "Content-Length: 4\r\n\r\n"
          "\"\xff\xfe\""),
      400, "INVALID_ARGUMENT", "body: not valid UTF-8", "body");
  // A request id that is not the allowed alphabet is not echoed (nor logged as sent): a new one is made.
  const std::string bad_id = Get("/v1/regions/nope", "X-Request-Id: \xff\xfe\r\n");
  EXPECT_EQ(StatusOf(bad_id), 404);
  EXPECT_EQ(HeaderOf(bad_id, "X-Request-Id").rfind("req-", 0), 0u) << bad_id;
  const std::string good_id = Get("/v1/regions/nope", "X-Request-Id: fleet-7.retry:2\r\n");
  EXPECT_EQ(HeaderOf(good_id, "X-Request-Id"), "fleet-7.retry:2");
  ExpectIntact("request ids");
}

TEST_F(HostileTest, ProtocolErrorsGetTheirOwnStatusAndABody) {
  const std::string put =
      Raw(port_, "PUT /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\nConnection: close\r\n\r\n");
  ExpectErrorResponse(put, 405, "UNIMPLEMENTED", "PUT not allowed", "PUT");
  EXPECT_EQ(HeaderOf(put, "Allow"), "POST, GET");
  ExpectErrorResponse(Get("/v1/regions/" + std::string(20000, 'a')), 414, "INVALID_ARGUMENT", "request target",
                      "20 kB target");
  ExpectErrorResponse(Get("/v1/regions", "X-Big: " + std::string(40000, 'b') + "\r\n"), 431, "INVALID_ARGUMENT",
                      "request header", "40 kB header");
  ExpectErrorResponse(Get("/v1/regions", "X-Many: " + std::string(17000, 'c') + "\r\n"), 431, "INVALID_ARGUMENT",
                      "request header", "12 kB header field");
  ExpectErrorResponse(Raw(port_,
                          "POST /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                          "Content-Length: 2000000\r\n\r\n" +
                              std::string(100, 'x')),
                      413, "RESOURCE_EXHAUSTED", "body: larger than 1048576 bytes", "2 MB body");
  ExpectErrorResponse(Raw(port_, "POST /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: -1\r\n\r\n"), 400,
                      "INVALID_ARGUMENT", "malformed HTTP request", "Content-Length -1");
  ExpectErrorResponse(Get("/v1/regions/%zz"), 400, "INVALID_ARGUMENT", "malformed percent escape", "bad escape");
  ExpectErrorResponse(Raw(port_, "GET nowhere HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"), 400, "INVALID_ARGUMENT",
                      "absolute path", "relative target");
  // Bytes that are not HTTP (a TLS hello on the plaintext port, a binary blob).
  ExpectErrorResponse(Raw(port_, std::string("\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03", 11) + "\r\n\r\n"), 400,
                      "INVALID_ARGUMENT", "malformed HTTP request", "TLS hello");
  ExpectIntact("protocol errors");
}

TEST_F(HostileTest, SlowHeadersAreCutAtTheDeadlineWhateverTheTrickle) {
  // One byte every 100 ms: the header deadline (1 s here) is not restarted by each byte.
  const int fd = Connect(port_);
  ASSERT_GE(fd, 0);
  const std::string request =
      "GET /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: " + std::string(200, 's') + "\r\n\r\n";
  const auto start = Clock::now();
  size_t sent = 0;
  while (sent < request.size() && SecondsSince(start) < 5) {
    if (!SendAll(fd, request.substr(sent, 1))) break;
    ++sent;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  const double cut = SecondsSince(start);
  ::close(fd);
  EXPECT_LT(sent, request.size()) << "the trickle was never cut";
  EXPECT_LT(cut, 2.5);
  ExpectIntact("slow header");
}

TEST_F(HostileTest, HeldStreamsAndSlowClientsDoNotStarveTheProbes) {
  // Issue 12: 64 SSE streams or 100 slow clients took REST down. Here 1000 event streams and 100
  // clients trickling headers are held open while /healthz and a store read must answer.
  rlimit limit{};
  ::getrlimit(RLIMIT_NOFILE, &limit);
  limit.rlim_cur = limit.rlim_max;
  ::setrlimit(RLIMIT_NOFILE, &limit);
  ASSERT_GE(limit.rlim_cur, 2600u) << "this test needs 2600 descriptors (client and server ends)";

  json session_request = {{"regionId", region_}, {"agents", {{{"id", "a"}}, {{"id", "b"}}}}, {"rateHz", 10}};
  httplib::Result created = http_->Post("/v1/sessions", session_request.dump(), "application/json");
  ASSERT_TRUE(created);
  ASSERT_EQ(created->status, 200) << created->body;
  const std::string session = json::parse(created->body)["id"];

  http_.reset();  // its descriptor stays below 1024; a new one is made after the streams close
  std::vector<int> streams, slow;
  for (int i = 0; i < 1000; ++i) {
    const int fd = Connect(port_);
    ASSERT_GE(fd, 0) << "stream " << i;
    ASSERT_TRUE(SendAll(fd, "GET /v1/sessions/" + session + "/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
    streams.push_back(fd);
  }
  for (int i = 0; i < 100; ++i) {
    const int fd = Connect(port_);
    ASSERT_GE(fd, 0);
    SendAll(fd, "GET /v1/regions HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ");
    slow.push_back(fd);
  }
  // Every stream gets frames (within 10 s: a burst of 1100 connects may overflow the listen
  // backlog, and the kernel retries those after a second or more).
  std::vector<std::string> got(streams.size());
  std::vector<bool> seen(streams.size(), false);
  int with_frames = 0;
  char buffer[65536];
  const auto wait_start = Clock::now();
  while (with_frames < static_cast<int>(streams.size()) && SecondsSince(wait_start) < 10) {
    std::vector<pollfd> polls;
    for (size_t i = 0; i < streams.size(); ++i) {
      if (!seen[i]) polls.push_back({streams[i], POLLIN, 0});
    }
    if (::poll(polls.data(), polls.size(), 100) <= 0) continue;
    for (const pollfd& p : polls) {
      if (!(p.revents & POLLIN)) continue;
      const size_t i = std::find(streams.begin(), streams.end(), p.fd) - streams.begin();
      const ssize_t n = ::recv(p.fd, buffer, sizeof buffer, 0);
      if (n <= 0) continue;
      got[i].append(buffer, static_cast<size_t>(n));
      if (got[i].find("event: frame") != std::string::npos) {
        seen[i] = true;
        ++with_frames;
      }
    }
  }
  EXPECT_EQ(with_frames, 1000);

  // Probes over raw sockets: descriptors past 1024 are in use now, where a select()-based
  // client would write out of bounds. Each must answer within Raw's 5 s (a starved probe gets
  // nothing); how fast they answer is bench/probe_bench's to measure.
  for (int i = 0; i < 21; ++i) {
    for (size_t k = 0; k < slow.size(); ++k) SendAll(slow[k], "s");  // the slow clients trickle on
    const std::string health = Get("/healthz");
    EXPECT_EQ(StatusOf(health), 200) << "probe " << i << ": " << health;
    const std::string list = Get("/v1/regions");
    EXPECT_EQ(StatusOf(list), 200) << "read " << i << ": " << list.substr(0, 200);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  for (int fd : streams) ::close(fd);
  for (int fd : slow) ::close(fd);
  // The streams' slots come back once their clients are gone.
  const auto start = Clock::now();
  while (server_->http_connections() > 2 && SecondsSince(start) < 10) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_LE(server_->http_connections(), 2);
  http_ = std::make_unique<httplib::Client>("127.0.0.1", port_);
  ExpectIntact("held streams");
}

TEST_F(HostileTest, ASessionWhoseFramesWouldNeverEndIsRefusedAtOnce) {
  // Issue 12: rateHz 0.5, timeScale 1000, dt 1.6e-5 ran 1.25e8 steps inside the request.
  const json request = {{"regionId", region_},
                        {"agents", {{{"id", "a"}}, {{"id", "b"}}}},
                        {"rateHz", 0.5},
                        {"timeScale", 1000},
                        {"parameters", {{"dt", 1.6e-5}}}};
  const auto start = Clock::now();
  httplib::Result r = http_->Post("/v1/sessions", request.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_LT(SecondsSince(start), 5);
  EXPECT_EQ(r->status, 400) << r->body;
  EXPECT_NE(r->body.find("dt: 1.6e-05 gives 125000000 steps"), std::string::npos) << r->body;
  // The same through a settings update of a running session: refused, the session unchanged.
  const json ok = {{"regionId", region_}, {"agents", {{{"id", "a"}}}}};
  httplib::Result created = http_->Post("/v1/sessions", ok.dump(), "application/json");
  ASSERT_TRUE(created);
  ASSERT_EQ(created->status, 200) << created->body;
  const std::string id = json::parse(created->body)["id"];
  httplib::Result patched =
      http_->Patch(("/v1/sessions/" + id).c_str(), R"({"settings": {"timeScale": 1000, "parameters": {"dt": 1e-6}}})",
                   "application/json");
  ASSERT_TRUE(patched);
  EXPECT_EQ(patched->status, 400) << patched->body;
  EXPECT_NE(patched->body.find("settings.parameters.dt"), std::string::npos) << patched->body;
  httplib::Result after = http_->Get(("/v1/sessions/" + id).c_str());
  ASSERT_TRUE(after);
  EXPECT_EQ(json::parse(after->body)["spec"]["timeScale"], 1) << after->body;
  // A failed gains update changes nothing either: the spec and the revision stay.
  const json before = json::parse(after->body);
  httplib::Result gains =
      http_->Patch(("/v1/sessions/" + id).c_str(), R"({"gains": {"kPsi": -1}})", "application/json");
  ASSERT_TRUE(gains);
  EXPECT_EQ(gains->status, 400) << gains->body;
  const json unchanged = json::parse(http_->Get(("/v1/sessions/" + id).c_str())->body);
  EXPECT_EQ(unchanged["spec"], before["spec"]);
  EXPECT_EQ(unchanged["revision"], before["revision"]);
  ExpectIntact("session bounds");
}

TEST_F(HostileTest, PlansStopWhenTheirDeadlinePassesAndFreeTheWorkers) {
  // Issue 12: four plans with 3 s deadlines took all four workers for good. Here four long
  // plans (the literal search over 400 rotations) with 1 s deadlines.
  v1::CreatePlanRequest request;
  request.set_region_id(region_);
  request.set_agents(16);
  request.set_strategy("sectorial");
  request.mutable_parameters()->set_search("literal");
  request.mutable_parameters()->set_k_star(400);
  std::vector<std::thread> calls;
  std::vector<grpc::StatusCode> codes(4, grpc::StatusCode::OK);
  const auto start = Clock::now();
  for (int i = 0; i < 4; ++i) {
    calls.emplace_back([&, i] {
      v1::Plan plan;
      codes[i] = client_->plans->CreatePlan(Deadline(1).get(), request, &plan).error_code();
    });
  }
  for (auto& t : calls) t.join();
  for (grpc::StatusCode code : codes) EXPECT_EQ(code, grpc::StatusCode::DEADLINE_EXCEEDED);
  // The workers are free again: a map read (which runs on them) answers. Before, the four plans
  // held every worker for the minutes the 400 rotations take; now they stop at their next check
  // (within 20 steps of the dynamics): 1.1 s after the start here, 5.5 s under ASan.
  v1::GetMapRequest map_request;
  map_request.set_region_id(region_);
  v1::MapSummary summary;
  grpc::Status s = client_->regions->GetMap(Deadline(30).get(), map_request, &summary);
  EXPECT_TRUE(s.ok()) << s.error_message();
  std::printf("four plans with 1 s deadlines: the workers answered again %.2f s after they started\n",
              SecondsSince(start));
  ExpectIntact("plan deadlines");
}

// Bytes that are no protobuf message: a field key 0xff.. with a varint that never ends.
const std::string kGarbage("\xff\xff\xff\xff\x0f\x0a\x80", 7);

grpc::ByteBuffer Bytes(const std::string& bytes) {
  grpc::Slice slice(bytes);
  return grpc::ByteBuffer(&slice, 1);
}
template <typename Message>
grpc::ByteBuffer Encoded(const Message& m) {
  return Bytes(m.SerializeAsString());
}

// A generic streaming call: writes `messages` in order, closes its side, and returns the status.
grpc::Status StreamRaw(const std::shared_ptr<grpc::Channel>& channel, const std::string& method,
                       const std::vector<grpc::ByteBuffer>& messages) {
  grpc::GenericStub generic(channel);
  grpc::CompletionQueue cq;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  auto wait = [&cq] {
    void* tag = nullptr;
    bool ok = false;
    return cq.Next(&tag, &ok) && ok;
  };
  std::unique_ptr<grpc::GenericClientAsyncReaderWriter> call = generic.PrepareCall(&ctx, method, &cq);
  call->StartCall(reinterpret_cast<void*>(1));
  bool open = wait();
  for (const grpc::ByteBuffer& m : messages) {
    if (!open) break;
    call->Write(m, reinterpret_cast<void*>(2));
    open = wait();
  }
  if (open) {
    call->WritesDone(reinterpret_cast<void*>(3));
    wait();
  }
  // The status comes after the messages: read them all (frames, or an upload's answer).
  for (grpc::ByteBuffer in;;) {
    call->Read(&in, reinterpret_cast<void*>(5));
    if (!wait()) break;
  }
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(4));
  wait();
  cq.Shutdown();
  void* tag;
  bool ok;
  while (cq.Next(&tag, &ok)) {
  }
  return status;
}

TEST_F(HostileTest, UndecodableGrpcMessagesAreInvalidArgumentAndTheServerGoesOn) {
  // gRPC's callback handlers answered a request that does not decode, before any covplan code
  // runs, with a bare UNIMPLEMENTED; the server's interceptor makes it INVALID_ARGUMENT.
  grpc::GenericStub generic(client_->channel);
  for (const char* method : {"/covplan.v1.Regions/GetRegion", "/covplan.v1.Plans/CreatePlan",
                             "/covplan.v1.Regions/MapPoints", "/covplan.v1.Sessions/WatchSession"}) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    grpc::ByteBuffer in = Bytes(kGarbage), out;
    grpc::Status st;
    if (std::string(method).find("Watch") != std::string::npos) {
      st = StreamRaw(client_->channel, method, {Bytes(kGarbage)});
    } else {
      std::promise<grpc::Status> done;
      generic.UnaryCall(&ctx, method, grpc::StubOptions(), &in, &out, [&](grpc::Status s) { done.set_value(s); });
      st = done.get_future().get();
    }
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << method << ": " << st.error_message();
    EXPECT_NE(st.error_message().find("do not decode"), std::string::npos) << method << ": " << st.error_message();
  }
  // A method that does not exist is still UNIMPLEMENTED.
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    grpc::ByteBuffer in = Bytes(""), out;
    std::promise<grpc::Status> done;
    generic.UnaryCall(&ctx, "/covplan.v1.Regions/Nope", grpc::StubOptions(), &in, &out,
                      [&](grpc::Status s) { done.set_value(s); });
    EXPECT_EQ(done.get_future().get().error_code(), grpc::StatusCode::UNIMPLEMENTED);
  }
  v1::MapPointsRequest points;
  points.set_region_id(region_);
  points.set_direction(static_cast<v1::MapPointsRequest::Direction>(99));
  v1::MapPointsResponse mapped;
  const grpc::Status st = client_->regions->MapPoints(Deadline().get(), points, &mapped);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("direction"), std::string::npos);
  ExpectIntact("gRPC garbage");
}

TEST_F(HostileTest, AGarbageDriveStreamEndsInvalidArgumentNamingTheMessage) {
  // Before, gRPC's parser turned an undecodable message into a read that failed like the fleet's
  // end of stream, and the stream finished OK.
  v1::CreateSessionRequest create;
  create.set_region_id(region_);
  create.add_agents()->set_id("a");
  v1::Session session;
  ASSERT_TRUE(client_->sessions->CreateSession(Deadline().get(), create, &session).ok());

  grpc::Status st = StreamRaw(client_->channel, "/covplan.v1.Sessions/Drive", {Bytes(kGarbage)});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_NE(st.error_message().find("message 1: not a covplan.v1.DriveRequest"), std::string::npos)
      << st.error_message();

  v1::DriveRequest first;
  first.set_session_id(session.id());
  v1::AgentReport* report = first.add_reports();
  report->set_agent_id("a");
  report->mutable_position()->set_x(10);
  report->mutable_position()->set_y(10);
  st = StreamRaw(client_->channel, "/covplan.v1.Sessions/Drive", {Encoded(first), Encoded(first), Bytes(kGarbage)});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_NE(st.error_message().find("message 3: "), std::string::npos) << st.error_message();

  // A well-formed stream that the fleet closes still ends OK.
  st = StreamRaw(client_->channel, "/covplan.v1.Sessions/Drive", {Encoded(first)});
  EXPECT_TRUE(st.ok()) << st.error_message();

  v1::GetSessionRequest get;
  get.set_id(session.id());
  v1::Session got;
  EXPECT_TRUE(client_->sessions->GetSession(Deadline().get(), get, &got).ok());
  ExpectIntact("garbage Drive streams");
}

TEST_F(HostileTest, AnUndecodableUploadPartIsRefusedNotStoredAsAShorterFile) {
  // Before, a part that did not decode ended the upload as if the client had finished, and the
  // parts before it were taken for the whole file.
  const std::string geojson = ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson");
  v1::UploadChunk head;
  head.set_data(geojson.substr(0, geojson.size() / 2));
  v1::UploadChunk tail;
  tail.set_data(geojson.substr(geojson.size() / 2));
  grpc::Status st = StreamRaw(client_->channel, "/covplan.v1.Regions/UploadRegion", {Encoded(head), Bytes(kGarbage)});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_NE(st.error_message().find("part 2: not a covplan.v1.UploadChunk"), std::string::npos) << st.error_message();
  st = StreamRaw(client_->channel, "/covplan.v1.Densities/UploadDensity", {Bytes(kGarbage)});
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  EXPECT_NE(st.error_message().find("part 1: "), std::string::npos) << st.error_message();
  // The same parts, well formed, make the region (served raw, the answer is still a Region).
  st = StreamRaw(client_->channel, "/covplan.v1.Regions/UploadRegion", {Encoded(head), Encoded(tail)});
  EXPECT_TRUE(st.ok()) << st.error_message();
  auto writer = [&] {
    v1::Region region;
    auto ctx = Deadline();
    std::unique_ptr<grpc::ClientWriter<v1::UploadChunk>> w = client_->regions->UploadRegion(ctx.get(), &region);
    w->Write(head);
    w->Write(tail);
    w->WritesDone();
    const grpc::Status s = w->Finish();
    EXPECT_TRUE(s.ok()) << s.error_message();
    return region.id();
  };
  EXPECT_EQ(writer(), region_);
  v1::ListRequest list;
  v1::ListRegionsResponse regions;
  ASSERT_TRUE(client_->regions->ListRegions(Deadline().get(), list, &regions).ok());
  EXPECT_EQ(regions.regions_size(), 1);  // nothing stored from the refused uploads
  ExpectIntact("garbage uploads");
}

TEST(UntrustedText, LogLinesStayOneLine) {
  EXPECT_EQ(LogSafe("x\r\n2026-12-16 info forged"), "x\\r\\n2026-12-16 info forged");
  EXPECT_EQ(LogSafe(std::string("a\xff"
                                "b\x01",
                                4)),
            "a\\xFFb\\x01");
  EXPECT_EQ(LogSafe("caf\xc3\xa9"), "caf\xc3\xa9");
  EXPECT_EQ(LogSafe(std::string(1000, 'a'), 10), std::string(10, 'a') + "...");
  EXPECT_TRUE(IsValidUtf8("\xf0\x9f\x98\x80"));
  EXPECT_FALSE(IsValidUtf8("\xf4\x90\x80\x80"));  // past U+10FFFF
  EXPECT_FALSE(IsValidUtf8("\xc0\xae"));          // overlong
  EXPECT_FALSE(IsValidUtf8("\xe2\x82"));          // cut short
  EXPECT_TRUE(IsValidRequestId("fleet-7.retry:2"));
  EXPECT_FALSE(IsValidRequestId("x\r\nforged"));
  EXPECT_FALSE(IsValidRequestId(std::string(65, 'a')));
}

}  // namespace
}  // namespace covplan::testing
