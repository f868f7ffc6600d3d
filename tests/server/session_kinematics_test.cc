// End-to-end test of a live session's kinematic limits (max_acceleration, max_turn_rate with
// max_speed): every pair of consecutive frames, for every agent in both, within the speed, the
// acceleration (of the velocity vector) and the turn rate, measured from the frames as a
// controller would, through the start from rest, a density update, a pause that brakes to rest
// and holds, a resume and a join.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "server/test_server.h"

namespace covplan::testing {
namespace {

class SessionKinematicsTest : public ServerTest {};

TEST_F(SessionKinematicsTest, EveryFrameKeepsTheSpeedAccelerationAndTurnRateLimits) {
  StartServer("kinematics");
  constexpr double kRate = 20, kSpeed = 1.5, kAcceleration = 1, kTurnRate = 1.5;
  v1::CreateSessionRequest create;
  create.set_region_id(UploadYard());
  for (const char* id : {"a", "b", "c", "d"}) create.add_agents()->set_id(id);
  create.mutable_agents(3)->set_max_acceleration(0.5);  // its own, below the session's
  create.set_rate_hz(kRate);
  create.set_max_speed(kSpeed);
  create.set_max_acceleration(kAcceleration);
  create.set_max_turn_rate(kTurnRate);
  v1::Session session;
  grpc::Status made = client_->sessions->CreateSession(Deadline().get(), create, &session);
  ASSERT_TRUE(made.ok()) << made.error_message();

  // The updates, each from its own thread at its frame, while this thread reads every frame.
  auto update = [&](v1::UpdateSessionRequest r) {
    r.set_id(session.id());
    v1::Session out;
    grpc::Status s = client_->sessions->UpdateSession(Deadline().get(), r, &out);
    EXPECT_TRUE(s.ok()) << s.error_message();
  };
  std::vector<std::thread> updates;
  v1::UpdateSessionRequest density, pause, resume, join;
  v1::GaussianMixture* mixture = density.mutable_density()->mutable_gaussian_mixture();
  v1::GaussianComponent* g = mixture->add_components();
  g->set_weight(1);
  g->mutable_mean()->set_x(20);
  g->mutable_mean()->set_y(20);
  for (double c : {64.0, 0.0, 0.0, 64.0}) g->add_covariance(c);
  mixture->set_floor(0.01);
  pause.mutable_pause();
  resume.mutable_resume();
  join.mutable_join()->set_id("late");

  auto ctx = Deadline(60);
  v1::WatchSessionRequest watch;
  watch.set_id(session.id());
  auto reader = client_->sessions->WatchSession(ctx.get(), watch);
  std::map<int64_t, v1::Frame> frames;  // by tick
  v1::Frame frame;
  int64_t paused_at = 0;
  while (reader->Read(&frame)) {
    frames[frame.tick()] = frame;
    const size_t n = frames.size();
    if (n == 40) updates.emplace_back(update, density);
    if (n == 120) updates.emplace_back(update, pause);
    if (paused_at == 0 && n > 120 && !frame.agents().empty() && frame.agents(0).control() == v1::CONTROL_PAUSED) {
      paused_at = frame.tick();
    }
    if (paused_at && frame.tick() == paused_at + 90) updates.emplace_back(update, resume);
    if (paused_at && frame.tick() == paused_at + 130) updates.emplace_back(update, join);
    if (paused_at && frame.tick() >= paused_at + 230) break;
  }
  ctx->TryCancel();
  reader->Finish().IgnoreError();
  for (std::thread& t : updates) t.join();
  ASSERT_GT(paused_at, 0) << "no frame showed the pause";

  const double dt = 1 / kRate;
  double speed = 0, acceleration = 0, turn = 0;
  int pairs = 0;
  for (auto it = std::next(frames.begin()); it != frames.end(); ++it) {
    auto before = std::prev(it);
    if (before->first + 1 != it->first) continue;  // a frame skipped: no pair
    for (const v1::AgentState& a : it->second.agents()) {
      if (a.mode() != v1::AGENT_ACTIVE) continue;
      for (const v1::AgentState& b : before->second.agents()) {
        if (b.id() != a.id() || b.mode() != v1::AGENT_ACTIVE) continue;
        const double limit_a = a.id() == "d" ? 0.5 : kAcceleration;
        const double vx = (a.position().x() - b.position().x()) / dt, vy = (a.position().y() - b.position().y()) / dt;
        speed = std::max(speed, std::hypot(vx, vy) / kSpeed);
        acceleration = std::max(acceleration, std::hypot(vx - b.velocity().x(), vy - b.velocity().y()) / dt / limit_a);
        turn = std::max(turn, std::abs(std::remainder(a.heading() - b.heading(), 2 * M_PI)) / dt / kTurnRate);
        EXPECT_NEAR(vx, a.velocity().x(), 1e-6);
        EXPECT_NEAR(vy, a.velocity().y(), 1e-6);
        ++pairs;
      }
    }
  }
  std::printf(
      "%d pairs of consecutive frames over %zu frames: largest speed %.9f, acceleration %.9f, turn rate %.9f "
      "of the limits\n",
      pairs, frames.size(), speed, acceleration, turn);
  EXPECT_GT(pairs, 4 * 200);
  EXPECT_LE(speed, 1 + 1e-6);
  EXPECT_LE(acceleration, 1 + 1e-6);
  EXPECT_LE(turn, 1 + 1e-6);
  EXPECT_GT(speed, 0.5);  // they did move, and fast

  // Paused: braked to rest within 4 s (1.5 m/s at d's 0.5 m/s^2 takes 3 s), then held to the
  // millimetre until the resume.
  ASSERT_TRUE(frames.count(paused_at + 80) && frames.count(paused_at + 89)) << "frames of the pause were skipped";
  const v1::Frame& still = frames[paused_at + 80];
  for (const v1::AgentState& a : still.agents()) {
    EXPECT_EQ(a.control(), v1::CONTROL_PAUSED) << a.id();
    EXPECT_LT(std::hypot(a.velocity().x(), a.velocity().y()), 1e-9) << a.id();
    for (const v1::AgentState& b : frames[paused_at + 89].agents()) {
      if (b.id() != a.id()) continue;
      EXPECT_LT(std::hypot(a.position().x() - b.position().x(), a.position().y() - b.position().y()), 1e-3) << a.id();
    }
  }
  // A bad limit is refused by name.
  v1::UpdateSessionRequest bad;
  bad.set_id(session.id());
  bad.mutable_settings()->set_max_turn_rate(-1);
  v1::Session out;
  grpc::Status refused = client_->sessions->UpdateSession(Deadline().get(), bad, &out);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(refused.error_message().find("settings.max_turn_rate"), std::string::npos) << refused.error_message();
  // An agent's own, named as sent.
  v1::UpdateSessionRequest own;
  own.set_id(session.id());
  v1::AgentSpeed* own_speed = own.mutable_settings()->add_agent_speeds();
  own_speed->set_agent_id("d");
  own_speed->set_max_acceleration(101);
  refused = client_->sessions->UpdateSession(Deadline().get(), own, &out);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(refused.error_message().find("settings.agent_speeds[0].max_acceleration"), std::string::npos)
      << refused.error_message();
}

}  // namespace
}  // namespace covplan::testing
