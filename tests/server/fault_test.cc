// kill -9 at seeded random moments while clients upload regions and densities, build maps, and
// update and delete sessions, the way a crash or an OOM kill meets a busy server. After every
// kill the store passes SQLite's integrity check, and after the restart everything the server
// acknowledged is there as it was acknowledged: every region and density that got a 200, every
// map that was served, each session's last acknowledged settings (or the one in flight at the
// kill), and no session whose DELETE was acknowledged.
#include <sqlite3.h>

#include <atomic>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include "server/server_process.h"
#include "server/test_server.h"

namespace covplan::testing {
namespace {

using nlohmann::json;

std::string IntegrityCheck(const std::string& path) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(db);
    return "cannot open " + path;
  }
  std::string result;
  sqlite3_exec(
      db, "PRAGMA integrity_check",
      [](void* out, int, char** values, char**) {
        *static_cast<std::string*>(out) += values[0] ? values[0] : "null";
        return 0;
      },
      &result, nullptr);
  sqlite3_close(db);
  return result;
}

// The yard moved `dx` metres east: a distinct region (ids are content hashes).
std::string YardAt(const json& yard, double dx) {
  json moved = yard;
  for (auto& ring : moved["geometry"]["coordinates"]) {
    for (auto& point : ring) point[0] = point[0].get<double>() + dx;
  }
  return moved.dump();
}

// What the server acknowledged, across every trial.
struct Acknowledged {
  std::mutex mu;
  std::vector<std::string> regions, densities, maps;  // maps: region ids whose map was served
  // Per session: the last acknowledged maxSpeed, and the one sent and not yet answered.
  std::map<std::string, double> speed_acked, speed_in_flight;
  std::set<std::string> deleted;
  int updates = 0;
};

class FaultTest : public ::testing::Test {
 protected:
  std::unique_ptr<httplib::Client> ClientFor(int port) {
    auto c = std::make_unique<httplib::Client>("127.0.0.1", port);
    c->set_connection_timeout(2);
    c->set_read_timeout(30);
    return c;
  }

  // Everything acknowledged so far is there, as acknowledged.
  void Verify(httplib::Client& http, Acknowledged& acks, const std::string& when) {
    std::lock_guard<std::mutex> lock(acks.mu);
    for (const std::string& id : acks.regions) {
      EXPECT_EQ(GetJson(http, "/v1/regions/" + id).value("id", ""), id) << when << ": region " << id;
    }
    for (const std::string& id : acks.densities) {
      EXPECT_EQ(GetJson(http, "/v1/densities/" + id).value("id", ""), id) << when << ": density " << id;
    }
    for (const std::string& id : acks.maps) {  // stored, or rebuilt: served either way
      httplib::Result map = http.Get(("/v1/regions/" + id + "/map").c_str());
      EXPECT_TRUE(map && map->status == 200) << when << ": map of " << id << ": " << (map ? map->body : "no answer");
    }
    for (const auto& [id, acked] : acks.speed_acked) {
      const json s = GetJson(http, "/v1/sessions/" + id);
      ASSERT_TRUE(s.is_object()) << when << ": session " << id << " is gone";
      const double stored = s["spec"].value("maxSpeed", 0.0);
      auto in_flight = acks.speed_in_flight.find(id);
      const bool ok = stored == acked || (in_flight != acks.speed_in_flight.end() && stored == in_flight->second);
      EXPECT_TRUE(ok) << when << ": session " << id << " has maxSpeed " << stored << ", acknowledged " << acked;
    }
    for (const std::string& id : acks.deleted) {
      httplib::Result r = http.Get(("/v1/sessions/" + id).c_str());
      ASSERT_TRUE(r) << when;
      EXPECT_EQ(r->status, 404) << when << ": deleted session " << id << " came back: " << r->body;
    }
  }
};

