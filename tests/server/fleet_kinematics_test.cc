// A simulated fleet on the real server binary under kinematic limits: six robots that follow their
// setpoints with a lag, report with 3 cm of noise, a measurement time and their heading, and send
// every tenth report late (after two newer ones). Through a pause, a resume, one robot falling
// silent until it is lost and rejoining, a density change, and a kill -9 of the server with a
// restart, every pair of consecutive frames keeps every agent within its speed, acceleration and
// turn-rate limits (the largest ratios are printed); a paused fleet's setpoints hold within 1 mm
// over 2 s; late reports are refused by name; after the restart each setpoint starts from where
// its robot reports it is, at rest.
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "server/server_process.h"
#include "server/test_server.h"

namespace covplan::testing {
namespace {

constexpr double kRate = 20, kSpeed = 1.5, kAcceleration = 1, kTurnRate = 1.5, kOwnAcceleration = 0.5;

int64_t UnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

struct Robot {
  double x = 0, y = 0;  // metres (no Eigen here: this suite's unity file includes httplib first)
  double heading = 0;
  bool placed = false;
  v1::AgentReport held;  // a late report, sent two reports later
  int held_for = -1;
  int reports = 0;
};

// The ratios of one pair of frames' steps to the limits, largest over the run.
struct Ratios {
  double speed = 0, acceleration = 0, turn = 0;
  int pairs = 0;
  void Add(const v1::AgentState& b, const v1::AgentState& a) {
    const double dt = 1 / kRate;
    const double vx = (a.position().x() - b.position().x()) / dt, vy = (a.position().y() - b.position().y()) / dt;
    const double limit = a.id() == "f" ? kOwnAcceleration : kAcceleration;
    speed = std::max(speed, std::hypot(vx, vy) / kSpeed);
    acceleration = std::max(acceleration, std::hypot(vx - b.velocity().x(), vy - b.velocity().y()) / dt / limit);
    turn = std::max(turn, std::abs(std::remainder(a.heading() - b.heading(), 2 * M_PI)) / dt / kTurnRate);
    ++pairs;
  }
};

class FleetKinematicsTest : public ::testing::Test {
 protected:
  void Spawn(const std::string& dir, const std::string& log) {
    const std::string region = std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson";
    server_ =
        SpawnServer(dir, {"--load-region", region, "--default-vertices", "3000", "--session-save-seconds", "0.2"}, log);
    ASSERT_GT(server_.grpc_port, 0) << server_.Log();
    client_ = std::make_unique<Client>("127.0.0.1:" + std::to_string(server_.grpc_port));
  }
  void TearDown() override {
    client_.reset();
    server_.Kill(SIGKILL);
  }
  ServerProcess server_;
  std::unique_ptr<Client> client_;
  int64_t silent_from_ = INT64_MAX, silent_until_ = 0;  // ticks robot e does not report in
};

TEST_F(FleetKinematicsTest, LaggingNoisyRobotsWithLatePacketsGetFollowableSetpointsThroughEveryEvent) {
  const std::string dir = FreshDataDir("fleet_kinematics");
  Spawn(dir, "first.log");
  v1::ListRegionsResponse regions;
  ASSERT_TRUE(client_->regions->ListRegions(Deadline().get(), v1::ListRequest(), &regions).ok());
  ASSERT_EQ(regions.regions_size(), 1);
  v1::CreateSessionRequest create;
  create.set_region_id(regions.regions(0).id());
  for (const char* id : {"a", "b", "c", "d", "e", "f"}) create.add_agents()->set_id(id);
  create.mutable_agents(5)->set_max_acceleration(kOwnAcceleration);
  create.set_rate_hz(kRate);
  create.set_max_speed(kSpeed);
  create.set_max_acceleration(kAcceleration);
  create.set_max_turn_rate(kTurnRate);
  create.set_lost_after_s(1.0);
  v1::Session session;
  grpc::Status made = client_->sessions->CreateSession(Deadline().get(), create, &session);
  ASSERT_TRUE(made.ok()) << made.error_message();

  std::mt19937 rng(28);
  std::normal_distribution<double> noise(0, 0.03);
  std::map<std::string, Robot> robots;
  for (const v1::AgentSpec& a : create.agents()) robots[a.id()];
  auto update = [&](v1::UpdateSessionRequest r) {
    r.set_id(session.id());
    v1::Session out;
    grpc::Status s = client_->sessions->UpdateSession(Deadline().get(), r, &out);
    EXPECT_TRUE(s.ok()) << s.error_message();
  };

  Ratios ratios;
  int late_refused = 0, frames_seen = 0;
  double held_move = -1;
  std::map<std::string, v1::AgentState> paused_from;  // setpoints 3 s into the pause
  std::string late_error;
  // One run of the fleet on a Drive stream, `frames` frames long; `events(k)` at frame k.
  auto drive = [&](int frames, auto events, std::vector<v1::Frame>* kept) {
    auto ctx = Deadline(120);
    auto stream = client_->sessions->Drive(ctx.get());
    v1::DriveRequest hello;
    hello.set_session_id(session.id());
    ASSERT_TRUE(stream->Write(hello));
    v1::Frame frame;
    for (int k = 0; k < frames && stream->Read(&frame); ++k) {
      ++frames_seen;
      for (const v1::ReportResult& r : frame.report_results()) {
        if (r.outcome() != v1::REPORT_REJECTED) continue;
        EXPECT_EQ(r.error().find("reports[") == 0 && r.error().find("].time: ") != std::string::npos, true)
            << r.error();
        // Older than the agent's last accepted report, or (robot e's, held over its silence)
        // older than the session's lost_after_s.
        EXPECT_TRUE(r.error().find("older than agent") != std::string::npos ||
                    r.error().find("older than the session's lost_after_s") != std::string::npos)
            << r.error();
        late_error = r.error();
        ++late_refused;
      }
      kept->push_back(frame);
      events(k, frame);
      // Each robot moves a third of the way to its setpoint, then reports (noisy, timestamped);
      // every tenth report waits for two more before it is sent.
      v1::DriveRequest reports;
      for (const v1::AgentState& a : frame.agents()) {
        Robot& r = robots[a.id()];
        if (a.id() == "e" && frame.tick() >= silent_from_ && frame.tick() < silent_until_) continue;
        if (!r.placed) {
          r.x = a.position().x();
          r.y = a.position().y();
          r.placed = true;
        }
        if (a.mode() == v1::AGENT_ACTIVE) {
          r.x += (a.position().x() - r.x) / 3;
          r.y += (a.position().y() - r.y) / 3;
          r.heading = a.heading();
        }
        v1::AgentReport report;
        report.set_agent_id(a.id());
        report.mutable_position()->set_x(r.x + noise(rng));
        report.mutable_position()->set_y(r.y + noise(rng));
        report.set_heading(r.heading);
        const int64_t now = UnixMs();
        report.mutable_time()->set_seconds(now / 1000);
        report.mutable_time()->set_nanos(static_cast<int32_t>(now % 1000) * 1000000);
        if (r.held_for >= 0 && --r.held_for < 0) *reports.add_reports() = r.held;
        if (++r.reports % 10 == 0) {
          r.held = report;
          r.held_for = 2;
        } else {
          *reports.add_reports() = report;
        }
      }
      ASSERT_TRUE(stream->Write(reports));
    }
  };

  // Run 1: the pause (frames 40 to 160), e silent (tick 200 to 260: lost after 1 s, then rejoins),
  // a density change (frame 300), then kill -9 at frame 340.
  std::vector<v1::Frame> first;
  drive(
      340,
      [&](int k, const v1::Frame& f) {
        if (k == 40) {
          v1::UpdateSessionRequest r;
          r.mutable_pause();
          update(r);
        }
        if (k == 110) {  // 3.5 s into the pause: braked to rest (1.5 m/s at 0.5 m/s^2 takes 3 s)
          for (const v1::AgentState& a : f.agents()) paused_from[a.id()] = a;
        }
        if (k == 150) {  // 2 s later
          held_move = 0;
          for (const v1::AgentState& a : f.agents()) {
            EXPECT_EQ(a.control(), v1::CONTROL_PAUSED) << a.id();
            const v1::AgentState& b = paused_from.at(a.id());
            held_move = std::max(held_move,
                                 std::hypot(a.position().x() - b.position().x(), a.position().y() - b.position().y()));
          }
        }
        if (k == 160) {
          v1::UpdateSessionRequest r;
          r.mutable_resume();
          update(r);
          silent_from_ = f.tick() + 40;
          silent_until_ = f.tick() + 100;
        }
        if (k == 300) {
          v1::UpdateSessionRequest r;
          v1::GaussianComponent* g = r.mutable_density()->mutable_gaussian_mixture()->add_components();
          g->set_weight(2000);
          g->mutable_mean()->set_x(100);
          g->mutable_mean()->set_y(60);
          for (double c : {60.0, 0.0, 0.0, 60.0}) g->add_covariance(c);
          r.mutable_density()->mutable_gaussian_mixture()->set_floor(0.02);
          update(r);
        }
      },
      &first);
  ASSERT_EQ(first.size(), 340u);
  bool lost = false, rejoined = false;
  for (const v1::Frame& f : first) {
    for (const v1::AgentState& a : f.agents()) {
      if (a.id() != "e") continue;
      if (a.mode() == v1::AGENT_LOST) lost = true;
      if (lost && a.mode() == v1::AGENT_ACTIVE) rejoined = true;
    }
  }
  EXPECT_TRUE(lost);
  EXPECT_TRUE(rejoined);
  const int status = server_.Kill(SIGKILL);
  ASSERT_TRUE(WIFSIGNALED(status)) << server_.Log();

  // Run 2: the restarted server; the robots stood still while it was down.
  Spawn(dir, "second.log");
  std::vector<v1::Frame> second;
  drive(
      100, [](int, const v1::Frame&) {}, &second);
  ASSERT_EQ(second.size(), 100u);
  EXPECT_GT(second.front().resumed_at_tick(), first.back().tick()) << "a tick number used twice";

  // Every pair of consecutive frames of a run, each agent active in both; in run 2 from each
  // agent's re-anchoring on (its first frame not holding: there its setpoint starts from the
  // robot's report, at rest, and goes one step within the limits).
  for (const std::vector<v1::Frame>* run : {&first, &second}) {
    std::map<std::string, bool> anchored;
    for (size_t i = 1; i < run->size(); ++i) {
      const v1::Frame &b = (*run)[i - 1], &a = (*run)[i];
      if (a.tick() != b.tick() + 1) continue;
      for (const v1::AgentState& x : a.agents()) {
        if (x.mode() != v1::AGENT_ACTIVE) continue;
        if (run == &second && !anchored[x.id()]) {
          if (x.setpoint_mode() == v1::SETPOINT_HOLDING) continue;
          anchored[x.id()] = true;
          // Placed at its robot's report and stepped once from rest.
          EXPECT_LE(std::hypot(x.position().x() - x.reported().x(), x.position().y() - x.reported().y()),
                    kSpeed / kRate + 1e-9)
              << x.id();
          EXPECT_LE(std::hypot(x.velocity().x(), x.velocity().y()),
                    (x.id() == "f" ? kOwnAcceleration : kAcceleration) / kRate + 1e-9)
              << x.id();
          continue;
        }
        for (const v1::AgentState& y : b.agents()) {
          if (y.id() == x.id() && y.mode() == v1::AGENT_ACTIVE) ratios.Add(y, x);
        }
      }
    }
    if (run == &second) {
      EXPECT_EQ(anchored.size(), 6u);
    }
  }
  std::printf(
      "[ figures  ] %d frames, %d pairs: largest speed %.9f, acceleration %.9f, turn rate %.9f of the limits; "
      "paused setpoints moved %.2g m over 2 s; %d late reports refused (%s)\n",
      frames_seen, ratios.pairs, ratios.speed, ratios.acceleration, ratios.turn, held_move, late_refused,
      late_error.c_str());
  EXPECT_GT(ratios.pairs, 6 * 350);
  EXPECT_LE(ratios.speed, 1 + 1e-6);
  EXPECT_LE(ratios.acceleration, 1 + 1e-6);
  EXPECT_LE(ratios.turn, 1 + 1e-6);
  EXPECT_GT(ratios.speed, 0.5);
  EXPECT_GE(held_move, 0);
  EXPECT_LE(held_move, 1e-3);
  EXPECT_GT(late_refused, 20);
}

}  // namespace
}  // namespace covplan::testing
