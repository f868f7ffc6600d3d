// A site surveyed in longitude/latitude (RFC 7946 GeoJSON) used end to end: the region is placed
// in a local metric frame, its outputs come back in longitude/latitude on request, and a fleet
// can report and receive setpoints in longitude/latitude.
#include <cmath>
#include <sstream>

#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"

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

// A yard of 0.001 x 0.001 degrees at 13.4 E 52.5 N (about 68 x 111 m) with a building and a
// keep-out zone inside it; `properties` goes into the site feature.
std::string TwoObstacleLonLat(const std::string& properties) {
  return R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{)" + properties +
         R"(},"geometry":{"type":"Polygon","coordinates":[
        [[13.4,52.5],[13.401,52.5],[13.401,52.501],[13.4,52.501],[13.4,52.5]],
        [[13.4003,52.5003],[13.4003,52.5006],[13.4006,52.5006],[13.4006,52.5003],[13.4003,52.5003]]]}},
      {"type":"Feature","properties":{"role":"keep-out"},"geometry":{"type":"Polygon","coordinates":[
        [[13.4008,52.5008],[13.4009,52.5008],[13.4009,52.5009],[13.4008,52.5009],[13.4008,52.5008]]]}}]})";
}

// Every input may be given in longitude/latitude (input_coordinates): a plan's starts and inline
// density, a session's agents and density, a join, a density update, a raster. Each is checked
// against the same input converted by MapPoints and sent in metres: the plan is the same plan,
// the stored positions are the same positions; a uniform raster in degrees over the site weighs
// what the uniform density of its value does.
TEST_F(LonLatTest, EveryInputMayBeInLongitudeLatitude) {
  StartServer("lonlat_inputs");
  const Site site{11.5820, 48.1351};  // Munich
  v1::CreateRegionRequest upload;
  upload.set_geojson(LonLatGeoJson(site));
  v1::Region region;
  ASSERT_TRUE(client_->regions->CreateRegion(Deadline().get(), upload, &region).ok());
  auto to_local = [&](const std::vector<v1::Point>& points) {
    v1::MapPointsRequest request;
    request.set_region_id(region.id());
    request.set_direction(v1::MapPointsRequest::FROM_INPUT);
    for (const v1::Point& p : points) *request.add_points() = p;
    v1::MapPointsResponse out;
    EXPECT_TRUE(client_->regions->MapPoints(Deadline().get(), request, &out).ok());
    return std::vector<v1::Point>(out.points().begin(), out.points().end());
  };
  auto near = [](const v1::Point& a, const v1::Point& b) { return std::hypot(a.x() - b.x(), a.y() - b.y()); };
  const std::vector<v1::Point> starts = {site.LonLat(10, 10), site.LonLat(110, 10), site.LonLat(110, 60),
                                         site.LonLat(10, 60)};
  const v1::Point mean = site.LonLat(100, 60);
  const std::vector<v1::Point> local = to_local({starts[0], starts[1], starts[2], starts[3], mean});
  ASSERT_EQ(local.size(), 5u);

  // The plan: in degrees with input_coordinates, and the same in metres.
  auto density = [](const v1::Point& at) {
    v1::DensitySpec d;
    v1::GaussianComponent* c = d.mutable_gaussian_mixture()->add_components();
    c->set_weight(1000);
    *c->mutable_mean() = at;
    for (double v : {40.0, 0.0, 0.0, 40.0}) c->add_covariance(v);
    d.mutable_gaussian_mixture()->set_floor(0.01);
    return d;
  };
  v1::CreatePlanRequest in_degrees;
  in_degrees.set_region_id(region.id());
  for (const v1::Point& p : starts) *in_degrees.add_start() = p;
  *in_degrees.mutable_density() = density(mean);
  in_degrees.set_input_coordinates(true);
  v1::CreatePlanRequest in_metres = in_degrees;
  in_metres.set_input_coordinates(false);
  for (int i = 0; i < 4; ++i) *in_metres.mutable_start(i) = local[static_cast<size_t>(i)];
  *in_metres.mutable_density() = density(local[4]);
  v1::Plan degrees_plan, metres_plan;
  grpc::Status s = client_->plans->CreatePlan(Deadline(300).get(), in_degrees, &degrees_plan);
  ASSERT_TRUE(s.ok()) << s.error_message();
  s = client_->plans->CreatePlan(Deadline(300).get(), in_metres, &metres_plan);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_TRUE(degrees_plan.balanced());
  EXPECT_NEAR(degrees_plan.total_mass(), metres_plan.total_mass(), 1e-9 * metres_plan.total_mass());
  ASSERT_EQ(degrees_plan.centroids_size(), metres_plan.centroids_size());
  const std::vector<v1::Point> centroids_local =
      to_local(std::vector<v1::Point>(degrees_plan.centroids().begin(), degrees_plan.centroids().end()));
  for (int i = 0; i < metres_plan.centroids_size(); ++i) {
    EXPECT_LT(near(centroids_local[static_cast<size_t>(i)], metres_plan.centroids(i)), 1e-3) << i;
  }
  // A start in degrees without the flag is metres far off the site: refused by name.
  v1::CreatePlanRequest unflagged = in_degrees;
  unflagged.set_input_coordinates(false);
  s = client_->plans->CreatePlan(Deadline(120).get(), unflagged, &degrees_plan);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("start[0]"), std::string::npos) << s.error_message();

  // A session in degrees: stored in metres, where MapPoints puts them.
  v1::CreateSessionRequest session_request;
  session_request.set_region_id(region.id());
  for (int i = 0; i < 3; ++i) {
    v1::AgentSpec* a = session_request.add_agents();
    a->set_id(absl::StrCat("r", i));
    *a->mutable_position() = starts[static_cast<size_t>(i)];
  }
  *session_request.mutable_density() = density(mean);
  session_request.set_input_coordinates(true);
  v1::Session session;
  s = client_->sessions->CreateSession(Deadline(120).get(), session_request, &session);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_FALSE(session.spec().input_coordinates());
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(near(session.spec().agents(i).position(), local[static_cast<size_t>(i)]), 1e-6) << i;
  }
  EXPECT_LT(near(session.spec().density().gaussian_mixture().components(0).mean(), local[4]), 1e-6);
  // A join in degrees.
  v1::UpdateSessionRequest join;
  join.set_id(session.id());
  join.mutable_join()->set_id("r3");
  *join.mutable_join()->mutable_position() = starts[3];
  join.set_input_coordinates(true);
  v1::Session joined;
  s = client_->sessions->UpdateSession(Deadline(60).get(), join, &joined);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_EQ(joined.spec().agents_size(), 4);
  EXPECT_LT(near(joined.spec().agents(3).position(), local[3]), 1e-6);
  // A density update in degrees: a uniform raster of 2 per m^2 over a box round the site, in
  // degrees; resampled to metres, it weighs twice the region's area.
  v1::UpdateSessionRequest raster;
  raster.set_id(session.id());
  raster.set_input_coordinates(true);
  v1::Raster* r = raster.mutable_density()->mutable_raster();
  const v1::Point lo = site.LonLat(-20, -20), hi = site.LonLat(140, 90);
  for (double b : {lo.x(), lo.y(), hi.x(), hi.y()}) r->add_bounds(b);
  r->set_width(40);
  r->set_height(30);
  for (int i = 0; i < 40 * 30; ++i) r->add_values(2.0);
  v1::Session rastered;
  s = client_->sessions->UpdateSession(Deadline(60).get(), raster, &rastered);
  ASSERT_TRUE(s.ok()) << s.error_message();
  const v1::Raster& metric = rastered.spec().density().raster();
  ASSERT_EQ(metric.bounds_size(), 4);
  // Metres now: the box is 160 m x 110 m.
  EXPECT_NEAR(metric.bounds(2) - metric.bounds(0), 160, 0.5);
  EXPECT_NEAR(metric.bounds(3) - metric.bounds(1), 110, 0.5);
  v1::WatchSessionRequest watch;
  watch.set_id(session.id());
  auto ctx = Deadline(30);
  auto reader = client_->sessions->WatchSession(ctx.get(), watch);
  v1::Frame frame;
  bool weighed = false;
  for (int k = 0; k < 100 && !weighed && reader->Read(&frame); ++k) {
    weighed = frame.revision() >= rastered.revision() &&
              std::abs(frame.total_mass() - 2 * region.area()) < 1e-3 * region.area();
  }
  EXPECT_TRUE(weighed) << "total mass " << frame.total_mass() << ", twice the area " << 2 * region.area();
  ctx->TryCancel();
  reader->Finish().IgnoreError();
  // A mean PROJ cannot place is refused by name.
  v1::UpdateSessionRequest bad;
  bad.set_id(session.id());
  bad.set_input_coordinates(true);
  *bad.mutable_density() = density(site.LonLat(0, 0));
  bad.mutable_density()->mutable_gaussian_mixture()->mutable_components(0)->mutable_mean()->set_y(std::nan(""));
  s = client_->sessions->UpdateSession(Deadline(60).get(), bad, &rastered);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("density.gaussian_mixture.components[0].mean"), std::string::npos)
      << s.error_message();
  // A raster past the server's cell limit is refused before it is resampled.
  v1::UpdateSessionRequest huge = raster;
  v1::Raster* big = huge.mutable_density()->mutable_raster();
  big->set_width(600);
  big->set_height(600);
  big->clear_values();
  for (int i = 0; i < 600 * 600; ++i) big->add_values(1.0);
  s = client_->sessions->UpdateSession(Deadline(60).get(), huge, &rastered);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("density: a raster of 600 x 600 = 360000 cells"), std::string::npos)
      << s.error_message();
}

