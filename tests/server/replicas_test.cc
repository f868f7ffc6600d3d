// Replicas of covplan-server (the binary, as deployed) on one PostgreSQL store: a live session runs
// on the one replica that holds its lease. When that replica is killed (-9) another one resumes the
// session from its stored state within 3 s; when it drains (SIGTERM) it hands the session over, and
// the frames pause for less than a second.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include "server/server_process.h"
#include "server/sse_frames.h"
#include "server/test_server.h"
#include "testing/postgres_server.h"

namespace covplan::testing {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

class ReplicasTest : public ::testing::Test {
 protected:
  // `n` replicas of one database, each with its own data directory (unused by the store).
  void StartReplicas(const std::string& name, int n) {
    const std::string db = "replicas_" + name;
    ASSERT_TRUE(SharedPostgres().DropDatabase(db).ok());
    absl::StatusOr<std::string> url = SharedPostgres().Database(db);
    ASSERT_TRUE(url.ok()) << url.status();
    for (int i = 0; i < n; ++i) {
      const std::string dir = FreshDataDir(name + "_" + std::to_string(i));
      replicas_.push_back(SpawnServer(dir, {"--store", *url, "--default-vertices", "1500", "--session-save-seconds",
                                            "0.2", "--drain-seconds", "1", "--log-level", "info"}));
      ASSERT_GT(replicas_.back().http_port, 0) << replicas_.back().Log();
      http_.push_back(std::make_unique<httplib::Client>("127.0.0.1", replicas_.back().http_port));
      http_.back()->set_connection_timeout(2);
      http_.back()->set_read_timeout(10);
    }
  }
  void TearDown() override {
    for (ServerProcess& p : replicas_) p.Kill(SIGKILL);
  }

