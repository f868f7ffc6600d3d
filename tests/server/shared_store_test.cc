// Several servers on one PostgreSQL store (the scale-out deployment, three replicas on loopback):
// a record written through one is served by the others, and a map asked of all three at once is
// built once, by one of them, and loaded by the other two.
#include <array>
#include <thread>

#include <httplib.h>

#include "test_server.h"
#include "testing/postgres_server.h"

namespace covplan::testing {
namespace {

class SharedStoreTest : public ::testing::Test {
 protected:
  void StartReplicas(const std::string& name) {
    const std::string db = "shared_" + name;
    ASSERT_TRUE(SharedPostgres().DropDatabase(db).ok());
    absl::StatusOr<std::string> url = SharedPostgres().Database(db);
    ASSERT_TRUE(url.ok()) << url.status();
    for (size_t i = 0; i < replicas_.size(); ++i) {
      ServerConfig c = TestConfig(FreshDataDir(name + "_" + std::to_string(i)));
      c.store = *url;
      c.default_vertices = 20000;  // a build of about a second: the three requests overlap
      absl::StatusOr<std::unique_ptr<CovplanServer>> server = CovplanServer::Start(c);
      ASSERT_TRUE(server.ok()) << server.status();
      replicas_[i] = std::move(*server);
      ASSERT_TRUE(replicas_[i]->WaitUntilReady(60));
      clients_[i] = std::make_unique<Client>(replicas_[i]->grpc_address());
    }
  }
  std::array<std::unique_ptr<CovplanServer>, 3> replicas_;
  std::array<std::unique_ptr<Client>, 3> clients_;
};

TEST_F(SharedStoreTest, ThreeReplicasServeOneAnothersRecordsAndBuildAMapOnce) {
  StartReplicas("three");
  v1::CreateRegionRequest create;
  create.set_geojson(ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson"));
  v1::Region region;
  ASSERT_TRUE(clients_[0]->regions->CreateRegion(Deadline().get(), create, &region).ok());
  std::array<v1::Region, 3> seen;
  for (int i = 0; i < 3; ++i) {
    v1::GetRegionRequest get;
    get.set_id(region.id());
    grpc::Status s = clients_[i]->regions->GetRegion(Deadline().get(), get, &seen[i]);
    ASSERT_TRUE(s.ok()) << "replica " << i << ": " << s.error_message();
    EXPECT_EQ(seen[i].DebugString(), seen[0].DebugString()) << "replica " << i;
  }
  EXPECT_EQ(seen[1].geojson(), region.geojson());

  std::array<v1::MapSummary, 3> maps;
  std::array<grpc::Status, 3> statuses;
  std::vector<std::thread> askers;
  for (int i = 0; i < 3; ++i) {
    askers.emplace_back([&, i] {
      v1::GetMapRequest request;
      request.set_region_id(region.id());
      statuses[i] = clients_[i]->regions->GetMap(Deadline(120).get(), request, &maps[i]);
    });
  }
  for (std::thread& t : askers) t.join();
  int64_t builds = 0, loads = 0;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(statuses[i].ok()) << "replica " << i << ": " << statuses[i].error_message();
    EXPECT_EQ(maps[i].modulus(), maps[0].modulus()) << "replica " << i;  // the same map, bit for bit
    EXPECT_EQ(maps[i].vertices(), maps[0].vertices()) << "replica " << i;
    builds += replicas_[i]->metrics().map_builds.load();
    loads += replicas_[i]->metrics().map_loads.load();
  }
  EXPECT_GT(maps[0].vertices(), 10000);
  EXPECT_EQ(builds, 1);
  EXPECT_EQ(loads, 2);

  // A delete through one replica is seen by the others.
  v1::DeleteRequest del;
  del.set_id(region.id());
  google::protobuf::Empty empty;
  ASSERT_TRUE(clients_[2]->regions->DeleteRegion(Deadline().get(), del, &empty).ok());
  v1::GetRegionRequest get;
  get.set_id(region.id());
  v1::Region gone;
  EXPECT_EQ(clients_[0]->regions->GetRegion(Deadline().get(), get, &gone).error_code(), grpc::StatusCode::NOT_FOUND);
}

// A replica whose database went away says so on /readyz (Kubernetes stops sending it traffic) and
// is ready again once the database is back.
TEST_F(SharedStoreTest, ReadinessFollowsTheDatabase) {
  StartReplicas("ready");
  httplib::Client http("127.0.0.1", replicas_[0]->http_port());
  auto readiness = [&] {
    httplib::Result r = http.Get("/readyz");
    return r ? std::to_string(r->status) + " " + r->body : std::string("no answer");
  };
  auto wait_for = [&](const std::string& expected) {
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    std::string now = readiness();
    while (now != expected && std::chrono::steady_clock::now() < give_up) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      now = readiness();
    }
    return now;
  };
  EXPECT_EQ(wait_for(R"(200 {"status":"SERVING"})"), R"(200 {"status":"SERVING"})");
  ASSERT_TRUE(SharedPostgres().Stop().ok());
  EXPECT_EQ(wait_for(R"(503 {"status":"STORE_UNAVAILABLE"})"), R"(503 {"status":"STORE_UNAVAILABLE"})");
  ASSERT_TRUE(SharedPostgres().Restart().ok());
  EXPECT_EQ(wait_for(R"(200 {"status":"SERVING"})"), R"(200 {"status":"SERVING"})");
}

}  // namespace
}  // namespace covplan::testing
