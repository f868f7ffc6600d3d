// Replicas of covplan-server (the binary, as deployed) on one PostgreSQL store: a live session runs
// on the one replica that holds its lease. When that replica is killed (-9) another one resumes the
// session from its stored state within 3 s; when it drains (SIGTERM) it hands the session over, and
// the frames pause for less than a second. With Redis (--redis) every replica serves the session:
// watchers on each receive the same frames, reports and updates sent to any reach the owner, and
// watchers on the survivors of a kill -9 go on receiving without reconnecting.
#include <signal.h>

#include <atomic>
#include <chrono>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <grpcpp/create_channel.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include "covplan/v1/covplan.grpc.pb.h"
#include "server/server_process.h"
#include "server/sse_frames.h"
#include "server/test_server.h"
#include "testing/postgres_server.h"
#include "testing/redis_server.h"

namespace covplan::testing {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

class ReplicasTest : public ::testing::Test {
 protected:
  // `n` replicas of one database, each with its own data directory (unused by the store).
  void StartReplicas(const std::string& name, int n, bool relay = false) {
    const std::string db = "replicas_" + name;
    ASSERT_TRUE(SharedPostgres().DropDatabase(db).ok());
    absl::StatusOr<std::string> url = SharedPostgres().Database(db);
    ASSERT_TRUE(url.ok()) << url.status();
    for (int i = 0; i < n; ++i) {
      const std::string dir = FreshDataDir(name + "_" + std::to_string(i));
      std::vector<std::string> args = {
          "--store",         *url, "--default-vertices", "1500", "--session-save-seconds", "0.2",
          "--drain-seconds", "1",  "--log-level",        "info"};
      if (relay) args.insert(args.end(), {"--redis", SharedRedis().address()});
      replicas_.push_back(SpawnServer(dir, args));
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

  // With the relay, where any replica answers: the replica its `runner` names (by pid), or -1.
  int Runner(const std::string& id, int ask) {
    httplib::Result r = http_[ask]->Get(("/v1/sessions/" + id).c_str());
    if (!r || r->status != 200) return -1;
    const std::string runner = json::parse(r->body).value("runner", "");
    const size_t a = runner.find('/'), b = runner.rfind('/');
    if (a == std::string::npos || b <= a) return -1;
    const int pid = std::stoi(runner.substr(a + 1, b - a - 1));
    for (size_t i = 0; i < replicas_.size(); ++i) {
      if (replicas_[i].pid == pid) return static_cast<int>(i);
    }
    return -1;
  }

  // Replica `i`'s /metrics: each sample's name (labels included) and value; empty if no answer.
  std::map<std::string, double> Metrics(int i) {
    std::map<std::string, double> out;
    httplib::Result r = http_[i]->Get("/metrics");
    EXPECT_TRUE(r && r->status == 200) << "replica " << i << "'s /metrics";
    if (!r) return out;
    std::istringstream lines(r->body);
    for (std::string line; std::getline(lines, line);) {
      const size_t space = line.rfind(' ');
      if (line.empty() || line[0] == '#' || space == std::string::npos) continue;
      out[line.substr(0, space)] = std::stod(line.substr(space + 1));
    }
    return out;
  }

  // Frames of the session's event stream on replica `i`, with their arrival times, until `enough`
  // says so or the stream ends.
  struct Arrival {
    json frame;
    Clock::time_point at;
  };
  std::vector<Arrival> Watch(int i, const std::string& id,
                             const std::function<bool(const std::vector<Arrival>&)>& enough, bool* ended = nullptr) {
    std::vector<Arrival> frames;
    std::string buffer;
    httplib::Client client("127.0.0.1", replicas_[i].http_port);
    client.set_read_timeout(5);
    bool stopped_by_us = false;
    client.Get(("/v1/sessions/" + id + "/events").c_str(), [&](const char* data, size_t length) {
      buffer.append(data, length);
      TakeSseFrames(buffer, [&](json frame) { frames.push_back({std::move(frame), Clock::now()}); });
      stopped_by_us = enough(frames);
      return !stopped_by_us;
    });
    if (ended) *ended = !stopped_by_us;
    return frames;
  }

  std::vector<ServerProcess> replicas_;
  std::vector<std::unique_ptr<httplib::Client>> http_;

 public:
  using ArrivalList = std::vector<Arrival>;
};

int64_t TickOf(const json& frame) { return std::stoll(frame.value("tick", std::string("0"))); }
int64_t SeqOf(const json& frame) { return std::stoll(frame.value("seq", std::string("0"))); }

// A stream's frames are numbered 1, 2, 3, ... and their ticks only grow.
void ExpectContinuous(const ReplicasTest::ArrivalList& frames, const std::string& what) {
  for (size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(SeqOf(frames[k].frame), static_cast<int64_t>(k + 1)) << what << " frame " << k;
    if (k > 0) {
      EXPECT_GT(TickOf(frames[k].frame), TickOf(frames[k - 1].frame)) << what << " frame " << k;
    }
  }
}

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
  // Watch on the owner until its drain closes the stream, the drain signalled once 5 frames came;
  // the last frame's arrival is the start of the gap.
  Clock::time_point signalled;
  bool drained = false;
  const std::vector<Arrival> before = Watch(0, id, [&](const auto& frames) {
    if (!drained && frames.size() >= 5) {
      drained = true;
      signalled = Clock::now();
      ::kill(replicas_[0].pid, SIGTERM);
    }
    return false;
  });
  ASSERT_TRUE(drained) << "the owner's stream ended before 5 frames";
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
  // Saved at the drain: the next replica goes on from where the session stood when the drain
  // began. (The drained replica ran it on until the next one had resumed it, and the ticks it
  // showed meanwhile are planned again there.)
  int64_t at_signal = 0;
  for (const Arrival& a : before) {
    if (a.at < signalled) at_signal = TickOf(a.frame);
  }
  EXPECT_GE(TickOf(after.front().frame), at_signal);
  EXPECT_GT(before.back().at, signalled);  // frames went on after the drain began
}

TEST_F(ReplicasTest, WithRedisEveryReplicaServesTheSessionWithTheSameFrames) {
  StartReplicas("relay", 3, /*relay=*/true);
  const std::string id = CreateSession(1);
  ASSERT_FALSE(id.empty());
  // Every replica answers for it, and names the one that runs it; every replica lists it.
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(Runner(id, i), 1) << "asked replica " << i;
    httplib::Result listed = http_[i]->Get("/v1/sessions");
    ASSERT_TRUE(listed && listed->status == 200);
    const json sessions = json::parse(listed->body)["sessions"];
    ASSERT_EQ(sessions.size(), 1u) << "replica " << i << ": " << listed->body;
    EXPECT_EQ(sessions[0]["id"], id);
  }

