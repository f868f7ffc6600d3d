// End-to-end tests of a live session's pause, emergency stop and resume (UpdateSession pause and
// resume, over gRPC and REST): paused setpoints hold to the millimetre while the bars keep their
// state, a resume goes on, one agent can be stopped while the others run, a restart keeps the
// pause, a bad id is refused by name with nothing changed; and a lost agent is shown where it was
// last known, never at the frame's origin.
#include <httplib.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "server/test_server.h"

namespace covplan::testing {
namespace {

using nlohmann::json;

class SessionPauseTest : public ServerTest {
 protected:
  v1::Session StartSession(const std::string& region, int agents, double lost_after_s = 0) {
    v1::CreateSessionRequest request;
    request.set_region_id(region);
    for (int i = 0; i < agents; ++i) request.add_agents()->set_id(std::string(1, static_cast<char>('a' + i)));
    request.set_rate_hz(20);
    request.set_lost_after_s(lost_after_s);
    v1::Session session;
    grpc::Status s = client_->sessions->CreateSession(Deadline().get(), request, &session);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return session;
  }
  // `frames` frames of the session's watch stream, from the first for which `from` holds.
  template <typename From>
  std::vector<v1::Frame> Frames(const std::string& id, int frames, From from) {
    auto ctx = Deadline(30);
    v1::WatchSessionRequest request;
    request.set_id(id);
    auto reader = client_->sessions->WatchSession(ctx.get(), request);
    std::vector<v1::Frame> out;
    v1::Frame frame;
    for (int k = 0; k < 400 && static_cast<int>(out.size()) < frames && reader->Read(&frame); ++k) {
      if (!out.empty() || from(frame)) out.push_back(frame);
    }
    ctx->TryCancel();
    reader->Finish().IgnoreError();
    return out;
  }
  grpc::Status Update(const v1::UpdateSessionRequest& request, v1::Session* out) {
    return client_->sessions->UpdateSession(Deadline().get(), request, out);
  }
  static v1::UpdateSessionRequest Pause(const std::string& id, std::vector<std::string> agents, bool emergency) {
    v1::UpdateSessionRequest r;
    r.set_id(id);
    for (const std::string& a : agents) r.mutable_pause()->add_agent_ids(a);
    r.mutable_pause()->set_emergency(emergency);
    return r;
  }
  static v1::UpdateSessionRequest Resume(const std::string& id) {
    v1::UpdateSessionRequest r;
    r.set_id(id);
    r.mutable_resume();
    return r;
  }
  static bool AllIn(const v1::Frame& f, v1::ControlMode mode) {
    for (const v1::AgentState& a : f.agents()) {
      if (a.control() != mode) return false;
    }
    return f.agents_size() > 0;
  }
  static const v1::AgentState& Agent(const v1::Frame& f, const std::string& id) {
    for (const v1::AgentState& a : f.agents()) {
      if (a.id() == id) return a;
    }
    ADD_FAILURE() << "no agent " << id;
    return f.agents(0);
  }
  static double Moved(const v1::AgentState& a, const v1::AgentState& b) {
    return std::hypot(a.position().x() - b.position().x(), a.position().y() - b.position().y());
  }
};

TEST_F(SessionPauseTest, APausedSessionHoldsItsSetpointsAndBarsAndAResumeGoesOn) {
  const std::string dir = FreshDataDir("pause");
  StartServer(TestConfig(dir));
  const v1::Session session = StartSession(UploadYard(), 3);
  // Early, while the agents still run from their depots to their sectors.
  Frames(session.id(), 1, [](const v1::Frame& f) { return f.tick() >= 3; });
  v1::Session paused;
  grpc::Status s = Update(Pause(session.id(), {}, false), &paused);
  ASSERT_TRUE(s.ok()) << s.error_message();
  for (const v1::AgentState& a : paused.state().agents()) EXPECT_EQ(a.control(), v1::CONTROL_PAUSED) << a.id();

  // 2 s of frames from the first that shows the pause: every setpoint within 1 mm, at rest, the
  // bars and the dynamics' time as they were.
  std::vector<v1::Frame> held =
      Frames(session.id(), 41, [](const v1::Frame& f) { return AllIn(f, v1::CONTROL_PAUSED); });
  ASSERT_EQ(held.size(), 41u);
  double largest = 0;
  for (const v1::Frame& f : held) {
    EXPECT_EQ(f.sim_time(), held.front().sim_time());
    ASSERT_EQ(f.bars_size(), held.front().bars_size());
    for (int i = 0; i < f.bars_size(); ++i) EXPECT_EQ(f.bars(i).angle(), held.front().bars(i).angle());
    for (const v1::AgentState& a : f.agents()) {
      largest = std::max(largest, Moved(a, Agent(held.front(), a.id())));
      EXPECT_EQ(a.velocity().x(), 0);
      EXPECT_EQ(a.velocity().y(), 0);
    }
  }
  std::printf("paused: largest setpoint move over %zu frames (2 s): %.3g m\n", held.size(), largest);
  EXPECT_LE(largest, 1e-3);

  // Resumed: the agents go on from where they stood, and the dynamics' time with them.
  ASSERT_TRUE(Update(Resume(session.id()), &paused).ok());
  std::vector<v1::Frame> going =
      Frames(session.id(), 20, [](const v1::Frame& f) { return AllIn(f, v1::CONTROL_RUNNING); });
  ASSERT_EQ(going.size(), 20u);
  EXPECT_GT(going.back().sim_time(), held.front().sim_time());
  double moved = 0;
  for (const v1::AgentState& a : going.back().agents()) moved = std::max(moved, Moved(a, Agent(held.front(), a.id())));
  EXPECT_GT(moved, 0.1);

  // One agent stopped: it holds while the others and the dynamics go on.
  ASSERT_TRUE(Update(Pause(session.id(), {"b"}, true), &paused).ok());
  std::vector<v1::Frame> one =
      Frames(session.id(), 20, [](const v1::Frame& f) { return Agent(f, "b").control() == v1::CONTROL_STOPPED; });
  ASSERT_EQ(one.size(), 20u);
  EXPECT_EQ(Agent(one.back(), "a").control(), v1::CONTROL_RUNNING);
  EXPECT_LE(Moved(Agent(one.back(), "b"), Agent(one.front(), "b")), 1e-3);
  EXPECT_GT(one.back().sim_time(), one.front().sim_time());

  // A bad id is refused by name, and nothing changes (not even the revision).
  v1::Session unchanged;
  grpc::Status bad = Update(Pause(session.id(), {"a", "nobody"}, false), &unchanged);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(bad.error_message().find("pause.agent_ids[1]"), std::string::npos) << bad.error_message();
  v1::GetSessionRequest get;
  get.set_id(session.id());
  v1::Session now;
  ASSERT_TRUE(client_->sessions->GetSession(Deadline().get(), get, &now).ok());
  EXPECT_EQ(now.revision(), paused.revision());
  for (const v1::AgentState& a : now.state().agents()) {
    EXPECT_EQ(a.control(), a.id() == "b" ? v1::CONTROL_STOPPED : v1::CONTROL_RUNNING) << a.id();
  }

  // Paused, then restarted: the pause is kept, and the setpoints hold where they were saved.
  ASSERT_TRUE(Update(Pause(session.id(), {}, false), &paused).ok());
  client_.reset();
  server_.reset();
  StartServer(TestConfig(dir));
  ASSERT_TRUE(client_->sessions->GetSession(Deadline().get(), get, &now).ok());
  for (const v1::AgentState& a : now.state().agents()) EXPECT_EQ(a.control(), v1::CONTROL_PAUSED) << a.id();
  std::vector<v1::Frame> after = Frames(session.id(), 20, [](const v1::Frame&) { return true; });
  ASSERT_EQ(after.size(), 20u);
  for (const v1::AgentState& a : after.back().agents()) {
    EXPECT_TRUE(AllIn(after.back(), v1::CONTROL_PAUSED));
    EXPECT_LE(Moved(a, Agent(after.front(), a.id())), 1e-3) << a.id();
  }
}

TEST_F(SessionPauseTest, PauseAndResumeOverRestNameABadAgent) {
  StartServer("pause_rest");
  const v1::Session session = StartSession(UploadYard(), 2);
  httplib::Client http("127.0.0.1", server_->http_port());
  http.set_read_timeout(60);
  const std::string path = "/v1/sessions/" + session.id();
  httplib::Result r = http.Patch(path.c_str(), R"({"pause": {"agentIds": ["a"]}})", "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json paused = json::parse(r->body);
  std::map<std::string, std::string> control;
  for (const json& a : paused["state"]["agents"]) control[a["id"]] = a.value("control", "");
  EXPECT_EQ(control["a"], "CONTROL_PAUSED");
  EXPECT_EQ(control["b"], "CONTROL_RUNNING");

  r = http.Patch(path.c_str(), R"({"resume": {"agentIds": ["a", "zz"]}})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404) << r->body;
  const json error = json::parse(r->body);
  EXPECT_NE(error["error"]["message"].get<std::string>().find("resume.agent_ids[1]"), std::string::npos) << r->body;

  r = http.Patch(path.c_str(), R"({"resume": {}})", "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json resumed = json::parse(r->body);  // named: a range over a temporary's member dangles
  for (const json& a : resumed["state"]["agents"]) EXPECT_EQ(a.value("control", ""), "CONTROL_RUNNING");
}

TEST_F(SessionPauseTest, ALostAgentIsShownWhereItWasLastKnown) {
  StartServer("lost_position");
  const v1::Session session = StartSession(UploadYard(), 2, 0.3);
  auto ctx = Deadline(30);
  auto stream = client_->sessions->Drive(ctx.get());
  // b reports once, then falls silent while a reports where its setpoint is.
  v1::DriveRequest first;
  first.set_session_id(session.id());
  v1::AgentReport* b = first.add_reports();
  b->set_agent_id("b");
  b->mutable_position()->set_x(10);
  b->mutable_position()->set_y(60);
  ASSERT_TRUE(stream->Write(first));
  const int64_t sent_ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
          .count();
  v1::Frame frame;
  bool lost = false;
  for (int k = 0; k < 60 && !lost && stream->Read(&frame); ++k) {
    v1::DriveRequest next;
    for (const v1::AgentState& a : frame.agents()) {
      if (a.id() != "a" || a.mode() != v1::AGENT_ACTIVE) continue;
      v1::AgentReport* r = next.add_reports();
      r->set_agent_id("a");
      *r->mutable_position() = a.position();
    }
    ASSERT_TRUE(stream->Write(next));
    lost = Agent(frame, "b").mode() == v1::AGENT_LOST;
  }
  ASSERT_TRUE(lost);
  const v1::AgentState& gone = Agent(frame, "b");
  ASSERT_TRUE(gone.has_position());
  ASSERT_TRUE(gone.has_target());
  EXPECT_NEAR(gone.position().x(), gone.reported().x(), 1e-9);
  EXPECT_NEAR(gone.position().y(), gone.reported().y(), 1e-9);
  EXPECT_LT(std::hypot(gone.position().x() - 10, gone.position().y() - 60), 1.0);
  EXPECT_EQ(gone.target().x(), gone.position().x());
  ASSERT_TRUE(gone.has_last_report_time());
  const int64_t at_ms = gone.last_report_time().seconds() * 1000 + gone.last_report_time().nanos() / 1000000;
  EXPECT_NEAR(static_cast<double>(at_ms), static_cast<double>(sent_ms), 1000.0);
  ctx->TryCancel();
  stream->Finish().IgnoreError();
}

}  // namespace
}  // namespace covplan::testing
