// A site surveyed in longitude/latitude (RFC 7946 GeoJSON) used end to end: the region is placed
// in a local metric frame, its outputs come back in longitude/latitude on request, and a fleet
// can report and receive setpoints in longitude/latitude.
#include <cmath>
#include <sstream>

#include <gtest/gtest.h>

#include "server/lonlat_site.h"
#include "server/test_server.h"

namespace covplan::testing {
namespace {

class LonLatTest : public ServerTest {};

TEST_F(LonLatTest, ASiteInLongitudeLatitudeIsPlannedAndDrivenInIt) {
  StartServer("lonlat");
  for (const Site site : {Site{13.4050, 52.5200}, Site{-70.6483, -33.4569}}) {
    v1::CreateRegionRequest upload;
    upload.set_geojson(LonLatGeoJson(site));
    v1::Region region;
    grpc::Status s = client_->regions->CreateRegion(Deadline().get(), upload, &region);
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_EQ(region.frame().crs(), "EPSG:4326");
    EXPECT_EQ(region.frame().detected_by(), "coordinates");
    // The area is the yard's in square metres: 8400 - 100 - 150 - 2 triangles... measured
    // against the metric layout (the shoelace of kYard).
    double area = 0;
    for (size_t r = 0; r < kYard.size(); ++r) {
      double twice = 0;
      for (size_t i = 0; i + 1 < kYard[r].size(); ++i) {
        twice += kYard[r][i].first * kYard[r][i + 1].second - kYard[r][i + 1].first * kYard[r][i].second;
      }
      area += (r == 0 ? 1 : -1) * std::abs(twice) / 2;
    }
    EXPECT_NEAR(region.area(), area, 1e-4 * area) << site.lat0;

    // Every point converts to local metres and back to within a millimetre.
    v1::MapPointsRequest to_local;
    to_local.set_region_id(region.id());
    to_local.set_direction(v1::MapPointsRequest::FROM_INPUT);
    for (const auto& ring : kYard) {
      for (const auto& [x, y] : ring) *to_local.add_points() = site.LonLat(x, y);
    }
    v1::MapPointsResponse local;
    ASSERT_TRUE(client_->regions->MapPoints(Deadline().get(), to_local, &local).ok());
    v1::MapPointsRequest back_request = to_local;
    back_request.set_direction(v1::MapPointsRequest::TO_INPUT);
    *back_request.mutable_points() = local.points();
    v1::MapPointsResponse back;
    ASSERT_TRUE(client_->regions->MapPoints(Deadline().get(), back_request, &back).ok());
    ASSERT_EQ(back.points_size(), to_local.points_size());
    for (int i = 0; i < back.points_size(); ++i) {
      EXPECT_LT(site.Metres(back.points(i), to_local.points(i)), 1e-3) << i;
    }
    // Local distances are metres: the fence's 120 m south side.
    EXPECT_NEAR(std::hypot(local.points(1).x() - local.points(0).x(), local.points(1).y() - local.points(0).y()), 120,
                0.01);

    // A plan answered in longitude/latitude: its centroids lie on the site.
    v1::CreatePlanRequest plan_request;
    plan_request.set_region_id(region.id());
    plan_request.set_agents(4);
    plan_request.set_input_coordinates(true);
    v1::Plan plan;
    s = client_->plans->CreatePlan(Deadline(120).get(), plan_request, &plan);
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_TRUE(plan.balanced());
    for (const v1::Point& c : plan.centroids()) {
      EXPECT_GT(c.x(), site.lon0);
      EXPECT_LT(c.x(), site.LonLat(120, 0).x());
      EXPECT_GT(c.y(), site.lat0);
      EXPECT_LT(c.y(), site.LonLat(0, 70).y());
    }

    // A fleet that speaks longitude/latitude: a report 5 cm south of the fence is projected by
    // 5 cm, and the frames' setpoints are on the site in degrees.
    v1::CreateSessionRequest session_request;
    session_request.set_region_id(region.id());
    session_request.add_agents()->set_id("a");
    session_request.add_agents()->set_id("b");
    session_request.set_rate_hz(20);
    v1::Session session;
    ASSERT_TRUE(client_->sessions->CreateSession(Deadline().get(), session_request, &session).ok());
    auto ctx = Deadline(30);
    auto stream = client_->sessions->Drive(ctx.get());
    v1::DriveRequest hello;
    hello.set_session_id(session.id());
    hello.set_input_coordinates(true);
    v1::AgentReport* r = hello.add_reports();
    r->set_agent_id("a");
    *r->mutable_position() = site.LonLat(60, -0.05);
    ASSERT_TRUE(stream->Write(hello));
    v1::Frame frame;
    bool answered = false;
    for (int k = 0; k < 20 && !answered && stream->Read(&frame); ++k) {
      for (const v1::ReportResult& result : frame.report_results()) {
        answered = true;
        EXPECT_EQ(result.outcome(), v1::REPORT_PROJECTED) << result.error();
        EXPECT_NEAR(result.distance(), 0.05, 1e-3);
        EXPECT_LT(site.Metres(result.position(), site.LonLat(60, 0)), 1e-3);
      }
    }
    EXPECT_TRUE(answered);
    for (const v1::AgentState& a : frame.agents()) {
      if (a.mode() != v1::AGENT_ACTIVE) continue;
      EXPECT_NEAR(a.position().x(), site.lon0, 0.01);
      EXPECT_NEAR(a.position().y(), site.lat0, 0.01);
    }
    stream->WritesDone();
    while (stream->Read(&frame)) {
    }
    EXPECT_TRUE(stream->Finish().ok());
  }
  // Declared frames: the same rings in planar metres stated as such, and an unknown CRS.
  v1::CreateRegionRequest stated;
  stated.set_geojson(LonLatGeoJson(Site{13.4050, 52.5200}));
  stated.mutable_frame()->set_crs("EPSG:999999");
  v1::Region region;
  grpc::Status s = client_->regions->CreateRegion(Deadline().get(), stated, &region);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("frame.crs"), std::string::npos) << s.error_message();
}

}  // namespace
}  // namespace covplan::testing
