// A simulated fleet on a live session over gRPC, on a site surveyed in longitude/latitude: six
// round robots that follow their setpoints a little slower than allowed and report with GNSS-like
// noise, one with its own speed limit, one that falls silent (its setpoint holds, then it is
// lost) and comes back, bad reports, a density change, and a server restart the session resumes
// from. Every frame's setpoints are checked against the speed limits and the walls' clearance.
#include <cmath>
#include <map>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <Eigen/Core>

#include "covplan/geometry/geojson.h"
#include "covplan/geometry/region.h"
#include "server/lonlat_site.h"
#include "server/test_server.h"

namespace covplan::testing {
namespace {

class FleetTest : public ServerTest {};

// Metres from p to the nearer of the yard's fence and building.
double Clearance(const Region& yard, const Eigen::Vector2d& p) {
  return std::min(DistanceToRing(yard.outer, p), DistanceToRing(yard.hole, p));
}

Region YardRegion() {
  return ParseGeoJsonRegion(ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson")).value();
}

TEST_F(FleetTest, SimulatedFleetGetsFollowableSetpoints) {
  ServerConfig config = TestConfig(FreshDataDir("fleet"));
  config.session_save_seconds = 0.2;
  StartServer(config);
  const double rate = 20, period = 1 / rate;
  const Site site{11.5820, 48.1351};  // Munich
  v1::CreateRegionRequest upload;
  upload.set_geojson(LonLatGeoJson(site));
  v1::Region surveyed;
  ASSERT_TRUE(client_->regions->CreateRegion(Deadline().get(), upload, &surveyed).ok());
  ASSERT_EQ(surveyed.frame().crs(), "EPSG:4326");
  v1::CreateSessionRequest request;
  request.set_region_id(surveyed.id());
  for (const char* id : {"a", "b", "c", "d", "e", "f"}) request.add_agents()->set_id(id);
  request.mutable_agents(5)->set_max_speed(0.5);
  request.set_rate_hz(rate);
  request.set_time_scale(5);
  request.set_max_speed(1.5);
  request.set_lost_after_s(1.0);
  request.set_robot_radius(0.3);
  request.mutable_agents(2)->set_robot_radius(0.4);  // the session keeps the largest robot's clearance
  // The walls in the local frame, as the server placed them (clearance is measured against these).
  const Region yard = ParseGeoJsonRegion(surveyed.geojson()).value();
  double closest = 1e9;
  v1::Session session;
  ASSERT_TRUE(client_->sessions->CreateSession(Deadline().get(), request, &session).ok());

  auto ctx = Deadline(60);
  auto stream = client_->sessions->Drive(ctx.get());
  v1::DriveRequest hello;
  hello.set_session_id(session.id());
  ASSERT_TRUE(stream->Write(hello));

  std::mt19937 rng(2026);
  std::normal_distribution<double> noise(0, 0.05);
  std::map<std::string, Eigen::Vector2d> robot;          // where each robot really is
  std::map<std::string, Eigen::Vector2d> last_setpoint;  // per agent, from the previous frame
  int64_t last_tick = 0;
  int frames = 0, checked_steps = 0, at_limit = 0, projected = 0;
  bool e_held = false, e_lost = false, e_back = false, density_changed = false, bad_answered = false;
  std::optional<Eigen::Vector2d> e_hold_at;
  double worst_ratio = 0;
  v1::Frame frame;
  while (frames < 160 && stream->Read(&frame)) {
    ++frames;
    ASSERT_GT(frame.tick(), last_tick) << "a repeated frame";
    const int64_t steps = last_tick ? frame.tick() - last_tick : 1;
    last_tick = frame.tick();
    for (const v1::ReportResult& r : frame.report_results()) {
      if (r.message() == 82) {  // the bad message below: its two bad reports refused, by name
        if (r.agent_id() == "zz") {
          EXPECT_EQ(r.outcome(), v1::REPORT_REJECTED);
          EXPECT_NE(r.error().find(".agent_id"), std::string::npos) << r.error();
          bad_answered = true;
          continue;
        }
        if (r.outcome() == v1::REPORT_REJECTED) {
          EXPECT_NE(r.error().find("outside the region"), std::string::npos) << r.error();
          continue;
        }
      }
      ASSERT_NE(r.outcome(), v1::REPORT_REJECTED) << r.error();
      projected += r.outcome() == v1::REPORT_PROJECTED;
    }
    for (const v1::BarState& b : frame.bars()) {
      for (const v1::Point& q : b.polyline()) closest = std::min(closest, Clearance(yard, {q.x(), q.y()}));
    }
    v1::DriveRequest reports;
    for (const v1::AgentState& a : frame.agents()) {
      const Eigen::Vector2d p(a.position().x(), a.position().y());
      const double limit = a.id() == "f" ? 0.5 : 1.5;
      EXPECT_EQ(a.max_speed(), limit);
      if (a.mode() == v1::AGENT_ACTIVE) {
        closest = std::min(closest, Clearance(yard, p));
        auto prev = last_setpoint.find(a.id());
        if (prev != last_setpoint.end()) {
          const double step = (p - prev->second).norm();
          ASSERT_LE(step, limit * period * steps) << a.id() << " tick " << frame.tick();
          worst_ratio = std::max(worst_ratio, step / (limit * period * steps));
          if (steps == 1) {
            ++checked_steps;
            at_limit += step > 0.999 * limit * period;
            EXPECT_NEAR(a.velocity().x() * period, p.x() - prev->second.x(), 1e-9);
            EXPECT_NEAR(a.velocity().y() * period, p.y() - prev->second.y(), 1e-9);
            if (step > 1e-6) {
              EXPECT_NEAR(std::remainder(a.heading() - std::atan2(p.y() - prev->second.y(), p.x() - prev->second.x()),
                                         2 * M_PI),
                          0, 1e-9);
            }
          }
        }
        last_setpoint[a.id()] = p;
        if (!robot.count(a.id())) robot[a.id()] = p;
      } else {
        last_setpoint.erase(a.id());
      }
      // e is silent from frame 40 to frame 100: its setpoint holds, then it is lost.
      if (a.id() == "e" && frames > 40 && frames < 100) {
        if (a.mode() == v1::AGENT_ACTIVE && a.setpoint_mode() == v1::SETPOINT_HOLDING) {
          if (e_hold_at) {
            EXPECT_EQ(p, *e_hold_at);
          }
          e_hold_at = p;
          e_held = true;
        }
        if (a.mode() == v1::AGENT_LOST) e_lost = true;
        continue;
      }
      if (a.id() == "e" && frames >= 100 && a.mode() == v1::AGENT_ACTIVE && e_lost) e_back = true;
      // The robot drives towards its setpoint at 90 % of its limit and reports with noise.
      if (a.mode() == v1::AGENT_ACTIVE) {
        Eigen::Vector2d& r = robot[a.id()];
        const Eigen::Vector2d to = p - r;
        const double reach = 0.9 * limit * period;
        r += to.norm() <= reach ? to : Eigen::Vector2d(to.normalized() * reach);
      }
      auto r = robot.find(a.id());
      if (r == robot.end()) continue;
      v1::AgentReport* report = reports.add_reports();
      report->set_agent_id(a.id());
      report->mutable_position()->set_x(r->second.x() + noise(rng));
      report->mutable_position()->set_y(r->second.y() + noise(rng));
    }
    if (frames == 81) {  // message 82 of the stream (message 1 named the session)
      v1::AgentReport* unknown = reports.add_reports();
      unknown->set_agent_id("zz");
      unknown->mutable_position()->set_x(10);
      unknown->mutable_position()->set_y(10);
      v1::AgentReport* far = reports.add_reports();
      far->set_agent_id("a");
      far->mutable_position()->set_x(500);
      far->mutable_position()->set_y(500);
    }
    ASSERT_TRUE(stream->Write(reports));
    if (frames == 60) {
      v1::UpdateSessionRequest update;
      update.set_id(session.id());
      v1::GaussianComponent* c = update.mutable_density()->mutable_gaussian_mixture()->add_components();
      c->set_weight(1);
      c->mutable_mean()->set_x(100), c->mutable_mean()->set_y(55);
      for (double v : {80.0, 0.0, 0.0, 80.0}) c->add_covariance(v);
      update.mutable_density()->mutable_gaussian_mixture()->set_floor(0.01);
      v1::Session updated;
      ASSERT_TRUE(client_->sessions->UpdateSession(Deadline().get(), update, &updated).ok());
      density_changed = true;
    }
  }
  EXPECT_EQ(frames, 160);
  EXPECT_TRUE(density_changed);
  EXPECT_TRUE(bad_answered);
  EXPECT_TRUE(e_held);
  EXPECT_TRUE(e_lost);
  EXPECT_TRUE(e_back);
  EXPECT_GT(checked_steps, 600);
  EXPECT_GT(at_limit, 50);  // the limits bind, so the check above is not vacuous
  EXPECT_LE(worst_ratio, 1.0);
  // No setpoint and no point of a bar comes closer to the fence or the building than 0.4 m.
  EXPECT_GE(closest, 0.4);
  EXPECT_LT(closest, 0.45);  // and the bars do reach the free space's edge
  std::printf(
      "fleet: %d frames, %d steps checked, %d at the limit, worst step / limit %.12f, %d reports projected, "
      "closest setpoint or bar point %.12f m from a wall\n",
      frames, checked_steps, at_limit, worst_ratio, projected, closest);
  stream->WritesDone();
  while (stream->Read(&frame)) {
  }
  EXPECT_TRUE(stream->Finish().ok());

  // The last frame's setpoints in longitude/latitude and back: within a millimetre.
  v1::MapPointsRequest to_input;
  to_input.set_region_id(surveyed.id());
  to_input.set_direction(v1::MapPointsRequest::TO_INPUT);
  for (const v1::AgentState& a : frame.agents()) {
    if (a.mode() == v1::AGENT_ACTIVE) *to_input.add_points() = a.position();
  }
  v1::MapPointsResponse degrees, metres;
  ASSERT_TRUE(client_->regions->MapPoints(Deadline().get(), to_input, &degrees).ok());
  v1::MapPointsRequest back = to_input;
  back.set_direction(v1::MapPointsRequest::FROM_INPUT);
  *back.mutable_points() = degrees.points();
  ASSERT_TRUE(client_->regions->MapPoints(Deadline().get(), back, &metres).ok());
  for (int i = 0; i < to_input.points_size(); ++i) {
    EXPECT_NEAR(degrees.points(i).x(), site.lon0, 0.01);
    EXPECT_LT(std::hypot(metres.points(i).x() - to_input.points(i).x(), metres.points(i).y() - to_input.points(i).y()),
              1e-3);
  }

  // The server restarts: the session goes on from its last save, the tick continued, each setpoint
  // where its robot last reported (the robots had left the saved setpoints behind).
  const v1::Frame before = frame;
  client_.reset();
  server_.reset();
  StartServer(config);
  auto resumed_ctx = Deadline(30);
  auto resumed = client_->sessions->Drive(resumed_ctx.get());
  ASSERT_TRUE(resumed->Write(hello));
  v1::Frame after;
  ASSERT_TRUE(resumed->Read(&after));
  EXPECT_GT(after.tick(), before.tick());
  EXPECT_LT(after.tick(), before.tick() + 60);
  EXPECT_GT(after.sim_time(), before.sim_time());
  int continued = 0;
  for (const v1::AgentState& a : after.agents()) {
    if (a.mode() != v1::AGENT_ACTIVE) continue;
    for (const v1::AgentState& b : before.agents()) {
      if (b.id() != a.id() || b.mode() != v1::AGENT_ACTIVE) continue;
      const double limit = a.id() == "f" ? 0.5 : 1.5;
      ASSERT_TRUE(a.has_reported() && b.has_reported()) << a.id();
      EXPECT_LT(std::hypot(a.position().x() - a.reported().x(), a.position().y() - a.reported().y()), 1e-6) << a.id();
      // The robot's last report is no farther from the one before the restart than it could
      // drive in between, give or take its 5 cm noise.
      EXPECT_LE(std::hypot(a.reported().x() - b.reported().x(), a.reported().y() - b.reported().y()),
                limit * period * static_cast<double>(after.tick() - before.tick()) + 0.3)
          << a.id();
      // A driven session resumes holding: the robots must report before their setpoints move on.
      EXPECT_EQ(a.setpoint_mode(), v1::SETPOINT_HOLDING) << a.id();
      ++continued;
    }
  }
  EXPECT_GE(continued, 5);
  std::printf("restart: tick %lld -> %lld, sim time %.3f -> %.3f, %d setpoints continued\n",
              static_cast<long long>(before.tick()), static_cast<long long>(after.tick()), before.sim_time(),
              after.sim_time(), continued);
  resumed->WritesDone();
  while (resumed->Read(&after)) {
  }
  EXPECT_TRUE(resumed->Finish().ok());
}

TEST_F(FleetTest, PlansKeepTheRobotRadiusFromEveryWall) {
  StartServer("plan_radius");
  const Region yard = YardRegion();
  for (const char* strategy : {"sectorial", "voronoi-mapped"}) {
    v1::CreatePlanRequest request;
    request.set_region_id(UploadYard());
    request.set_agents(6);
    request.set_strategy(strategy);
    request.set_robot_radius(0.5);
    v1::Plan plan;
    grpc::Status s = client_->plans->CreatePlan(Deadline(120).get(), request, &plan);
    ASSERT_TRUE(s.ok()) << s.error_message();
    double closest = 1e9;
    int points = 0;
    for (const v1::Polyline& path : plan.paths()) {
      for (int i = 0; i + 1 < path.points_size(); ++i) {
        const Eigen::Vector2d a(path.points(i).x(), path.points(i).y()),
            b(path.points(i + 1).x(), path.points(i + 1).y());
        for (int k = 0; k <= 8; ++k, ++points) closest = std::min(closest, Clearance(yard, a + (b - a) * (k / 8.0)));
      }
    }
    for (const v1::Point& c : plan.centroids()) closest = std::min(closest, Clearance(yard, {c.x(), c.y()}));
    for (const v1::Bar& bar : plan.bars()) {
      for (const v1::Point& q : bar.polyline()) closest = std::min(closest, Clearance(yard, {q.x(), q.y()}));
    }
    EXPECT_GT(points, 100) << strategy;
    EXPECT_GE(closest, 0.5) << strategy;
    std::printf(
        "%s plan, robot radius 0.5 m: closest path, centroid or bar point %.12f m from a wall (%d path points)\n",
        strategy, closest, points);
  }
  // A robot too large to fit in the yard is refused, naming the field. (One too large to pass
  // between the building and the fence plans round both: the fence goes round the building.)
  v1::CreatePlanRequest big;
  big.set_region_id(UploadYard());
  big.set_agents(2);
  big.set_robot_radius(40);
  v1::Plan plan;
  grpc::Status s = client_->plans->CreatePlan(Deadline(60).get(), big, &plan);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("robot_radius"), std::string::npos) << s.error_message();
}

}  // namespace
}  // namespace covplan::testing
