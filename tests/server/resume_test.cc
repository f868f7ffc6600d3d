// Sessions that resume: a restart continues a session from its saved state (tick, time, bars,
// setpoints); the ports open before the startup work (stored sessions, their maps) is done and
// health says when it is; a region that live sessions use is deleted only with force.

#include <algorithm>
#include <cmath>
#include <map>

#include <Eigen/Core>

#include <gtest/gtest.h>
#include <httplib.h>

#include "server/test_server.h"

namespace covplan::testing {
namespace {

class ResumeTest : public ServerTest {
 protected:
  v1::Session StartSession(const std::string& region, int agents, double time_scale, int target_vertices = 0) {
    v1::CreateSessionRequest request;
    request.set_region_id(region);
    for (int i = 0; i < agents; ++i) request.add_agents()->set_id(std::string(1, static_cast<char>('a' + i)));
    request.set_rate_hz(20);
    request.set_time_scale(time_scale);
    request.set_target_vertices(target_vertices);
    v1::Session session;
    // A hang guard, not a time limit: the 80,000-vertex map some tests start with takes about a
    // minute to build under ASan on a loaded 2-core machine.
    grpc::Status s = client_->sessions->CreateSession(Deadline(300).get(), request, &session);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return session;
  }
  v1::Frame FirstFrameAfter(const std::string& id, int64_t tick) {
    auto ctx = Deadline(30);
    v1::WatchSessionRequest request;
    request.set_id(id);
    auto reader = client_->sessions->WatchSession(ctx.get(), request);
    v1::Frame frame;
    for (int k = 0; k < 400 && reader->Read(&frame) && frame.tick() <= tick; ++k) {
    }
    ctx->TryCancel();
    reader->Finish().IgnoreError();
    return frame;
  }
};

TEST_F(ResumeTest, ARestartResumesWhereTheSessionWas) {
  const std::string dir = FreshDataDir("resume");
  ServerConfig config = TestConfig(dir);
  config.session_save_seconds = 0.2;
  StartServer(config);
  const v1::Session session = StartSession(UploadYard(), 4, 5);
  const v1::Frame before = FirstFrameAfter(session.id(), 40);
  ASSERT_GT(before.tick(), 40);
  client_.reset();
  server_.reset();  // a drain saves the newest state

  StartServer(config);
  v1::GetSessionRequest get;
  get.set_id(session.id());
  v1::Session resumed;
  ASSERT_TRUE(client_->sessions->GetSession(Deadline().get(), get, &resumed).ok());
  EXPECT_GE(resumed.state().tick(), before.tick());
  const v1::Frame after = FirstFrameAfter(session.id(), 0);
  // The frame counter and the dynamics' time go on from where they were, not from 0 (past the
  // ticks a shared store's hand-over ran on for, which resumed_at_tick skips) ...
  EXPECT_GT(after.tick(), before.tick());
  EXPECT_GE(after.tick(), resumed.state().resumed_at_tick());
  EXPECT_LT(after.tick(), resumed.state().resumed_at_tick() + 60);
  EXPECT_GT(after.sim_time(), before.sim_time());
  EXPECT_LT(after.sim_time(), before.sim_time() + 5 * 3.0);
  // ... the bars in the same cyclic order, and every setpoint no farther from where it was than
  // its speed limit allows over the ticks in between.
  ASSERT_EQ(after.bars_size(), before.bars_size());
  auto order = [](const v1::Frame& f) {
    std::vector<std::string> ids;
    for (const v1::BarState& b : f.bars()) ids.push_back(b.agent_id());
    std::rotate(ids.begin(), std::min_element(ids.begin(), ids.end()), ids.end());
    return ids;
  };
  EXPECT_EQ(order(after), order(before));
  std::map<std::string, Eigen::Vector2d> was;
  for (const v1::AgentState& a : before.agents()) was[a.id()] = {a.position().x(), a.position().y()};
  for (const v1::AgentState& a : after.agents()) {
    const double moved = (Eigen::Vector2d(a.position().x(), a.position().y()) - was.at(a.id())).norm();
    EXPECT_LE(moved, 2.0 / 20 * static_cast<double>(after.tick() - before.tick()) + 1e-6) << a.id();
  }
}

TEST_F(ResumeTest, StartupWorkRunsBehindOpenPorts) {
  const std::string dir = FreshDataDir("behind_ports");
  StartServer(TestConfig(dir));
  const std::string region = UploadYard();
  const v1::Session session = StartSession(region, 3, 1, 80000);
  client_.reset();
  server_.reset();
  // The stored map goes: the restart must rebuild it (80,000 vertices, about a second and a half).
  StoreSql(dir, "DELETE FROM maps");

  absl::StatusOr<std::unique_ptr<CovplanServer>> server = CovplanServer::Start(TestConfig(dir));
  ASSERT_TRUE(server.ok()) << server.status();
  server_ = std::move(*server);
  client_ = std::make_unique<Client>(server_->grpc_address());
  httplib::Client http("127.0.0.1", server_->http_port());
  // Served at once while the session is resumed behind: regions answer, the session is
  // UNAVAILABLE (not NOT_FOUND), health says not yet.
  ASSERT_FALSE(server_->ready());
  v1::GetRegionRequest get_region;
  get_region.set_id(region);
  v1::Region r;
  EXPECT_TRUE(client_->regions->GetRegion(Deadline().get(), get_region, &r).ok());
  v1::GetSessionRequest get;
  get.set_id(session.id());
  v1::Session s;
  EXPECT_EQ(client_->sessions->GetSession(Deadline().get(), get, &s).error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(HealthOf(client_->channel), "NOT_SERVING");
  httplib::Result ready = http.Get("/readyz");
  ASSERT_TRUE(ready);
  EXPECT_EQ(ready->status, 503);
  EXPECT_NE(ready->body.find("STARTING"), std::string::npos) << ready->body;
  EXPECT_EQ(http.Get("/healthz")->status, 200);  // alive all along
  EXPECT_TRUE(server_->WaitUntilReady(120));
  EXPECT_EQ(HealthOf(client_->channel), "SERVING");
  EXPECT_EQ(http.Get("/readyz")->status, 200);
  EXPECT_TRUE(client_->sessions->GetSession(Deadline().get(), get, &s).ok());
}

TEST_F(ResumeTest, DeletingARegionInUseNeedsForce) {
  StartServer("region_in_use");
  const std::string region = UploadYard();
  const v1::Session session = StartSession(region, 2, 1);
  v1::DeleteRequest del;
  del.set_id(region);
  google::protobuf::Empty empty;
  grpc::Status refused = client_->regions->DeleteRegion(Deadline().get(), del, &empty);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(refused.error_message().find(session.id()), std::string::npos) << refused.error_message();
  v1::GetSessionRequest get;
  get.set_id(session.id());
  v1::Session s;
  EXPECT_TRUE(client_->sessions->GetSession(Deadline().get(), get, &s).ok());  // still running
  // Over REST the same, then with force: the region and its session go.
  httplib::Client http("127.0.0.1", server_->http_port());
  httplib::Result in_use = http.Delete(("/v1/regions/" + region).c_str());
  ASSERT_TRUE(in_use);
  EXPECT_EQ(in_use->status, 400);  // google.rpc's mapping of FAILED_PRECONDITION
  EXPECT_NE(in_use->body.find("FAILED_PRECONDITION"), std::string::npos) << in_use->body;
  EXPECT_EQ(http.Delete(("/v1/regions/" + region + "?force=maybe").c_str())->status, 400);
  EXPECT_EQ(http.Delete(("/v1/regions/" + region + "?force=true").c_str())->status, 200);
  EXPECT_EQ(client_->sessions->GetSession(Deadline().get(), get, &s).error_code(), grpc::StatusCode::NOT_FOUND);
  v1::GetRegionRequest get_region;
  get_region.set_id(region);
  v1::Region r;
  EXPECT_EQ(client_->regions->GetRegion(Deadline().get(), get_region, &r).error_code(), grpc::StatusCode::NOT_FOUND);
}

}  // namespace
}  // namespace covplan::testing