TEST_F(LonLatTest, ANamedCentreInLongitudeLatitudeIsPartOfTheRegionAndSurvivesARestart) {
  const ServerConfig config = TestConfig(FreshDataDir("lonlat_centre"));
  StartServer(config);
  v1::CreateRegionRequest plain_request, named_request;
  plain_request.set_geojson(TwoObstacleLonLat(""));
  named_request.set_geojson(TwoObstacleLonLat(""));
  named_request.mutable_centre()->set_x(13.40085);  // inside the keep-out zone, the smaller obstacle
  named_request.mutable_centre()->set_y(52.50085);
  v1::Region plain, named;
  ASSERT_TRUE(client_->regions->CreateRegion(Deadline().get(), plain_request, &plain).ok());
  grpc::Status s = client_->regions->CreateRegion(Deadline().get(), named_request, &named);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(named.obstacles(), 2);
  EXPECT_NE(named.id(), plain.id());  // another centre, another region (and map)
  EXPECT_FALSE(plain.has_centre());
  ASSERT_TRUE(named.has_centre());
  // The centre is stored in local metres, and given back in degrees in the input GeoJSON.
  v1::MapPointsRequest to_local;
  to_local.set_region_id(named.id());
  to_local.set_direction(v1::MapPointsRequest::FROM_INPUT);
  *to_local.add_points() = named_request.centre();
  v1::MapPointsResponse local;
  ASSERT_TRUE(client_->regions->MapPoints(Deadline().get(), to_local, &local).ok());
  EXPECT_NEAR(named.centre().x(), local.points(0).x(), 1e-6);
  EXPECT_NEAR(named.centre().y(), local.points(0).y(), 1e-6);
  EXPECT_NE(named.input_geojson().find("\"centre\":[13.40085"), std::string::npos) << named.input_geojson();
  // The same in a GeoJSON property gives the same region.
  v1::CreateRegionRequest property_request;
  property_request.set_geojson(TwoObstacleLonLat(R"("centre":[13.40085,52.50085])"));
  v1::Region property;
  ASSERT_TRUE(client_->regions->CreateRegion(Deadline().get(), property_request, &property).ok());
  EXPECT_EQ(property.id(), named.id());

  // In the map the keep-out zone is the inner circle: a point 0.5 m off it maps near |w| = r, and
  // the building becomes the slit. Without the name it is the other way round.
  auto radius_near = [&](const std::string& id, double x, double y) {
    v1::MapPointsRequest request;
    request.set_region_id(id);
    request.set_target_vertices(4000);
    request.set_direction(v1::MapPointsRequest::TO_ANNULUS);
    request.add_points()->set_x(x);
    request.mutable_points(0)->set_y(y);
    v1::MapPointsResponse response;
    grpc::Status status = client_->regions->MapPoints(Deadline(120).get(), request, &response);
    EXPECT_TRUE(status.ok()) << status.error_message();
    if (!status.ok() || response.points_size() != 1) return std::make_pair(0.0, 0.0);
    return std::make_pair(std::hypot(response.points(0).x(), response.points(0).y()), response.inner_radius());
  };
  const double off_zone_x = named.centre().x() + 0.5 * 0.0001 * Site{13.4, 52.5}.MetresPerDegreeLon() + 0.5;
  const double off_zone_y = named.centre().y();
  const auto [named_w, named_r] = radius_near(named.id(), off_zone_x, off_zone_y);
  const auto [plain_w, plain_r] = radius_near(plain.id(), off_zone_x, off_zone_y);
  EXPECT_LT(named_w - named_r, 0.2 * named_r) << named_w << " " << named_r;
  EXPECT_GT(plain_w - plain_r, 0.5 * plain_r) << plain_w << " " << plain_r;
  v1::GetMapRequest map_request;
  map_request.set_region_id(named.id());
  map_request.set_target_vertices(4000);
  v1::MapSummary summary;
  ASSERT_TRUE(client_->regions->GetMap(Deadline(120).get(), map_request, &summary).ok());
  ASSERT_EQ(summary.obstacles_size(), 2);
  EXPECT_GT(summary.obstacles(1).slit_radius(), summary.inner_radius());

  // Planned about it: balanced, no collision.
  v1::CreatePlanRequest plan_request;
  plan_request.set_region_id(named.id());
  plan_request.set_agents(4);
  plan_request.set_target_vertices(4000);
  plan_request.mutable_parameters()->set_k_star(6);
  v1::Plan plan;
  s = client_->plans->CreatePlan(Deadline(120).get(), plan_request, &plan);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_TRUE(plan.balanced());
  EXPECT_EQ(plan.collisions(), 0);

  // A point in no obstacle is refused by the field's name, and nothing is stored.
  v1::CreateRegionRequest bad = named_request;
  bad.mutable_centre()->set_x(13.4001);
  bad.mutable_centre()->set_y(52.5001);
  v1::Region refused;
  s = client_->regions->CreateRegion(Deadline().get(), bad, &refused);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(s.error_message().rfind("centre: (", 0), 0u) << s.error_message();
  EXPECT_NE(s.error_message().find("lies in no obstacle"), std::string::npos) << s.error_message();
  v1::CreateRegionRequest bad_property;
  bad_property.set_geojson(TwoObstacleLonLat(R"("centre":[13.4001,52.5001])"));
  s = client_->regions->CreateRegion(Deadline().get(), bad_property, &refused);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(s.error_message().rfind("geojson: features[0].properties.centre: (", 0), 0u) << s.error_message();

  // After a restart the stored region has the same centre and maps the same.
  client_.reset();
  server_.reset();
  StartServer(config);
  v1::GetRegionRequest get;
  get.set_id(named.id());
  v1::Region again;
  ASSERT_TRUE(client_->regions->GetRegion(Deadline().get(), get, &again).ok());
  ASSERT_TRUE(again.has_centre());
  EXPECT_EQ(again.centre().x(), named.centre().x());
  EXPECT_EQ(again.centre().y(), named.centre().y());
  const auto [again_w, again_r] = radius_near(named.id(), off_zone_x, off_zone_y);
  EXPECT_EQ(again_r, named_r);
  EXPECT_EQ(again_w, named_w);
}

}  // namespace
}  // namespace covplan::testing
