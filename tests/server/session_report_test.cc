// End-to-end tests of what a fleet's reports carry and what a restart does with them: a report's
// measurement time (a late one refused by name, the time kept as the report's), its heading,
// covariance, battery, mode and error (checked by name, kept and shown in frames and GetSession);
// a restart that says from which tick it resumed, never numbers two states alike, and starts each
// setpoint where its robot reports it is; and a density update built beside the running session,
// its frames going on meanwhile (the largest gap is printed).
#include <httplib.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "server/test_server.h"
#include "testing/store_sql.h"

namespace covplan::testing {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

int64_t UnixMsNow() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void SetTime(int64_t unix_ms, google::protobuf::Timestamp* t) {
  t->set_seconds(unix_ms / 1000);
  t->set_nanos(static_cast<int32_t>(unix_ms % 1000) * 1000000);
}

int64_t MsOf(const google::protobuf::Timestamp& t) { return t.seconds() * 1000 + t.nanos() / 1000000; }

const v1::AgentState* AgentIn(const google::protobuf::RepeatedPtrField<v1::AgentState>& agents, const std::string& id) {
  for (const v1::AgentState& a : agents) {
    if (a.id() == id) return &a;
  }
  return nullptr;
}

class SessionReportTest : public ServerTest {
 protected:
  v1::Session StartSession(const std::string& region, int agents, double rate_hz, double lost_after_s) {
    v1::CreateSessionRequest request;
    request.set_region_id(region);
    for (int i = 0; i < agents; ++i) request.add_agents()->set_id(absl::StrCat("r", i));
    request.set_rate_hz(rate_hz);
    request.set_lost_after_s(lost_after_s);
    v1::Session session;
    grpc::Status s = client_->sessions->CreateSession(Deadline(120).get(), request, &session);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return session;
  }
  v1::Session Get(const std::string& id) {
    v1::GetSessionRequest get;
    get.set_id(id);
    v1::Session out;
    grpc::Status s = client_->sessions->GetSession(Deadline().get(), get, &out);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return out;
  }
  v1::ReportResponse ReportOnce(const v1::DriveRequest& request) {
    v1::ReportResponse response;
    grpc::Status s = client_->sessions->Report(Deadline().get(), request, &response);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return response;
  }
};

TEST_F(SessionReportTest, ReportsCarryTimeAndPoseAndALateOneIsRefusedByName) {
  StartServer("report_pose");
  const v1::Session session = StartSession(UploadYard(), 2, 20, 5);
  const v1::AgentState* start = AgentIn(session.state().agents(), "r0");
  ASSERT_NE(start, nullptr);
  const double x = start->position().x(), y = start->position().y();

  // One report with everything, measured 300 ms ago.
  const int64_t measured = UnixMsNow() - 300;
  v1::DriveRequest request;
  request.set_session_id(session.id());
  v1::AgentReport* full = request.add_reports();
  full->set_agent_id("r0");
  full->mutable_position()->set_x(x);
  full->mutable_position()->set_y(y);
  SetTime(measured, full->mutable_time());
  full->set_heading(1.25);
  full->mutable_covariance()->set_xx(0.04);
  full->mutable_covariance()->set_xy(0.01);
  full->mutable_covariance()->set_yy(0.09);
  full->set_battery(0.62);
  full->set_operating_mode("AUTOMATIC");
  full->set_error("bumper: pressed");
  v1::ReportResponse response = ReportOnce(request);
  ASSERT_EQ(response.results_size(), 1);
  EXPECT_EQ(response.results(0).outcome(), v1::REPORT_ACCEPTED) << response.results(0).error();

  // Kept and shown: GetSession (and every frame) has what the robot said, and the report's time is
  // its measurement's, not its arrival's.
  const v1::AgentState* shown = nullptr;
  v1::Session now;
  for (int k = 0; k < 200; ++k) {
    now = Get(session.id());
    shown = AgentIn(now.state().agents(), "r0");
    if (shown && shown->has_last_report_time()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));  // polling for the next step
  }
  ASSERT_TRUE(shown && shown->has_last_report_time());
  EXPECT_EQ(MsOf(shown->last_report_time()), measured);
  EXPECT_TRUE(shown->has_reported_heading());
  EXPECT_EQ(shown->reported_heading(), 1.25);
  EXPECT_EQ(shown->report_covariance().yy(), 0.09);
  EXPECT_TRUE(shown->has_battery());
  EXPECT_EQ(shown->battery(), 0.62);
  EXPECT_EQ(shown->operating_mode(), "AUTOMATIC");
  EXPECT_EQ(shown->error(), "bumper: pressed");
  // r1 said nothing: none of it.
  const v1::AgentState* silent = AgentIn(now.state().agents(), "r1");
  ASSERT_NE(silent, nullptr);
  EXPECT_FALSE(silent->has_battery());
  EXPECT_FALSE(silent->has_reported_heading());

