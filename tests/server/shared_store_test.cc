// Several servers on one PostgreSQL store (the scale-out deployment, three replicas on loopback):
// a record written through one is served by the others, and a map asked of all three at once is
// built once, by one of them, and loaded by the other two.
#include <array>
#include <chrono>
#include <functional>
#include <stdexcept>
#include <thread>
#include <vector>

#include <poll.h>
#include <unistd.h>

#include <httplib.h>

#include "test_server.h"
#include "testing/postgres_server.h"
#include "testing/raw_http.h"

namespace covplan::testing {
namespace {

class SharedStoreTest : public ::testing::Test {
 protected:
  // `adjust`, when given, changes replica i's configuration before it starts.
  void StartReplicas(const std::string& name, const std::function<void(size_t, ServerConfig&)>& adjust = {}) {
    db_ = "shared_" + name;
    ASSERT_TRUE(SharedPostgres().DropDatabase(db_).ok());
    absl::StatusOr<std::string> url = SharedPostgres().Database(db_);
    ASSERT_TRUE(url.ok()) << url.status();
    for (size_t i = 0; i < replicas_.size(); ++i) {
      ServerConfig c = TestConfig(FreshDataDir(name + "_" + std::to_string(i)));
      c.store = *url;
      c.default_vertices = 20000;  // a build of about a second: the three requests overlap
      if (adjust) adjust(i, c);
      absl::StatusOr<std::unique_ptr<CovplanServer>> server = CovplanServer::Start(c);
      ASSERT_TRUE(server.ok()) << server.status();
      replicas_[i] = std::move(*server);
      ASSERT_TRUE(replicas_[i]->WaitUntilReady(60));
      clients_[i] = std::make_unique<Client>(replicas_[i]->grpc_address());
    }
  }
  // The first column of the first row of `sql` on the replicas' database ("" for none).
  std::string Sql(const std::string& sql) {
    absl::StatusOr<std::string> r = SharedPostgres().Query(db_, sql);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? *r : "";
  }
  std::string db_;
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

// A session whose loop fails on one replica ends there through the one path (its streams end
// INTERNAL with the cause, its failure stored, its lease given up), and the other replicas neither
// wait for it nor take it over: they answer with its failure, no lease of it is claimed again over
// more than a lease's time, and a session left by a replica that died is still taken over beside
// it.
TEST_F(SharedStoreTest, AFailedSessionIsNeitherWaitedForNorTakenOverByTheOtherReplicas) {
  StartReplicas("failed", [](size_t i, ServerConfig& c) {
    c.default_vertices = 3000;
    if (i == 0) {
      c.step_fault = [](const std::string&, int64_t tick) {
        if (tick == 10) throw std::runtime_error("injected fault at step 10");
      };
    }
  });
  v1::CreateRegionRequest upload;
  upload.set_geojson(ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson"));
  v1::Region region;
  ASSERT_TRUE(clients_[0]->regions->CreateRegion(Deadline().get(), upload, &region).ok());
  v1::CreateSessionRequest create;
  create.set_region_id(region.id());
  for (const char* id : {"a", "b", "c"}) create.add_agents()->set_id(id);
  v1::Session session;
  grpc::Status made = clients_[0]->sessions->CreateSession(Deadline(120).get(), create, &session);
  ASSERT_TRUE(made.ok()) << made.error_message();

  // On the replica that runs it: the stream ends with the failure.
  {
    auto ctx = Deadline(30);
    v1::WatchSessionRequest watch;
    watch.set_id(session.id());
    auto reader = clients_[0]->sessions->WatchSession(ctx.get(), watch);
    v1::Frame frame;
    while (reader->Read(&frame)) {
    }
    const grpc::Status end = reader->Finish();
    EXPECT_EQ(end.error_code(), grpc::StatusCode::INTERNAL) << end.error_message();
    EXPECT_NE(end.error_message().find("injected fault at step 10"), std::string::npos) << end.error_message();
  }
  // Its lease is given up (by the renewal loop, within a renewal period or two).
  const std::string lease_rows = "SELECT count(*) FROM session_leases WHERE session_id LIKE '%" + session.id() + "'";
  const auto failed_at = std::chrono::steady_clock::now();
  while (Sql(lease_rows) != "0" && std::chrono::steady_clock::now() - failed_at < std::chrono::seconds(10)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // polling the event, not a delay
  }
  ASSERT_EQ(Sql(lease_rows), "0") << "the failed session's lease was not given up in 10 s";

  // A session of a replica that died, beside it: replica 2 stops without handing it over (its
  // lease left to expire), and one of the others takes it over though the failed one is unowned
  // too.
  v1::Session orphan;
  made = clients_[2]->sessions->CreateSession(Deadline(120).get(), create, &orphan);
  ASSERT_TRUE(made.ok()) << made.error_message();
  ASSERT_TRUE(Sql("UPDATE session_leases SET owner = 'a replica that died' WHERE session_id LIKE '%" + orphan.id() +
                  "' RETURNING owner") == "a replica that died");

  // Over more than a lease (2 s) and many take-over polls (0.1 s), and until the orphan runs again
  // somewhere (20 s at most): nobody claims the failed one, and every replica answers with its
  // failure.
  const auto watching = std::chrono::steady_clock::now();
  bool orphan_taken = false;
  while (std::chrono::steady_clock::now() - watching < std::chrono::milliseconds(3000) ||
         (!orphan_taken && std::chrono::steady_clock::now() - watching < std::chrono::seconds(20))) {
    EXPECT_EQ(Sql(lease_rows), "0") << "a replica claimed the failed session's lease";
    const std::string owner = Sql("SELECT owner FROM session_leases WHERE session_id LIKE '%" + orphan.id() + "'");
    orphan_taken = orphan_taken || (!owner.empty() && owner != "a replica that died");
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(orphan_taken) << "the dead replica's session was not taken over beside the failed one";
  for (size_t i = 0; i < replicas_.size(); ++i) {
    v1::GetSessionRequest get;
    get.set_id(session.id());
    v1::Session seen;
    const grpc::Status s = clients_[i]->sessions->GetSession(Deadline().get(), get, &seen);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << "replica " << i << ": " << s.error_message();
    EXPECT_NE(s.error_message().find("injected fault at step 10"), std::string::npos) << s.error_message();
  }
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
  // A session that replica 1 runs, asked of replica 0 while the database is down: replica 0
  // cannot read its record, and says so (503 / UNAVAILABLE), never 404 (before: "not found", on
  // which the web view stopped reconnecting).
  v1::CreateRegionRequest region;
  region.set_geojson(ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson"));
  region.set_build_map(false);
  v1::Region uploaded;
  ASSERT_TRUE(clients_[1]->regions->CreateRegion(Deadline().get(), region, &uploaded).ok());
  v1::CreateSessionRequest create;
  create.set_region_id(uploaded.id());
  create.set_target_vertices(3000);
  create.add_agents()->set_id("a");
  v1::Session session;
  const grpc::Status created = clients_[1]->sessions->CreateSession(Deadline().get(), create, &session);
  ASSERT_TRUE(created.ok()) << created.error_message();
  ASSERT_TRUE(SharedPostgres().Stop().ok());
  EXPECT_EQ(wait_for(R"(503 {"status":"STORE_UNAVAILABLE"})"), R"(503 {"status":"STORE_UNAVAILABLE"})");
  for (const std::string& path : {"/v1/sessions/" + session.id(), "/v1/sessions/" + session.id() + "/events"}) {
    httplib::Result r = http.Get(path.c_str());
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 503) << path << ": " << r->body;
    EXPECT_NE(r->body.find("the store could not be read"), std::string::npos) << path << ": " << r->body;
  }
  v1::GetSessionRequest get;
  get.set_id(session.id());
  v1::Session got;
  const grpc::Status st = clients_[0]->sessions->GetSession(Deadline().get(), get, &got);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::UNAVAILABLE) << st.error_message();
  ASSERT_TRUE(SharedPostgres().Restart().ok());
  EXPECT_EQ(wait_for(R"(200 {"status":"SERVING"})"), R"(200 {"status":"SERVING"})");
}

// Issue 27: with PostgreSQL paused, 20 event-stream opens for unknown ids read the store on the
// REST event loop, both loop threads blocked for the whole pause and /healthz failed every
// probe. The opens now wait on their own pool: /healthz answers during the pause, and every open
// is answered once the database is back (404 for an id nobody has).
TEST_F(SharedStoreTest, HealthzAnswersWhileTheDatabaseIsPausedAndStreamOpensWait) {
  StartReplicas("paused");
  const int port = replicas_[0]->http_port();
  ASSERT_TRUE(SharedPostgres().Pause().ok());
  std::vector<int> opens;
  for (int i = 0; i < 20; ++i) {
    const int fd = Connect(port);
    ASSERT_GE(fd, 0);
    ASSERT_TRUE(SendAll(fd, "GET /v1/sessions/ses_missing" + std::to_string(i) +
                                "/events HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n"));
    opens.push_back(fd);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the opens reach the store and wait there
  int healthy = 0;
  for (int probe = 0; probe < 5; ++probe) {
    const std::string health = Raw(port, "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n", 2);
    healthy += StatusOf(health) == 200;
  }
  EXPECT_EQ(healthy, 5);
  // The pause holds: no open has been answered yet (each waits on its store read).
  int answered = 0;
  for (int fd : opens) {
    pollfd p = {fd, POLLIN, 0};
    answered += ::poll(&p, 1, 0) == 1;
  }
  EXPECT_EQ(answered, 0);
  ASSERT_TRUE(SharedPostgres().Resume().ok());
  for (int fd : opens) {
    const std::string answer = ReadUntilClose(fd, 30);
    ::close(fd);
    EXPECT_EQ(StatusOf(answer), 404) << answer.substr(0, 300);
  }
}

}  // namespace
}  // namespace covplan::testing