TEST_F(FaultTest, KillNineDuringUploadsBuildsAndUpdatesLosesNothingAcknowledged) {
  const std::string dir = FreshDataDir("fault");
  const json yard = json::parse(ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson"));
  const std::string density = ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/case_study_density.json");
  const std::vector<std::string> args = {"--default-vertices", "1500", "--session-save-seconds", "0.2",
                                         "--log-level",        "warn"};
  std::mt19937 rng(20261216);
  Acknowledged acks;
  std::atomic<int> next_region{1};
  std::atomic<int> next_density{1};
  std::vector<std::string> sessions;  // updated in every trial
  std::string base_region;
  constexpr int kTrials = 8;
  int kills_with_work_in_flight = 0;

  for (int trial = 0; trial <= kTrials; ++trial) {
    ServerProcess server = SpawnServer(dir, args, "server-" + std::to_string(trial) + ".log");
    ASSERT_GT(server.http_port, 0) << server.Log();
    auto http = ClientFor(server.http_port);
    ASSERT_TRUE(WaitReady(*http)) << server.Log();
    Verify(*http, acks, "after kill " + std::to_string(trial));
    if (trial == kTrials) {
      server.Kill(SIGTERM);
      break;
    }
    if (base_region.empty()) {
      httplib::Result r = http->Post("/v1/regions", YardAt(yard, 0), "application/json");
      ASSERT_TRUE(r && r->status == 200);
      base_region = json::parse(r->body)["id"];
      for (int i = 0; i < 2; ++i) {
        const json create = {{"regionId", base_region}, {"agents", {{{"id", "a"}}, {{"id", "b"}}}}, {"maxSpeed", 2}};
        httplib::Result s = http->Post("/v1/sessions", create.dump(), "application/json");
        ASSERT_TRUE(s && s->status == 200) << (s ? s->body : "no answer");
        const std::string id = json::parse(s->body)["id"];
        sessions.push_back(id);
        std::lock_guard<std::mutex> lock(acks.mu);
        acks.speed_acked[id] = 2;
      }
    }
    // A session made to be deleted during this trial.
    const json doomed_spec = {{"regionId", base_region}, {"agents", {{{"id", "z"}}}}};
    httplib::Result d = http->Post("/v1/sessions", doomed_spec.dump(), "application/json");
    ASSERT_TRUE(d && d->status == 200) << (d ? d->body : "no answer");
    const std::string doomed = json::parse(d->body)["id"];

    std::atomic<bool> stop{false};
    std::atomic<int> in_flight{0};
    std::vector<std::thread> clients;
    // Regions, every other one with its map built; then the map read back.
    clients.emplace_back([&, port = server.http_port] {
      auto c = ClientFor(port);
      while (!stop) {
        const int n = next_region++;
        ++in_flight;
        httplib::Result r =
            c->Post(n % 2 ? "/v1/regions?build_map=true" : "/v1/regions", YardAt(yard, 200.0 * n), "application/json");
        --in_flight;
        if (!r || r->status != 200) continue;
        const std::string id = json::parse(r->body)["id"];
        {
          std::lock_guard<std::mutex> lock(acks.mu);
          acks.regions.push_back(id);
        }
        ++in_flight;
        httplib::Result map = c->Get(("/v1/regions/" + id + "/map").c_str());
        --in_flight;
        if (map && map->status == 200) {
          std::lock_guard<std::mutex> lock(acks.mu);
          acks.maps.push_back(id);
        }
      }
    });
    // Densities, each a little different.
    clients.emplace_back([&, port = server.http_port] {
      auto c = ClientFor(port);
      json spec = json::parse(density);
      while (!stop) {
        spec["floor"] = 0.3 + 1e-3 * next_density++;
        ++in_flight;
        httplib::Result r = c->Post("/v1/densities", spec.dump(), "application/json");
        --in_flight;
        if (!r || r->status != 200) continue;
        std::lock_guard<std::mutex> lock(acks.mu);
        acks.densities.push_back(json::parse(r->body)["id"]);
      }
    });
    // Settings updates of the long-lived sessions, one after another; the doomed one deleted.
    clients.emplace_back([&, port = server.http_port, doomed] {
      auto c = ClientFor(port);
      bool deleted = false;
      for (int k = 0; !stop; ++k) {
        const std::string& id = sessions[k % sessions.size()];
        double speed;
        {
          std::lock_guard<std::mutex> lock(acks.mu);
          const double last = acks.speed_acked[id];
          speed = last >= 90 ? 1.0 : last + 0.125;  // within the 100 m/s the API allows
          acks.speed_in_flight[id] = speed;
        }
        const json patch = {{"settings", {{"maxSpeed", speed}}}};
        ++in_flight;
        httplib::Result r = c->Patch(("/v1/sessions/" + id).c_str(), patch.dump(), "application/json");
        --in_flight;
        if (r && r->status == 200) {
          std::lock_guard<std::mutex> lock(acks.mu);
          acks.speed_acked[id] = speed;
          acks.speed_in_flight.erase(id);
          ++acks.updates;
        } else if (r) {
          ADD_FAILURE() << "update refused: " << r->status << " " << r->body;
          return;
        } else {
          // No answer: the kill. The value may or may not have been stored; it stays in flight.
          return;
        }
        if (k == 3 && !deleted) {
          ++in_flight;
          httplib::Result del = c->Delete(("/v1/sessions/" + doomed).c_str());
          --in_flight;
          if (del && del->status == 200) {
            std::lock_guard<std::mutex> lock(acks.mu);
            acks.deleted.insert(doomed);
          }
          deleted = true;
        }
      }
    });
    // The kill comes at a seeded random moment after this trial's clients got their first
    // answers (a region with its map, a density, a settings update), so each trial kills a server that is
    // busy, however slow the build (under ASan a request takes tens of times longer).
    size_t regions_before, maps_before, densities_before;
    int updates_before;
    {
      std::lock_guard<std::mutex> lock(acks.mu);
      regions_before = acks.regions.size();
      maps_before = acks.maps.size();
      densities_before = acks.densities.size();
      updates_before = acks.updates;
    }
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(acks.mu);
        if (acks.regions.size() > regions_before && acks.maps.size() > maps_before &&
            acks.densities.size() > densities_before && acks.updates > updates_before) {
          break;
        }
      }
      if (std::chrono::steady_clock::now() > give_up) {
        ADD_FAILURE() << "trial " << trial << ": not every client got an answer in 120 s";
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(std::uniform_int_distribution<int>(0, 1200)(rng)));
    if (in_flight > 0) ++kills_with_work_in_flight;
    const int status = server.Kill(SIGKILL);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << server.Log();
    stop = true;
    for (std::thread& t : clients) t.join();
    EXPECT_EQ(IntegrityCheck(dir + "/covplan.sqlite3"), "ok") << "after kill " << trial + 1;
  }
  std::lock_guard<std::mutex> lock(acks.mu);
  std::printf(
      "%d kills (%d with requests in flight): %zu regions, %zu maps, %zu densities, %d session updates and %zu "
      "deletions acknowledged, every one found as acknowledged after every restart; integrity ok\n",
      kTrials, kills_with_work_in_flight, acks.regions.size(), acks.maps.size(), acks.densities.size(), acks.updates,
      acks.deleted.size());
  EXPECT_GE(acks.regions.size(), static_cast<size_t>(kTrials));
  EXPECT_GE(acks.maps.size(), static_cast<size_t>(kTrials));
  EXPECT_GE(acks.densities.size(), static_cast<size_t>(kTrials));
  EXPECT_GE(acks.updates, kTrials);
  EXPECT_GT(kills_with_work_in_flight, kTrials / 2);
}

}  // namespace
}  // namespace covplan::testing
