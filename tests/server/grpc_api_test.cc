// End-to-end tests of the unary API and the map build stream: a real server in-process on port 0
// and real gRPC clients.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <future>
#include <thread>
#include <vector>

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "covplan/api/convert.h"
#include "covplan/conformal/annulus_map.h"
#include "covplan/coverage/planner.h"
#include "covplan/geometry/geojson.h"
#include "covplan/server/map_cache.h"
#include "server/test_server.h"

namespace covplan::testing {
namespace {

std::string Rectangle(double w, double h, double hx0, double hy0, double hx1, double hy1) {
  char text[512];
  std::snprintf(text, sizeof text,
                R"({"type":"Polygon","coordinates":[[[0,0],[%g,0],[%g,%g],[0,%g],[0,0]],)"
                R"([[%g,%g],[%g,%g],[%g,%g],[%g,%g],[%g,%g]]]})",
                w, w, h, h, hx0, hy0, hx1, hy0, hx1, hy1, hx0, hy1, hx0, hy0);
  return text;
}

class GrpcApiTest : public ServerTest {};

TEST_F(GrpcApiTest, SameRegionTwiceIsOneRegionWhateverItsStartVertex) {
  StartServer("same_region");
  v1::CreateRegionRequest a;
  a.set_geojson(Rectangle(40, 20, 15, 8, 25, 12));
  v1::Region first, second, third;
  ASSERT_TRUE(client_->regions->CreateRegion(Deadline().get(), a, &first).ok());
  EXPECT_TRUE(first.created());
  EXPECT_EQ(first.id().rfind("rgn_", 0), 0u);
  EXPECT_EQ(first.id().size(), 20u);
  ASSERT_TRUE(client_->regions->CreateRegion(Deadline().get(), a, &second).ok());
  EXPECT_EQ(second.id(), first.id());
  EXPECT_FALSE(second.created());
  // The same rectangle as rings, listed from another corner and clockwise.
  v1::CreateRegionRequest b;
  for (auto [x, y] : {std::pair{40.0, 20.0}, {40.0, 0.0}, {0.0, 0.0}, {0.0, 20.0}}) {
    v1::Point* p = b.mutable_rings()->mutable_outer()->add_points();
    p->set_x(x), p->set_y(y);
  }
  for (auto [x, y] : {std::pair{25.0, 12.0}, {15.0, 12.0}, {15.0, 8.0}, {25.0, 8.0}}) {
    v1::Point* p = b.mutable_rings()->mutable_hole()->add_points();
    p->set_x(x), p->set_y(y);
  }
  ASSERT_TRUE(client_->regions->CreateRegion(Deadline().get(), b, &third).ok());
  EXPECT_EQ(third.id(), first.id());
  EXPECT_NEAR(third.area(), 40 * 20 - 10 * 4, 1e-9);
  // A different obstacle is a different region.
  v1::CreateRegionRequest c;
  c.set_geojson(Rectangle(40, 20, 15, 8, 26, 12));
  v1::Region other;
  ASSERT_TRUE(client_->regions->CreateRegion(Deadline().get(), c, &other).ok());
  EXPECT_NE(other.id(), first.id());
}

TEST_F(GrpcApiTest, RegionsGetListPageAndDelete) {
  StartServer("regions_crud");
  std::vector<std::string> ids;
  for (int k = 0; k < 3; ++k) {
    v1::CreateRegionRequest r;
    r.set_geojson(Rectangle(40 + k, 20, 15, 8, 25, 12));
    v1::Region region;
    ASSERT_TRUE(client_->regions->CreateRegion(Deadline().get(), r, &region).ok());
    ids.push_back(region.id());
  }
  std::sort(ids.begin(), ids.end());
  v1::ListRequest list;
  list.set_page_size(2);
  v1::ListRegionsResponse page1, page2;
  ASSERT_TRUE(client_->regions->ListRegions(Deadline().get(), list, &page1).ok());
  ASSERT_EQ(page1.regions_size(), 2);
  EXPECT_EQ(page1.regions(0).id(), ids[0]);
  ASSERT_FALSE(page1.next_page_token().empty());
  list.set_page_token(page1.next_page_token());
  ASSERT_TRUE(client_->regions->ListRegions(Deadline().get(), list, &page2).ok());
  ASSERT_EQ(page2.regions_size(), 1);
  EXPECT_EQ(page2.regions(0).id(), ids[2]);
  EXPECT_TRUE(page2.next_page_token().empty());
  // A token this list never gave is an error, not page 1 again.
  for (const char* bad : {"garbage", "dns_0123456789abcdef", "rgn_0123"}) {
    list.set_page_token(bad);
    grpc::Status refused = client_->regions->ListRegions(Deadline().get(), list, &page2);
    EXPECT_EQ(refused.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << bad;
    EXPECT_NE(refused.error_message().find("page_token"), std::string::npos) << refused.error_message();
  }

  v1::GetRegionRequest get;
  get.set_id(ids[1]);
  v1::Region got;
  ASSERT_TRUE(client_->regions->GetRegion(Deadline().get(), get, &got).ok());
  EXPECT_TRUE(ParseGeoJsonRegion(got.geojson()).ok());
  v1::DeleteRequest del;
  del.set_id(ids[1]);
  google::protobuf::Empty empty;
  ASSERT_TRUE(client_->regions->DeleteRegion(Deadline().get(), del, &empty).ok());
  grpc::Status gone = client_->regions->GetRegion(Deadline().get(), get, &got);
  EXPECT_EQ(gone.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(gone.error_message().find(ids[1]), std::string::npos) << gone.error_message();
  EXPECT_EQ(client_->regions->DeleteRegion(Deadline().get(), del, &empty).error_code(), grpc::StatusCode::NOT_FOUND);
}

// The mesh the web view draws: the map's own mesh, its annulus image and |mu| per triangle,
// checked against figures recomputed here from the returned arrays alone.
TEST_F(GrpcApiTest, MapMeshIsTheMapsMeshWithItsDistortion) {
  StartServer("map_mesh");
  const std::string id = UploadYard();
  v1::GetMapRequest request;
  request.set_region_id(id);
  v1::MapSummary summary;
  ASSERT_TRUE(client_->regions->GetMap(Deadline().get(), request, &summary).ok());
  v1::MapMesh mesh;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  ASSERT_TRUE(client_->regions->GetMapMesh(&ctx, request, &mesh).ok());
  EXPECT_EQ(server_->metrics().map_builds.load(), 1) << "the mesh comes from the map already built";
  const int nv = mesh.world_size() / 2, nf = mesh.triangles_size() / 3;
  EXPECT_EQ(nv, summary.vertices());
  EXPECT_EQ(nf, summary.triangles());
  ASSERT_EQ(mesh.annulus_size(), mesh.world_size());
  ASSERT_EQ(mesh.mu_size(), nf);
  EXPECT_EQ(mesh.main_faces(), nf) << "the yard has no narrow part";
  EXPECT_EQ(mesh.inner_radius(), summary.inner_radius());
  EXPECT_EQ(mesh.modulus(), summary.modulus());
  for (int v = 0; v < nv; ++v) {
    const double r = std::hypot(mesh.annulus(2 * v), mesh.annulus(2 * v + 1));
    ASSERT_GE(r, mesh.inner_radius() - 1e-9) << v;
    ASSERT_LE(r, 1 + 1e-9) << v;
  }
  double area = 0, mean = 0, max = 0;
  for (int f = 0; f < nf; ++f) {
    int t[3];
    for (int k = 0; k < 3; ++k) {
      t[k] = mesh.triangles(3 * f + k);
      ASSERT_GE(t[k], 0);
      ASSERT_LT(t[k], nv);
    }
    const auto at = [&](const auto& xy, int k) { return std::pair{xy.Get(2 * t[k]), xy.Get(2 * t[k] + 1)}; };
    const auto [x0, y0] = at(mesh.world(), 0);
    const auto [x1, y1] = at(mesh.world(), 1);
    const auto [x2, y2] = at(mesh.world(), 2);
    const auto [u0, v0] = at(mesh.annulus(), 0);
    const auto [u1, v1] = at(mesh.annulus(), 1);
    const auto [u2, v2] = at(mesh.annulus(), 2);
    const double det = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0);
    ASSERT_GT(det, 0) << "triangle " << f << " counter-clockwise";
    area += det / 2;
    // The affine map's Jacobian [a b; c d] from world to annulus, then mu = f_zbar / f_z.
    const double a = ((u1 - u0) * (y2 - y0) - (u2 - u0) * (y1 - y0)) / det;
    const double b = ((u2 - u0) * (x1 - x0) - (u1 - u0) * (x2 - x0)) / det;
    const double c = ((v1 - v0) * (y2 - y0) - (v2 - v0) * (y1 - y0)) / det;
    const double d = ((v2 - v0) * (x1 - x0) - (v1 - v0) * (x2 - x0)) / det;
    const double mu = std::hypot(a - d, c + b) / std::hypot(a + d, c - b);
    ASSERT_NEAR(mesh.mu(f), mu, 1e-9 * std::max(1.0, mu)) << "triangle " << f;
    mean += mu / nf;
    max = std::max(max, mu);
  }
  EXPECT_NEAR(area, 7500, 1e-6 * 7500) << "the yard's area";
  EXPECT_NEAR(mean, summary.beltrami_mean(), 1e-9);
  EXPECT_NEAR(max, summary.beltrami_max(), 1e-9);

  v1::GetMapRequest missing;
  missing.set_region_id("rgn_0000000000000000");
  grpc::ClientContext ctx2;
  EXPECT_EQ(client_->regions->GetMapMesh(&ctx2, missing, &mesh).error_code(), grpc::StatusCode::NOT_FOUND);
}

TEST_F(GrpcApiTest, MapSummaryIsCachedAndPointsRoundTrip) {
  StartServer("map_summary");
  const std::string id = UploadYard();
  v1::GetMapRequest request;
  request.set_region_id(id);
  v1::MapSummary first, second;
  ASSERT_TRUE(client_->regions->GetMap(Deadline().get(), request, &first).ok());
  EXPECT_FALSE(first.cache_hit());
  EXPECT_GT(first.vertices(), 2000);
  EXPECT_EQ(first.target_vertices(), 3000);
  EXPECT_GT(first.modulus(), 0);
  EXPECT_LE(first.modulus_lower(), first.modulus());
  EXPECT_GE(first.modulus_upper(), first.modulus());
  EXPECT_NEAR(first.inner_radius(), std::exp(-2 * M_PI * first.modulus()), 1e-12);
  EXPECT_EQ(first.flipped_triangles(), 0);
  EXPECT_FALSE(first.stages().empty());
  ASSERT_TRUE(client_->regions->GetMap(Deadline().get(), request, &second).ok());
  EXPECT_TRUE(second.cache_hit());
  EXPECT_EQ(second.modulus(), first.modulus());
  EXPECT_EQ(server_->metrics().map_builds.load(), 1);

  v1::MapPointsRequest to_annulus;
  to_annulus.set_region_id(id);
  to_annulus.set_direction(v1::MapPointsRequest::TO_ANNULUS);
  for (auto [x, y] : {std::pair{10.0, 10.0}, {100.0, 60.0}, {20.0, 55.0}}) {
    v1::Point* p = to_annulus.add_points();
    p->set_x(x), p->set_y(y);
  }
  v1::MapPointsResponse annulus, world;
  ASSERT_TRUE(client_->regions->MapPoints(Deadline().get(), to_annulus, &annulus).ok());
  ASSERT_EQ(annulus.points_size(), 3);
  v1::MapPointsRequest to_world;
  to_world.set_region_id(id);
  to_world.set_direction(v1::MapPointsRequest::TO_WORLD);
  *to_world.mutable_points() = annulus.points();
  ASSERT_TRUE(client_->regions->MapPoints(Deadline().get(), to_world, &world).ok());
  for (int i = 0; i < 3; ++i) {
    const double r = std::hypot(annulus.points(i).x(), annulus.points(i).y());
    EXPECT_GE(r, annulus.inner_radius() - 1e-12);
    EXPECT_LE(r, 1 + 1e-12);
    EXPECT_NEAR(world.points(i).x(), to_annulus.points(i).x(), 1e-6);
    EXPECT_NEAR(world.points(i).y(), to_annulus.points(i).y(), 1e-6);
  }
  // A point in the obstacle is refused by name.
  to_annulus.mutable_points(1)->set_x(50), to_annulus.mutable_points(1)->set_y(44);
  grpc::Status inside = client_->regions->MapPoints(Deadline().get(), to_annulus, &annulus);
  EXPECT_EQ(inside.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(inside.error_message().find("points[1]"), std::string::npos) << inside.error_message();
}

TEST_F(GrpcApiTest, ConcurrentRequestsBuildOneMap) {
  StartServer("single_flight");
  const std::string id = UploadYard();
  std::vector<std::future<v1::MapSummary>> calls;
  for (int k = 0; k < 8; ++k) {
    calls.push_back(std::async(std::launch::async, [&] {
      v1::GetMapRequest request;
      request.set_region_id(id);
      request.set_target_vertices(6000);
      v1::MapSummary summary;
      grpc::Status s = client_->regions->GetMap(Deadline().get(), request, &summary);
      EXPECT_TRUE(s.ok()) << s.error_message();
      return summary;
    }));
  }
  double modulus = -1;
  for (auto& c : calls) {
    const v1::MapSummary s = c.get();
    if (modulus < 0) modulus = s.modulus();
    EXPECT_EQ(s.modulus(), modulus);
  }
  EXPECT_EQ(server_->metrics().map_builds.load(), 1);
}

TEST_F(GrpcApiTest, UploadCanBuildTheMapEagerly) {
  StartServer("eager");
  v1::CreateRegionRequest request;
  request.set_geojson(ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson"));
  request.set_build_map(true);
  v1::Region region;
  ASSERT_TRUE(client_->regions->CreateRegion(Deadline().get(), request, &region).ok());
  // The build is counted before the map is stored and cached: wait for the cache to hold it, or
  // the GetMap below could join the build still in flight and rightly report a miss.
  for (int k = 0; k < 400 && server_->cache().stats().entries == 0; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  EXPECT_EQ(server_->metrics().map_builds.load(), 1);
  v1::GetMapRequest get;
  get.set_region_id(region.id());
  v1::MapSummary summary;
  ASSERT_TRUE(client_->regions->GetMap(Deadline().get(), get, &summary).ok());
  EXPECT_TRUE(summary.cache_hit());
}

TEST_F(GrpcApiTest, BuildProgressStreamsStagesThenTheSummary) {
  StartServer("build_progress");
  const std::string id = UploadYard();
  v1::GetMapRequest request;
  request.set_region_id(id);
  auto ctx = Deadline();
  std::unique_ptr<grpc::ClientReader<v1::MapBuildProgress>> reader =
      client_->regions->WatchMapBuild(ctx.get(), request);
  std::vector<v1::MapBuildProgress> messages;
  v1::MapBuildProgress m;
  while (reader->Read(&m)) messages.push_back(m);
  grpc::Status s = reader->Finish();
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_GE(messages.size(), 2u);
  double last = -1;
  for (const auto& p : messages) {
    EXPECT_GE(p.fraction(), last);
    last = p.fraction();
  }
  EXPECT_EQ(messages.back().stage(), "done");
  EXPECT_TRUE(messages.back().has_summary());
  EXPECT_GT(messages.back().summary().vertices(), 0);
}

TEST_F(GrpcApiTest, StreamedPlanReportsTheBuildAndTheSearchThenThePlan) {
  StartServer("stream_plan");
  v1::CreatePlanRequest request;
  request.set_region_id(UploadYard());
  request.set_agents(3);
  request.mutable_parameters()->set_k_star(3);
  request.mutable_parameters()->set_t_eps(3);
  auto ctx = Deadline(120);
  auto reader = client_->plans->StreamPlan(ctx.get(), request);
  std::vector<std::string> stages;
  v1::PlanProgress p;
  v1::Plan plan;
  while (reader->Read(&p)) {
    stages.push_back(p.stage());
    if (p.has_plan()) plan = p.plan();
  }
  grpc::Status s = reader->Finish();
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_GE(std::count(stages.begin(), stages.end(), "search"), 3);  // one per sample at least
  EXPECT_GT(stages.size(), 4u);                                      // the map build's stages first
  EXPECT_EQ(stages.back(), "done");
  EXPECT_EQ(plan.workloads_size(), 3);
  EXPECT_GT(plan.search_size(), 3);  // 3 samples, then the refinement
  EXPECT_EQ(plan.search_mode(), "computed");
  EXPECT_TRUE(plan.balanced());
  EXPECT_EQ(plan.search(plan.k_best() - 1).cost_world(), plan.cost_world());
}

TEST_F(GrpcApiTest, DeadlineCancelsAMapBuild) {
  StartServer("deadline");
  const std::string id = UploadYard();
  v1::GetMapRequest request;
  request.set_region_id(id);
  request.set_target_vertices(400000);  // seconds of work
  v1::MapSummary summary;
  grpc::Status s;
  // A call whose deadline passes while it waits for a worker never starts its build (seen under
  // TSan with clang-tidy beside it), and the client may then see its own timer's status rather
  // than the server's: ask again, with a longer deadline, until the cache records a build begun.
  for (double deadline = 0.3; deadline < 20; deadline *= 2) {
    s = client_->regions->GetMap(Deadline(deadline).get(), request, &summary);
    if (server_->cache().stats().misses > 0) break;
    ASSERT_EQ(s.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << s.error_message();
  }
  ASSERT_GT(server_->cache().stats().misses, 0) << "no call started a map build";
  EXPECT_EQ(s.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  // The build stops at its next stage instead of running to the end and being stored. Its load
  // ends either way (a cancelled one within seconds, a finished one within minutes), so the test
  // waits for that event itself, long enough for a build nobody cancelled to finish and be cached.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(280);
  while (server_->cache().stats().loads == 0 && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // polling the event, not a delay
  }
  ASSERT_EQ(server_->cache().stats().loads, 1) << "the map build neither finished nor stopped";
  EXPECT_EQ(server_->metrics().map_builds.load(), 0);
  EXPECT_EQ(server_->cache().stats().entries, 0);
}

TEST_F(GrpcApiTest, UploadsStreamedInPartsAreTheSameRecords) {
  ServerConfig config = TestConfig(FreshDataDir("uploads"));
  config.max_message_mb = 1;
  StartServer(config);
  const std::string yard = ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson");
  v1::Region streamed;
  {
    auto ctx = Deadline();
    auto writer = client_->regions->UploadRegion(ctx.get(), &streamed);
    const size_t third = yard.size() / 3 + 1;
    for (size_t at = 0; at < yard.size(); at += third) {
      v1::UploadChunk chunk;
      chunk.set_data(yard.substr(at, third));
      ASSERT_TRUE(writer->Write(chunk));
    }
    writer->WritesDone();
    grpc::Status s = writer->Finish();
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  EXPECT_EQ(streamed.id(), UploadYard());

  auto upload_density = [&](const std::string& body, v1::Density* out) {
    auto ctx = Deadline();
    auto writer = client_->densities->UploadDensity(ctx.get(), out);
    for (size_t at = 0; at < body.size(); at += 300000) {
      v1::UploadChunk chunk;
      chunk.set_data(body.substr(at, 300000));
      if (!writer->Write(chunk)) break;
    }
    writer->WritesDone();
    return writer->Finish();
  };
  v1::Density density;
  grpc::Status ok =
      upload_density(ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/case_study_density.json"), &density);
  ASSERT_TRUE(ok.ok()) << ok.error_message();
  EXPECT_EQ(density.density().gaussian_mixture().components_size(), 3);
  grpc::Status bad = upload_density(R"({"type": "gaussian_mixture", "components": []})", &density);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(bad.error_message().find("density.components"), std::string::npos) << bad.error_message();
  grpc::Status big = upload_density(std::string(1200000, ' '), &density);  // parts of 300 kB, 1 MiB allowed
  EXPECT_EQ(big.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << big.error_message();
}

TEST_F(GrpcApiTest, DensitiesCreateGetListDelete) {
  StartServer("densities");
  v1::CreateDensityRequest request;
  v1::GaussianMixture* m = request.mutable_density()->mutable_gaussian_mixture();
  m->set_floor(0.2);
  v1::GaussianComponent* c = m->add_components();
  c->set_weight(100);
  c->mutable_mean()->set_x(20), c->mutable_mean()->set_y(30);
  for (double v : {50.0, 0.0, 0.0, 40.0}) c->add_covariance(v);
  v1::Density created, again, got;
  ASSERT_TRUE(client_->densities->CreateDensity(Deadline().get(), request, &created).ok());
  EXPECT_EQ(created.id().rfind("dns_", 0), 0u);
  EXPECT_TRUE(created.created());
  ASSERT_TRUE(client_->densities->CreateDensity(Deadline().get(), request, &again).ok());
  EXPECT_EQ(again.id(), created.id());
  EXPECT_FALSE(again.created());
  v1::GetDensityRequest get;
  get.set_id(created.id());
  ASSERT_TRUE(client_->densities->GetDensity(Deadline().get(), get, &got).ok());
  EXPECT_EQ(got.density().gaussian_mixture().components(0).covariance(3), 40.0);
  v1::ListDensitiesResponse list;
  ASSERT_TRUE(client_->densities->ListDensities(Deadline().get(), v1::ListRequest(), &list).ok());
  EXPECT_EQ(list.densities_size(), 1);
  v1::DeleteRequest del;
  del.set_id(created.id());
  google::protobuf::Empty empty;
  ASSERT_TRUE(client_->densities->DeleteDensity(Deadline().get(), del, &empty).ok());
  EXPECT_EQ(client_->densities->GetDensity(Deadline().get(), get, &got).error_code(), grpc::StatusCode::NOT_FOUND);
}

TEST_F(GrpcApiTest, PlanIsTheSameAsALocalPlan) {
  StartServer("plan");
  const std::string text = ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/case_study.geojson");
  v1::CreateRegionRequest upload;
  upload.set_geojson(text);
  v1::Region region;
  ASSERT_TRUE(client_->regions->CreateRegion(Deadline().get(), upload, &region).ok());
  v1::CreatePlanRequest request;
  request.set_region_id(region.id());
  request.set_agents(4);
  request.mutable_parameters()->set_k_star(4);
  request.mutable_parameters()->set_t_eps(5);
  v1::Plan plan;
  grpc::Status s = client_->plans->CreatePlan(Deadline(120).get(), request, &plan);
  ASSERT_TRUE(s.ok()) << s.error_message();

  // The same plan computed here from the canonical region, the same mesh size and options.
  absl::StatusOr<Region> parsed = ParseGeoJsonRegion(text);
  ASSERT_TRUE(parsed.ok());
  const Region canonical = CanonicalRegion(*parsed);
  MapOptions map_options;
  map_options.mesh.target_vertices = 3000;
  absl::StatusOr<AnnulusMap> map = AnnulusMap::Build(canonical, map_options);
  ASSERT_TRUE(map.ok());
  absl::StatusOr<Density> uniform = Density::Create(UniformDensity{});
  absl::StatusOr<CoverageModel> model =
      CoverageModel::Create(std::make_shared<const AnnulusMap>(std::move(*map)), canonical, *uniform);
  ASSERT_TRUE(model.ok());
  PlanOptions options;
  options.agents = 4;
  options.k_star = 4;
  options.t_eps = 5;
  absl::StatusOr<CoveragePlan> local = PlanCoverage(*model, options);
  ASSERT_TRUE(local.ok());
  EXPECT_EQ(plan.strategy(), "sectorial");
  ASSERT_EQ(plan.workloads_size(), 4);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(plan.workloads(i), local->workloads[i], 1e-9);
  EXPECT_NEAR(plan.cost_world(), local->cost_world, 1e-9);
  EXPECT_NEAR(plan.imbalance(), local->imbalance, 1e-12);
  EXPECT_EQ(plan.steps(), local->steps);
  EXPECT_EQ(plan.k_best(), *local->k_best);
  ASSERT_EQ(plan.bars_size(), 4);
  EXPECT_NEAR(plan.bars(2).angle(), local->bars[2].angle, 1e-12);
  EXPECT_EQ(plan.paths_size(), 4);
}

// Every error class of the unary API: the code and a message naming the field.
TEST_F(GrpcApiTest, BadInputIsRefusedByName) {
  StartServer("errors");
  const std::string yard = UploadYard();
  struct Case {
    const char* what;
    std::function<grpc::Status()> call;
    grpc::StatusCode code;
    const char* names;
  };
  v1::Region region;
  v1::MapSummary summary;
  v1::Density density;
  v1::Plan plan;
  v1::Session session;
  std::vector<Case> cases = {
      {"no geometry", [&] { return client_->regions->CreateRegion(Deadline().get(), {}, &region); },
       grpc::StatusCode::INVALID_ARGUMENT, "geojson: missing"},
      {"bad geojson",
       [&] {
         v1::CreateRegionRequest r;
         r.set_geojson(R"({"type":"Polygon","coordinates":[[[0,0],[2,0],[0,1],[1,1],[0,0]]]})");
         return client_->regions->CreateRegion(Deadline().get(), r, &region);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "geojson"},
      {"unknown region",
       [&] {
         v1::GetRegionRequest r;
         r.set_id("rgn_0000000000000000");
         return client_->regions->GetRegion(Deadline().get(), r, &region);
       },
       grpc::StatusCode::NOT_FOUND, "rgn_0000000000000000"},
      {"mesh size",
       [&] {
         v1::GetMapRequest r;
         r.set_region_id(yard);
         r.set_target_vertices(5);
         return client_->regions->GetMap(Deadline().get(), r, &summary);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "target_vertices"},
      {"negative weight",
       [&] {
         v1::CreateDensityRequest r;
         v1::GaussianComponent* c = r.mutable_density()->mutable_gaussian_mixture()->add_components();
         c->set_weight(-1);
         c->mutable_mean();
         for (double v : {1.0, 0.0, 0.0, 1.0}) c->add_covariance(v);
         return client_->densities->CreateDensity(Deadline().get(), r, &density);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "density.components[0].weight"},
      {"covariance shape",
       [&] {
         v1::CreateDensityRequest r;
         v1::GaussianComponent* c = r.mutable_density()->mutable_gaussian_mixture()->add_components();
         c->mutable_mean();
         c->add_covariance(1);
         return client_->densities->CreateDensity(Deadline().get(), r, &density);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "density.components[0].covariance"},
      {"k_star",
       [&] {
         v1::CreatePlanRequest r;
         r.set_region_id(yard);
         r.mutable_parameters()->set_k_star(0);
         return client_->plans->CreatePlan(Deadline().get(), r, &plan);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "k_star"},
      {"strategy",
       [&] {
         v1::CreatePlanRequest r;
         r.set_region_id(yard);
         r.set_strategy("spiral");
         return client_->plans->CreatePlan(Deadline().get(), r, &plan);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "strategy"},
      {"unknown density",
       [&] {
         v1::CreatePlanRequest r;
         r.set_region_id(yard);
         r.set_density_id("dns_0000000000000000");
         return client_->plans->CreatePlan(Deadline().get(), r, &plan);
       },
       grpc::StatusCode::NOT_FOUND, "dns_0000000000000000"},
      {"start in the obstacle",
       [&] {
         v1::CreatePlanRequest r;
         r.set_region_id(yard);
         v1::Point* p = r.add_start();
         p->set_x(50), p->set_y(44);
         return client_->plans->CreatePlan(Deadline().get(), r, &plan);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "start[0]"},
      {"session without agents",
       [&] {
         v1::CreateSessionRequest r;
         r.set_region_id(yard);
         return client_->sessions->CreateSession(Deadline().get(), r, &session);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "agents"},
      {"repeated agent",
       [&] {
         v1::CreateSessionRequest r;
         r.set_region_id(yard);
         r.add_agents()->set_id("a");
         r.add_agents()->set_id("a");
         return client_->sessions->CreateSession(Deadline().get(), r, &session);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "agents[1].id"},
      {"session rate",
       [&] {
         v1::CreateSessionRequest r;
         r.set_region_id(yard);
         r.add_agents()->set_id("a");
         r.set_rate_hz(1000);
         return client_->sessions->CreateSession(Deadline().get(), r, &session);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "rate_hz"},
      {"session strategy",
       [&] {
         v1::CreateSessionRequest r;
         r.set_region_id(yard);
         r.add_agents()->set_id("a");
         r.set_strategy("voronoi");
         return client_->sessions->CreateSession(Deadline().get(), r, &session);
       },
       grpc::StatusCode::INVALID_ARGUMENT, "strategy"},
      {"unknown session",
       [&] {
         v1::GetSessionRequest r;
         r.set_id("ses_0");
         return client_->sessions->GetSession(Deadline().get(), r, &session);
       },
       grpc::StatusCode::NOT_FOUND, "ses_0"},
  };
  for (const Case& c : cases) {
    const grpc::Status s = c.call();
    EXPECT_EQ(s.error_code(), c.code) << c.what << ": " << s.error_message();
    EXPECT_NE(s.error_message().find(c.names), std::string::npos) << c.what << ": " << s.error_message();
  }
  // Nothing stored was lost on the way.
  v1::GetRegionRequest get;
  get.set_id(yard);
  EXPECT_TRUE(client_->regions->GetRegion(Deadline().get(), get, &region).ok());
}

TEST_F(GrpcApiTest, OversizedRequestIsRefused) {
  ServerConfig config = TestConfig(FreshDataDir("oversized"));
  config.max_message_mb = 1;
  StartServer(config);
  v1::CreateRegionRequest r;
  r.set_geojson(std::string(2 << 20, ' '));
  v1::Region region;
  EXPECT_EQ(client_->regions->CreateRegion(Deadline().get(), r, &region).error_code(),
            grpc::StatusCode::RESOURCE_EXHAUSTED);
}

// Heavy calls (map builds, plans, uploads) beyond the workers' queue are refused at once, and a
// read is served meanwhile: it runs on the light pool, not behind the build (issue 27: gRPC's
// GetRegion hit its deadline while four REST plans held the four workers).
TEST_F(GrpcApiTest, RequestsBeyondTheInFlightLimitAreRefused) {
  ServerConfig config = TestConfig(FreshDataDir("inflight"));
  config.workers = 1;
  config.max_inflight = 1;
  StartServer(config);
  const std::string id = UploadYard();
  // A long build holds the only slot ... once the upload's slot is given back: the upload's answer
  // can reach the client before its worker has let go of the slot (seen under TSan), so a refused
  // build is asked again.
  std::atomic<bool> slow_done{false};
  std::thread slow([&] {
    struct Done {
      std::atomic<bool>& done;
      ~Done() { done = true; }
    } done{slow_done};
    v1::GetMapRequest big;
    big.set_region_id(id);
    big.set_target_vertices(400000);
    for (int k = 0; k < 300; ++k) {
      v1::MapSummary summary;
      if (client_->regions->GetMap(Deadline(4).get(), big, &summary).error_code() !=
          grpc::StatusCode::RESOURCE_EXHAUSTED) {
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
  // The build holds the slot once it has asked the cache (a loaded machine may take a while).
  for (int k = 0; k < 300 && server_->cache().stats().misses == 0; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_GT(server_->cache().stats().misses, 0);
  // ... so the next heavy request is refused at once instead of queueing,
  v1::GetMapRequest other;
  other.set_region_id(id);
  other.set_target_vertices(5000);
  v1::MapSummary summary;
  grpc::Status s = client_->regions->GetMap(Deadline().get(), other, &summary);
  // while a read is served during the build.
  v1::GetRegionRequest get;
  get.set_id(id);
  v1::Region region;
  grpc::Status read = client_->regions->GetRegion(Deadline().get(), get, &region);
  const bool build_running = !slow_done.load();
  slow.join();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << s.error_message();
  EXPECT_GE(server_->metrics().rejected.load(), 1);
  EXPECT_TRUE(read.ok()) << read.error_message();
  EXPECT_TRUE(build_running) << "the read waited for the build";
}

TEST_F(GrpcApiTest, ReflectionListsTheServices) {
  StartServer("reflection");
  // v1alpha (gRPC's plugin) and v1 (ours) speak the same messages.
  for (const char* version : {"v1alpha", "v1"}) {
    grpc::GenericStub generic(client_->channel);
    grpc::CompletionQueue cq;
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    auto call = generic.PrepareCall(
        &ctx, std::string("/grpc.reflection.") + version + ".ServerReflection/ServerReflectionInfo", &cq);
    void* tag;
    bool ok = false;
    auto step = [&](intptr_t expect) {
      ASSERT_TRUE(cq.Next(&tag, &ok));
      EXPECT_EQ(reinterpret_cast<intptr_t>(tag), expect);
    };
    auto exchange = [&](const std::string& request_bytes, intptr_t first) -> std::string {
      grpc::Slice slice(request_bytes);
      grpc::ByteBuffer request(&slice, 1), response;
      call->Write(request, reinterpret_cast<void*>(first));
      step(first);
      call->Read(&response, reinterpret_cast<void*>(first + 1));
      step(first + 1);
      EXPECT_TRUE(ok);
      std::vector<grpc::Slice> slices;
      EXPECT_TRUE(response.Dump(&slices).ok());
      std::string bytes;
      for (const auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
      return bytes;
    };
    call->StartCall(reinterpret_cast<void*>(1));
    step(1);
    const std::string listed = exchange(std::string("\x3a\x00", 2), 2);  // {list_services: ""}
    for (const char* service : {"covplan.v1.Regions", "covplan.v1.Densities", "covplan.v1.Plans", "covplan.v1.Sessions",
                                "grpc.health.v1.Health"}) {
      EXPECT_NE(listed.find(service), std::string::npos) << version << " " << service;
    }
    // {file_containing_symbol: "covplan.v1.Sessions"}: the file, as a FileDescriptorProto.
    const std::string symbol = "covplan.v1.Sessions";
    const std::string described = exchange(std::string("\x22") + static_cast<char>(symbol.size()) + symbol, 4);
    EXPECT_NE(described.find("covplan/v1/covplan.proto"), std::string::npos) << version;
    EXPECT_NE(described.find("WatchSession"), std::string::npos) << version;
    call->WritesDone(reinterpret_cast<void*>(6));
    step(6);
    grpc::Status status;
    call->Finish(&status, reinterpret_cast<void*>(7));
    step(7);
    EXPECT_TRUE(status.ok()) << version << " " << status.error_message();
  }
}

TEST_F(GrpcApiTest, RestartKeepsRegionsAndMapsWithoutRebuilding) {
  const std::string dir = FreshDataDir("restart");
  StartServer(TestConfig(dir));
  const std::string id = UploadYard();
  v1::GetMapRequest request;
  request.set_region_id(id);
  v1::MapSummary before, after;
  ASSERT_TRUE(client_->regions->GetMap(Deadline().get(), request, &before).ok());
  EXPECT_EQ(server_->metrics().map_builds.load(), 1);
  client_.reset();
  server_->Drain();
  server_.reset();

  StartServer(TestConfig(dir));
  v1::GetRegionRequest get;
  get.set_id(id);
  v1::Region region;
  ASSERT_TRUE(client_->regions->GetRegion(Deadline().get(), get, &region).ok());
  ASSERT_TRUE(client_->regions->GetMap(Deadline().get(), request, &after).ok());
  EXPECT_EQ(server_->metrics().map_builds.load(), 0);
  EXPECT_EQ(server_->metrics().map_loads.load(), 1);
  EXPECT_EQ(after.modulus(), before.modulus());
  EXPECT_EQ(after.vertices(), before.vertices());
}

TEST_F(GrpcApiTest, HealthIsServingUntilDrain) {
  StartServer("health");
  EXPECT_EQ(HealthOf(client_->channel), "SERVING");
  for (const char* service :
       {"covplan.v1.Regions", "covplan.v1.Densities", "covplan.v1.Plans", "covplan.v1.Sessions"}) {
    EXPECT_EQ(HealthOf(client_->channel, service), "SERVING") << service;
  }
  EXPECT_EQ(HealthOf(client_->channel, "covplan.v1.Nothing"), "error 5");  // NOT_FOUND
}

}  // namespace
}  // namespace covplan::testing