  // A watcher on each replica at once, 40 frames each (2 s at 20 Hz).
  std::vector<ArrivalList> seen(3);
  {
    std::vector<std::thread> watchers;
    for (int i = 0; i < 3; ++i) {
      watchers.emplace_back([&, i] { seen[i] = Watch(i, id, [](const auto& f) { return f.size() >= 40; }); });
    }
    for (std::thread& t : watchers) t.join();
  }
  // The relay's own account: both connections up on every replica, each watcher's 40 frames
  // received over Redis by the replicas that relay the session (none by its owner), nothing
  // dropped, no forwarded call failed.
  for (int i = 0; i < 3; ++i) {
    std::map<std::string, double> m = Metrics(i);
    for (const char* name : {"covplan_relay_connected", "covplan_relay_dropped_total",
                             "covplan_relay_calls_failed_total", "covplan_relay_frames_in_total"}) {
      EXPECT_EQ(m.count(name), 1u) << "replica " << i << " has no " << name;
    }
    EXPECT_EQ(m["covplan_relay_connected"], 1) << "replica " << i;
    EXPECT_EQ(m["covplan_relay_dropped_total"], 0) << "replica " << i;
    EXPECT_EQ(m["covplan_relay_calls_failed_total"], 0) << "replica " << i;
    if (i == 1) {
      EXPECT_EQ(m["covplan_relay_frames_in_total"], 0) << "the owner relays nothing";
    } else {
      EXPECT_GE(m["covplan_relay_frames_in_total"], 40) << "replica " << i;
    }
  }
  // The same frames: each tick that two streams show is the same frame but for its stream's seq.
  std::map<int64_t, json> by_tick;
  for (const Arrival& a : seen[1]) {
    json f = a.frame;
    f.erase("seq");
    by_tick[TickOf(a.frame)] = f;
  }
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(seen[i].size(), 40u) << "replica " << i;
    ExpectContinuous(seen[i], "replica " + std::to_string(i));
    if (i == 1) continue;
    int shared = 0;
    for (const Arrival& a : seen[i]) {
      auto it = by_tick.find(TickOf(a.frame));
      if (it == by_tick.end()) continue;
      json f = a.frame;
      f.erase("seq");
      EXPECT_EQ(f, it->second) << "replica " << i << " tick " << TickOf(a.frame);
      ++shared;
    }
    EXPECT_GE(shared, 30) << "replica " << i << ": its stream and the owner's overlap in " << shared << " ticks";
  }