  // A session of three agents at 20 Hz on the yard, created through replica `via`.
  std::string CreateSession(int via) {
    httplib::Result region = http_[via]->Post(
        "/v1/regions", ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson"), "application/json");
    EXPECT_TRUE(region && region->status == 200) << (region ? region->body : "no answer");
    if (!region) return "";
    const std::string region_id = json::parse(region->body).value("id", "");
    const json request = {
        {"regionId", region_id},
        {"agents", {{{"id", "r1"}, {"position", {{"x", 10}, {"y", 10}}}}, {{"id", "r2"}}, {{"id", "r3"}}}},
        {"rateHz", 20}};
    httplib::Result session = http_[via]->Post("/v1/sessions", request.dump(), "application/json");
    EXPECT_TRUE(session && session->status == 200) << (session ? session->body : "no answer");
    return session ? json::parse(session->body).value("id", "") : "";
  }

  // The replica whose GET of the session answers 200 (it runs it), or -1; skips `skip`.
  int Owner(const std::string& id, int skip = -1) {
    for (size_t i = 0; i < http_.size(); ++i) {
      if (static_cast<int>(i) == skip || replicas_[i].pid < 0) continue;
      httplib::Result r = http_[i]->Get(("/v1/sessions/" + id).c_str());
      if (r && r->status == 200) return static_cast<int>(i);
    }
    return -1;
  }

  // Frames of the session's event stream on replica `i`, with their arrival times, until `enough`
  // says so or the stream ends.
  struct Arrival {
    json frame;
    Clock::time_point at;
  };
  std::vector<Arrival> Watch(int i, const std::string& id,
                             const std::function<bool(const std::vector<Arrival>&)>& enough) {
    std::vector<Arrival> frames;
    std::string buffer;
    httplib::Client client("127.0.0.1", replicas_[i].http_port);
    client.set_read_timeout(5);
    client.Get(("/v1/sessions/" + id + "/events").c_str(), [&](const char* data, size_t length) {
      buffer.append(data, length);
      TakeSseFrames(buffer, [&](json frame) { frames.push_back({std::move(frame), Clock::now()}); });
      return !enough(frames);
    });
    return frames;
  }

  std::vector<ServerProcess> replicas_;
  std::vector<std::unique_ptr<httplib::Client>> http_;
};

int64_t TickOf(const json& frame) { return std::stoll(frame.value("tick", std::string("0"))); }

TEST_F(ReplicasTest, AKilledOwnersSessionGoesOnOnAnotherReplicaWithinThreeSeconds) {
  StartReplicas("kill", 3);
  const std::string id = CreateSession(1);
  ASSERT_FALSE(id.empty());
  ASSERT_EQ(Owner(id), 1);  // the replica that created it runs it; the others say where it is not
  httplib::Result elsewhere = http_[0]->Get(("/v1/sessions/" + id).c_str());
  ASSERT_TRUE(elsewhere);
  EXPECT_EQ(elsewhere->status, 503) << elsewhere->body;

  // Half a second of frames, saved at 5 Hz, then the owner dies with no warning.
  const std::vector<Arrival> before = Watch(1, id, [](const auto& f) { return f.size() >= 10; });
  ASSERT_EQ(before.size(), 10u);
  const int64_t tick_before = TickOf(before.back().frame);
  const json spec_before = json::parse(http_[1]->Get(("/v1/sessions/" + id).c_str())->body)["spec"];
  const Clock::time_point killed = Clock::now();
  replicas_[1].Kill(SIGKILL);

  int owner = -1;
  while (owner < 0 && SecondsSince(killed) < 10) {
    owner = Owner(id, 1);
    if (owner < 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const double takeover = SecondsSince(killed);
  ASSERT_GE(owner, 0) << "no replica took the session over in 10 s";
  EXPECT_LT(takeover, 3.0);
  std::printf("[ figures  ] kill -9 of the owner: replica %d runs the session %.2f s later\n", owner, takeover);

  // Its watchers reconnect there and frames go on from the saved state, with the same settings.
  const std::vector<Arrival> after = Watch(owner, id, [](const auto& f) { return f.size() >= 5; });
  ASSERT_EQ(after.size(), 5u);
  EXPECT_GE(TickOf(after.front().frame), tick_before - 5);  // at most one 0.2 s save lost (4 ticks)
  EXPECT_GT(TickOf(after.back().frame), TickOf(after.front().frame));
  const json resumed = json::parse(http_[owner]->Get(("/v1/sessions/" + id).c_str())->body);
  EXPECT_EQ(resumed["spec"], spec_before);
  // Exactly one replica runs it.
  EXPECT_EQ(Owner(id, owner), -1);

  // Deleted through the replica that does not run it: the owner's next renewal finds no lease and
  // stops it.
  const int other = owner == 0 ? 2 : 0;
  httplib::Result deleted = http_[other]->Delete(("/v1/sessions/" + id).c_str());
  ASSERT_TRUE(deleted);
  EXPECT_EQ(deleted->status, 200) << deleted->body;
  const Clock::time_point asked = Clock::now();
  int status = 200;
  while (status != 404 && SecondsSince(asked) < 5) {
    httplib::Result r = http_[owner]->Get(("/v1/sessions/" + id).c_str());
    status = r ? r->status : 0;
    if (status != 404) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(status, 404);
  EXPECT_LT(SecondsSince(asked), 1.5);
}

TEST_F(ReplicasTest, ADrainedReplicaHandsItsSessionOverWithinASecond) {
  StartReplicas("drain", 2);
  const std::string id = CreateSession(0);
  ASSERT_FALSE(id.empty());
  ASSERT_EQ(Owner(id), 0);
  // Watch on the owner until its drain closes the stream; the last frame's arrival is the start
  // of the gap.
  std::thread drain([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(600));
    ::kill(replicas_[0].pid, SIGTERM);
  });
  const std::vector<Arrival> before = Watch(0, id, [](const auto&) { return false; });
  drain.join();
  ASSERT_GE(before.size(), 5u);
  const Clock::time_point last = before.back().at;
  int owner = -1;
  while (owner < 0 && SecondsSince(last) < 10) {
    httplib::Result r = http_[1]->Get(("/v1/sessions/" + id).c_str());
    if (r && r->status == 200)
      owner = 1;
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(owner, 1) << "replica 1 did not take the session over in 10 s";
  const std::vector<Arrival> after = Watch(1, id, [](const auto& f) { return !f.empty(); });
  ASSERT_EQ(after.size(), 1u);
  const double gap = std::chrono::duration<double>(after.front().at - last).count();
  std::printf("[ figures  ] drain: %.2f s from the drained replica's last frame to the next one's first\n", gap);
  EXPECT_LT(gap, 1.0);
  EXPECT_GE(TickOf(after.front().frame), TickOf(before.back().frame));  // saved at the drain: nothing lost
}

}  // namespace
}  // namespace covplan::testing