  // Refused by name, each for its report only, the good one beside them taken.
  auto report = [&](const std::string& agent, int64_t at_ms) {
    v1::AgentReport* r = request.add_reports();
    r->set_agent_id(agent);
    r->mutable_position()->set_x(x);
    r->mutable_position()->set_y(y);
    if (at_ms) SetTime(at_ms, r->mutable_time());
    return r;
  };
  request.clear_reports();
  report("r0", measured - 100);                               // 0: older than the last accepted
  report("r1", UnixMsNow() + 5000);                           // 1: 5 s ahead of the server's clock
  report("r1", UnixMsNow() - 7000);                           // 2: older than lost_after_s
  report("r1", 0)->mutable_covariance()->set_xy(1);           // 3: not positive semi-definite
  report("r1", 0)->set_battery(1.5);                          // 4: not a state of charge
  report("r1", 0)->set_heading(std::nan(""));                 // 5
  report("r1", 0)->set_operating_mode(std::string(65, 'm'));  // 6
  report("r0", measured + 50)->set_battery(0.61);             // 7: good
  response = ReportOnce(request);
  ASSERT_EQ(response.results_size(), 8);
  const std::vector<std::string> named = {"reports[0].time",          "reports[1].time",    "reports[2].time",
                                          "reports[3].covariance",    "reports[4].battery", "reports[5].heading",
                                          "reports[6].operating_mode"};
  for (size_t i = 0; i < named.size(); ++i) {
    const v1::ReportResult& r = response.results(static_cast<int>(i));
    EXPECT_EQ(r.outcome(), v1::REPORT_REJECTED) << i;
    EXPECT_EQ(r.error().rfind(named[i], 0), 0u) << r.error();
  }
  EXPECT_NE(response.results(0).error().find("older than agent \"r0\"'s last accepted report"), std::string::npos)
      << response.results(0).error();
  EXPECT_NE(response.results(1).error().find("ahead of the server's clock"), std::string::npos);
  EXPECT_NE(response.results(2).error().find("lost_after_s"), std::string::npos);
  EXPECT_EQ(response.results(7).outcome(), v1::REPORT_ACCEPTED) << response.results(7).error();
  std::printf("refused: %s\n", response.results(0).error().c_str());