  // A report sent to a replica that does not run the session reaches the one that does.
  httplib::Result reported = http_[0]->Post(("/v1/sessions/" + id + "/reports").c_str(),
                                            R"({"reports":[{"agentId":"r1","position":{"x":12,"y":11}},)"
                                            R"({"agentId":"nobody","position":{"x":12,"y":11}}]})",
                                            "application/json");
  ASSERT_TRUE(reported);
  ASSERT_EQ(reported->status, 200) << reported->body;
  const json results = json::parse(reported->body)["results"];
  ASSERT_EQ(results.size(), 2u) << reported->body;
  EXPECT_EQ(results[0]["outcome"], "REPORT_ACCEPTED");
  EXPECT_EQ(results[1]["outcome"], "REPORT_REJECTED");
  // So does an update, stored and seen by all.
  httplib::Result left = http_[2]->Patch(("/v1/sessions/" + id).c_str(), R"({"leave":"r3"})", "application/json");
  ASSERT_TRUE(left);
  ASSERT_EQ(left->status, 200) << left->body;
  EXPECT_EQ(json::parse(left->body).value("revision", std::string()), "2") << left->body;
  for (int i = 0; i < 3; ++i) {
    httplib::Result got = http_[i]->Get(("/v1/sessions/" + id).c_str());
    ASSERT_TRUE(got && got->status == 200);
    EXPECT_EQ(json::parse(got->body)["spec"]["agents"].size(), 2u) << "replica " << i;
  }
  // A bad update through the relay is the owner's clear error, not the relay's.
  httplib::Result bad = http_[0]->Patch(("/v1/sessions/" + id).c_str(), R"({"leave":"nobody"})", "application/json");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 404) << bad->body;  // the owner's NOT_FOUND, passed on
  EXPECT_NE(bad->body.find("nobody"), std::string::npos) << bad->body;
  // The relayed frames show the change: r1 reported, r3 gone.
  const ArrivalList after = Watch(0, id, [](const auto& f) { return f.size() >= 2; });
  ASSERT_EQ(after.size(), 2u);
  EXPECT_EQ(after.back().frame["agents"].size(), 2u) << after.back().frame.dump();

  // Deleted through a replica that does not run it, once the relayed stream has shown a frame:
  // the relayed streams end.
  std::thread deleter;
  bool ended = false;
  Clock::time_point deleting;
  Watch(
      0, id,
      [&](const auto& frames) {
        if (!deleter.joinable() && !frames.empty()) {
          deleting = Clock::now();
          deleter = std::thread([&] {
            httplib::Client c("127.0.0.1", replicas_[2].http_port);
            httplib::Result d = c.Delete(("/v1/sessions/" + id).c_str());
            EXPECT_TRUE(d && d->status == 200);
          });
        }
        return deleter.joinable() && SecondsSince(deleting) > 10;
      },
      &ended);
  ASSERT_TRUE(deleter.joinable()) << "the relayed stream ended before its first frame";
  deleter.join();
  EXPECT_TRUE(ended);
  EXPECT_LT(SecondsSince(deleting), 3.0);
}

TEST_F(ReplicasTest, WithRedisWatchersOnTheOtherReplicasKeepReceivingWhenTheOwnerIsKilled) {
  StartReplicas("relay_kill", 3, /*relay=*/true);
  const std::string id = CreateSession(1);
  ASSERT_FALSE(id.empty());
  ASSERT_EQ(Runner(id, 0), 1);
  // Watchers on replicas 0 and 2; replica 1 (the owner) is killed once they have 10 frames each,
  // and they watch on until 20 frames came after the kill.
  std::atomic<int> ready{0};
  std::atomic<bool> killed{false};
  Clock::time_point killed_at;
  std::vector<ArrivalList> seen(3);
  std::vector<char> ended(3, 0);  // not vector<bool>: its bits share words between the threads
  std::vector<std::thread> watchers;
  for (int i : {0, 2}) {
    watchers.emplace_back([&, i] {
      bool counted = false;
      size_t at_kill = 0;
      bool e = false;
      seen[i] = Watch(
          i, id,
          [&](const ArrivalList& f) {
            if (!counted && f.size() >= 10) {
              counted = true;
              ++ready;
            }
            if (killed.load() && at_kill == 0) at_kill = f.size();
            return at_kill > 0 && f.size() >= at_kill + 20;
          },
          &e);
      ended[i] = e;
    });
  }
  while (ready.load() < 2) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  killed_at = Clock::now();
  replicas_[1].Kill(SIGKILL);
  killed = true;
  for (std::thread& t : watchers) t.join();
  for (int i : {0, 2}) {
    EXPECT_FALSE(ended[i]) << "replica " << i << "'s stream ended: its watcher would have had to reconnect";
    ASSERT_GE(seen[i].size(), 30u) << "replica " << i;
    ExpectContinuous(seen[i], "replica " + std::to_string(i));
    // The pause: from the last frame before the kill to the first after it.
    double gap = 0;
    for (size_t k = 1; k < seen[i].size(); ++k) {
      gap = std::max(gap, std::chrono::duration<double>(seen[i][k].at - seen[i][k - 1].at).count());
    }
    std::printf("[ figures  ] kill -9 of the owner: replica %d's relayed watcher paused %.2f s at most\n", i, gap);
    EXPECT_LT(gap, 3.0) << "replica " << i;
    EXPECT_GT(seen[i].back().at, killed_at);
  }
  const int owner = Runner(id, 0);
  EXPECT_TRUE(owner == 0 || owner == 2) << owner;
}