  // The same over REST, in its JSON names; a report without the optional fields clears the mode
  // and the error, as the robot's own say.
  httplib::Client http("127.0.0.1", server_->http_port());
  http.set_read_timeout(60);
  const std::string body = json{
      {"reports",
       {{{"agentId", "r1"}, {"position", {{"x", x}, {"y", y}}}, {"time", "2099-01-01T00:00:00Z"}},
        {{"agentId", "r1"},
         {"position", {{"x", x}, {"y", y}}},
         {"heading", -0.5},
         {"covariance", {{"xx", 0.01}, {"yy", 0.01}}},
         {"battery", 0.3},
         {"operatingMode",
          "MANUAL"}}}}}.dump();
  httplib::Result r = http.Post(("/v1/sessions/" + session.id() + "/reports").c_str(), body, "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json results = json::parse(r->body)["results"];
  ASSERT_EQ(results.size(), 2u) << r->body;
  EXPECT_EQ(results[0].value("outcome", ""), "REPORT_REJECTED");
  EXPECT_EQ(results[0].value("error", "").rfind("reports[0].time", 0), 0u) << r->body;
  EXPECT_EQ(results[1].value("outcome", ""), "REPORT_ACCEPTED") << r->body;
  bool seen = false;
  for (int k = 0; k < 200 && !seen; ++k) {
    const json got = json::parse(http.Get(("/v1/sessions/" + session.id()).c_str())->body);
    for (const json& a : got["state"]["agents"]) {
      if (a["id"] == "r1" && a.value("operatingMode", "") == "MANUAL") {
        seen = true;
        EXPECT_EQ(a.value("battery", 0.0), 0.3);
        EXPECT_EQ(a.value("reportedHeading", 0.0), -0.5);
        EXPECT_EQ(a.value("error", ""), "");
      }
    }
    if (!seen) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(seen);
}

// A fleet drives a session whose robots lag their setpoints; the server drains and restarts. The
// resumed session says it resumed, from which tick and at which; its setpoints hold where the
// robots last reported, and the first report since puts each where its robot is, at rest. A
// restart after frames went on past the save (no final save) skips the ticks they could have had.
TEST_F(SessionReportTest, ARestartSaysWhereItResumedAndStartsFromTheRobots) {
  const std::string dir = FreshDataDir("honest_restart");
  ServerConfig config = TestConfig(dir);
  config.session_save_seconds = 0.2;
  StartServer(config);
  const v1::Session session = StartSession(UploadYard(), 3, 20, 10);
  {
    auto ctx = Deadline(60);
    auto stream = client_->sessions->Drive(ctx.get());
    v1::DriveRequest hello;
    hello.set_session_id(session.id());
    ASSERT_TRUE(stream->Write(hello));
    // Each robot reports where its setpoint was 6 frames before: 0.3 to 0.6 m behind it.
    std::vector<v1::Frame> frames;
    v1::Frame frame;
    while (static_cast<int>(frames.size()) < 60 && stream->Read(&frame)) {
      frames.push_back(frame);
      if (frames.size() < 7) continue;
      v1::DriveRequest reports;
      for (const v1::AgentState& a : frames[frames.size() - 7].agents()) {
        v1::AgentReport* r = reports.add_reports();
        r->set_agent_id(a.id());
        *r->mutable_position() = a.position();
        r->set_heading(a.heading());
        SetTime(UnixMsNow(), r->mutable_time());
      }
      ASSERT_TRUE(stream->Write(reports));
    }
    ASSERT_EQ(frames.size(), 60u);
    stream->WritesDone();
    while (stream->Read(&frame)) {
    }
    stream->Finish().IgnoreError();
  }
  const v1::Session before = Get(session.id());
  EXPECT_GT(before.state().saved_tick(), 0);
  EXPECT_LE(before.state().saved_tick(), before.state().tick());
  EXPECT_EQ(before.state().resumed_from_tick(), 0);
  client_.reset();
  server_.reset();  // a drain: on the embedded store its last save is final

  StartServer(config);
  const v1::Session resumed = Get(session.id());
  const int64_t from = resumed.state().resumed_from_tick();
  EXPECT_GE(from, before.state().tick());
  // Nothing was published past a final save. On a shared store a drain hands the session over
  // and runs it on until another server has it (none here: for the hand-over's wait), so the
  // ticks of that wait are skipped.
  const int64_t at_tick = resumed.state().resumed_at_tick();
  if (TestStoreIsPostgres()) {
    EXPECT_GT(at_tick, from + 20);
  } else {
    EXPECT_EQ(at_tick, from + 1);
  }
  // Where the setpoints stood at the save and where their robots were (6 frames behind).
  std::map<std::string, v1::AgentState> saved;
  for (const v1::AgentState& a : before.state().agents()) saved[a.id()] = a;
  double largest_lag = 0;
  for (const auto& [id, a] : saved) {
    ASSERT_TRUE(a.has_reported()) << id;
    largest_lag =
        std::max(largest_lag, std::hypot(a.position().x() - a.reported().x(), a.position().y() - a.reported().y()));
  }
  EXPECT_GT(largest_lag, 0.1);  // so that a setpoint started at the save's would be told apart
  auto ctx = Deadline(60);
  auto stream = client_->sessions->Drive(ctx.get());
  v1::DriveRequest hello;
  hello.set_session_id(session.id());
  ASSERT_TRUE(stream->Write(hello));
  v1::Frame frame;
  ASSERT_TRUE(stream->Read(&frame));
  EXPECT_EQ(frame.resumed_from_tick(), from);
  EXPECT_EQ(frame.resumed_at_tick(), at_tick);
  EXPECT_GE(frame.tick(), at_tick);
  // Holding where each robot last reported (as the stored record has it: the stream's last reports
  // may have been taken after `before` was read), not where its setpoint stood at the save.
  std::map<std::string, v1::Point> last_report;
  for (const v1::AgentState& a : resumed.state().agents()) last_report[a.id()] = a.reported();
  for (const v1::AgentState& a : frame.agents()) {
    ASSERT_TRUE(a.has_reported()) << a.id();
    EXPECT_EQ(a.setpoint_mode(), v1::SETPOINT_HOLDING) << a.id();
    const v1::Point& was = last_report[a.id()];
    EXPECT_LT(std::hypot(a.position().x() - was.x(), a.position().y() - was.y()), 1e-6) << a.id();
    EXPECT_NEAR(a.heading(), a.reported_heading(), 1e-12) << a.id();
  }
  // Each robot reports 0.2 m on from there: the next setpoint starts at that report, at rest,
  // and moves from it no farther than the speed limit allows.
  std::map<std::string, Eigen::Vector2d> at;
  v1::DriveRequest moved;
  for (const v1::AgentState& a : frame.agents()) {
    const Eigen::Vector2d p = Eigen::Vector2d(a.position().x(), a.position().y()) +
                              0.2 * Eigen::Vector2d(std::cos(a.heading()), std::sin(a.heading()));
    at[a.id()] = p;
    v1::AgentReport* r = moved.add_reports();
    r->set_agent_id(a.id());
    r->mutable_position()->set_x(p.x());
    r->mutable_position()->set_y(p.y());
  }
  const int64_t sent_after = frame.tick();
  ASSERT_TRUE(stream->Write(moved));
  int checked = 0;
  for (int k = 0; k < 40 && checked < 3 && stream->Read(&frame); ++k) {
    for (const v1::AgentState& a : frame.agents()) {
      if (!a.has_reported() || (Eigen::Vector2d(a.reported().x(), a.reported().y()) - at[a.id()]).norm() > 1e-3) {
        continue;
      }
      // The first frame with the new report: placed there at a tick after the report was sent, so
      // at most max_speed x period a tick from it since (one tick, unless a busy reader skipped).
      const double from_robot = (Eigen::Vector2d(a.position().x(), a.position().y()) - at[a.id()]).norm();
      EXPECT_LE(from_robot, 2.0 / 20 * static_cast<double>(frame.tick() - sent_after) + 1e-9) << a.id();
      at[a.id()] = Eigen::Vector2d(1e9, 1e9);  // checked once
      ++checked;
    }
  }
  EXPECT_EQ(checked, 3);
  std::printf(
      "restart: resumed from tick %lld at %lld; setpoints started from the robots, which were up to %.2f m "
      "behind the setpoints saved\n",
      static_cast<long long>(from), static_cast<long long>(at_tick), largest_lag);
  stream->WritesDone();
  while (stream->Read(&frame)) {
  }
  stream->Finish().IgnoreError();
}

// 20 density updates of a 64-agent session at 10 Hz, each a Gaussian moved across the yard: each
// is built beside the running session, so the frames keep their rate meanwhile. The largest gap
// between frames during the updates is printed (README quotes it); the test holds every update
// landing in the frames (its total mass) and no gap past three periods (a model built under the
// state lock left 0.353 s here, 0.62 s in the integrator's report at 12 agents). A timing bound:
// left out of the sanitized runs (scripts/sanitize.sh).
TEST_F(SessionReportTest, DensityUpdatesAreBuiltBesideTheRunningSession) {
  StartServer("density_beside");
  const v1::Session session = StartSession(UploadYard(), 64, 10, 5);
  auto ctx = Deadline(240);
  v1::WatchSessionRequest watch;
  watch.set_id(session.id());
  auto reader = client_->sessions->WatchSession(ctx.get(), watch);
  std::vector<std::pair<Clock::time_point, double>> arrivals;  // when, the frame's total mass
  std::thread watcher([&] {
    v1::Frame frame;
    while (reader->Read(&frame)) arrivals.emplace_back(Clock::now(), frame.total_mass());
  });
  std::this_thread::sleep_for(std::chrono::seconds(1));  // frames before the first update
  std::vector<double> call_s;
  std::vector<double> weights;
  const Clock::time_point first = Clock::now();
  for (int k = 0; k < 20; ++k) {
    v1::UpdateSessionRequest update;
    update.set_id(session.id());
    v1::GaussianMixture* mixture = update.mutable_density()->mutable_gaussian_mixture();
    v1::GaussianComponent* c = mixture->add_components();
    c->set_weight(1000 + 100 * k);  // each update's total mass differs
    c->mutable_mean()->set_x(10 + 5 * k);
    c->mutable_mean()->set_y(k % 2 ? 12 : 58);
    for (double v : {40.0, 0.0, 0.0, 40.0}) c->add_covariance(v);
    mixture->set_floor(0.05);
    weights.push_back(c->weight());
    v1::Session out;
    const Clock::time_point t = Clock::now();
    grpc::Status s = client_->sessions->UpdateSession(Deadline(120).get(), update, &out);
    call_s.push_back(std::chrono::duration<double>(Clock::now() - t).count());
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  const Clock::time_point last = Clock::now();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ctx->TryCancel();
  watcher.join();
  reader->Finish().IgnoreError();
  double gap = 0;
  int during = 0;
  for (size_t i = 1; i < arrivals.size(); ++i) {
    if (arrivals[i].first < first || arrivals[i - 1].first > last) continue;
    gap = std::max(gap, std::chrono::duration<double>(arrivals[i].first - arrivals[i - 1].first).count());
    ++during;
  }
  std::sort(call_s.begin(), call_s.end());
  std::printf(
      "[ figures  ] 20 density updates of a 64-agent session at 10 Hz: %d frames meanwhile, largest gap "
      "%.3f s (period 0.100 s); update calls median %.3f s, slowest %.3f s\n",
      during, gap, call_s[call_s.size() / 2], call_s.back());
  ASSERT_GT(during, 0);
  // Three periods: built under the lock, the same updates left a 0.353 s gap (23 frames in 20
  // updates instead of 59) on the same machine.
  EXPECT_LT(gap, 0.3);
  // The last update's density is the one the frames show.
  ASSERT_FALSE(arrivals.empty());
  EXPECT_GT(arrivals.back().second, 0);
  double previous_mass = -1;
  int changes = 0;
  for (const auto& [when, mass] : arrivals) {
    if (previous_mass >= 0 && std::abs(mass - previous_mass) > 1e-9 * mass) ++changes;
    previous_mass = mass;
  }
  EXPECT_GE(changes, 10) << "the frames' total mass changed " << changes << " times in 20 updates";
}

}  // namespace
}  // namespace covplan::testing