TEST_F(ReplicasTest, WithRedisAFleetDrivesTheSessionThroughAnyReplica) {
  StartReplicas("relay_drive", 3, /*relay=*/true);
  const std::string id = CreateSession(1);
  ASSERT_FALSE(id.empty());
  auto stub = [&](int i) {
    return v1::Sessions::NewStub(
        grpc::CreateChannel("127.0.0.1:" + std::to_string(replicas_[i].grpc_port), grpc::InsecureChannelCredentials()));
  };
  // The fleet drives through replica 0, which does not run the session: each frame's setpoints
  // go back as reports, and their results come back with later frames.
  auto via0 = stub(0);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  auto stream = via0->Drive(&ctx);
  v1::DriveRequest hello;
  hello.set_session_id(id);
  ASSERT_TRUE(stream->Write(hello));
  v1::Frame frame;
  int frames = 0, accepted = 0;
  int64_t last_message_answered = 0;
  while (frames < 40 && stream->Read(&frame)) {
    ++frames;
    EXPECT_EQ(frame.seq(), frames);
    for (const v1::ReportResult& r : frame.report_results()) {
      EXPECT_NE(r.outcome(), v1::REPORT_REJECTED) << r.error();
      accepted += r.outcome() == v1::REPORT_ACCEPTED;
      EXPECT_GE(r.message(), last_message_answered);  // in the order sent
      last_message_answered = r.message();
    }
    v1::DriveRequest reports;
    for (const v1::AgentState& a : frame.agents()) {
      v1::AgentReport* r = reports.add_reports();
      r->set_agent_id(a.id());
      *r->mutable_position() = a.position();
    }
    ASSERT_TRUE(stream->Write(reports));
  }
  ASSERT_EQ(frames, 40);
  EXPECT_GE(accepted, 3 * 30);  // three agents, nearly every message answered within the run
  // The owner took them: the session is driven, and its agents stand where the fleet said.
  httplib::Result got = http_[1]->Get(("/v1/sessions/" + id).c_str());
  ASSERT_TRUE(got && got->status == 200);
  EXPECT_TRUE(json::parse(got->body)["state"].value("driven", false)) << got->body;

  // A second fleet through replica 2 takes the session over: the first stream ends ABORTED.
  auto via2 = stub(2);
  grpc::ClientContext ctx2;
  ctx2.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  auto second = via2->Drive(&ctx2);
  ASSERT_TRUE(second->Write(hello));
  v1::Frame first_of_second;
  ASSERT_TRUE(second->Read(&first_of_second));
  const Clock::time_point asked = Clock::now();
  while (stream->Read(&frame)) {
  }
  const grpc::Status ended = stream->Finish();
  EXPECT_EQ(ended.error_code(), grpc::StatusCode::ABORTED) << ended.error_message();
  EXPECT_LT(SecondsSince(asked), 2.0);
  second->WritesDone();
  ctx2.TryCancel();
}

TEST_F(ReplicasTest, WithRedisADrainingReplicaEndsTheStreamsItRelaysAtOnce) {
  StartReplicas("relay_drain", 2, /*relay=*/true);
  const std::string id = CreateSession(0);
  ASSERT_FALSE(id.empty());
  // A gRPC watcher on replica 1, which relays the session; replica 1 drains (SIGTERM).
  auto stub = v1::Sessions::NewStub(
      grpc::CreateChannel("127.0.0.1:" + std::to_string(replicas_[1].grpc_port), grpc::InsecureChannelCredentials()));
  grpc::ClientContext ctx;
  v1::WatchSessionRequest watch;
  watch.set_id(id);
  auto stream = stub->WatchSession(&ctx, watch);
  v1::Frame frame;
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(stream->Read(&frame));
  const Clock::time_point drained = Clock::now();
  ::kill(replicas_[1].pid, SIGTERM);
  while (stream->Read(&frame)) {
  }
  const grpc::Status ended = stream->Finish();
  // UNAVAILABLE at once, as a session this replica ran would end: the client watches again
  // through another replica (not CANCELLED at the end of the drain time).
  EXPECT_EQ(ended.error_code(), grpc::StatusCode::UNAVAILABLE) << ended.error_message();
  EXPECT_LT(SecondsSince(drained), 0.5);
  // The session itself runs on, on replica 0.
  EXPECT_EQ(Runner(id, 0), 0);
}

}  // namespace
}  // namespace covplan::testing
