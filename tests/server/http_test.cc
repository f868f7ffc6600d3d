// End-to-end tests of the REST/JSON port with a real HTTP client (cpp-httplib), including the
// Server-Sent Events stream of a session, the error body, /healthz and /metrics.
#include <httplib.h>
#include <nlohmann/json.hpp>

#include <regex>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "server/sse_frames.h"
#include "server/test_server.h"

namespace covplan::testing {
namespace {

using nlohmann::json;

class HttpTest : public ServerTest {
 protected:
  void SetUp() override {
    StartServer(TestConfigFor());
    http_ = std::make_unique<httplib::Client>("127.0.0.1", server_->http_port());
    http_->set_read_timeout(60);
  }
  virtual ServerConfig TestConfigFor() { return TestConfig(FreshDataDir("http")); }

  json Post(const std::string& path, const std::string& body, int expect = 200) {
    httplib::Result r = http_->Post(path.c_str(), body, "application/json");
    EXPECT_TRUE(r) << path;
    if (!r) return {};
    EXPECT_EQ(r->status, expect) << path << ": " << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
    return json::parse(r->body);
  }
  json Get(const std::string& path, int expect = 200) {
    httplib::Result r = http_->Get(path.c_str());
    EXPECT_TRUE(r) << path;
    if (!r) return {};
    EXPECT_EQ(r->status, expect) << path << ": " << r->body;
    return json::parse(r->body);
  }
  static void ExpectError(const json& body, int code, const std::string& status, const std::string& names) {
    ASSERT_TRUE(body.contains("error")) << body.dump();
    EXPECT_EQ(body["error"]["code"], code);
    EXPECT_EQ(body["error"]["status"], status);
    EXPECT_NE(body["error"]["message"].get<std::string>().find(names), std::string::npos) << body.dump();
    EXPECT_FALSE(body["error"]["requestId"].get<std::string>().empty());
  }

  std::unique_ptr<httplib::Client> http_;
};

TEST_F(HttpTest, RegionMapDensityPlanAndSessionOverRest) {
  const std::string geojson = ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson");
  const json region = Post("/v1/regions", geojson);
  const std::string id = region["id"];
  EXPECT_EQ(id.rfind("rgn_", 0), 0u);
  EXPECT_EQ(Post("/v1/regions", geojson)["id"], id);
  EXPECT_EQ(Get("/v1/regions/" + id)["id"], id);
  EXPECT_EQ(Get("/v1/regions")["regions"].size(), 1u);

  const json map = Get("/v1/regions/" + id + "/map");
  EXPECT_GT(map["modulus"].get<double>(), 0);
  EXPECT_GT(map["vertices"].get<int>(), 2000);
  EXPECT_TRUE(map.contains("beltramiP95"));
  EXPECT_TRUE(Get("/v1/regions/" + id + "/map")["cacheHit"].get<bool>());

  const json points = Post("/v1/regions/" + id + "/points", R"({"direction":"TO_ANNULUS","points":[{"x":10,"y":10}]})");
  EXPECT_EQ(points["points"].size(), 1u);

  // A density file as `covplan plan --density` reads it.
  const json density =
      Post("/v1/densities", ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/case_study_density.json"));
  const std::string density_id = density["id"];
  const json stored = Get("/v1/densities/" + density_id);
  EXPECT_EQ(stored["density"]["gaussianMixture"]["components"].size(), 3u);
  // The API's own JSON of the same density, posted as it is (a top-level DensitySpec) or wrapped:
  // the same density, the same id.
  const std::string spec = stored["density"].dump();
  EXPECT_EQ(Post("/v1/densities", spec)["id"], density_id);
  EXPECT_EQ(Post("/v1/densities", R"({"density": )" + spec + "}")["id"], density_id);

  const json plan = Post(
      "/v1/plans",
      json({{"regionId", id}, {"agents", 3}, {"densityId", density_id}, {"parameters", {{"kStar", 2}, {"tEps", 4}}}})
          .dump());
  EXPECT_EQ(plan["strategy"], "sectorial");
  EXPECT_EQ(plan["workloads"].size(), 3u);
  EXPECT_EQ(plan["bars"].size(), 3u);

  const json session =
      Post("/v1/sessions", json({{"regionId", id},
                                 {"agents", {{{"id", "r1"}, {"position", {{"x", 10}, {"y", 10}}}}, {{"id", "r2"}}}},
                                 {"rateHz", 20}})
                               .dump());
  const std::string session_id = session["id"];
  EXPECT_EQ(session_id.rfind("ses_", 0), 0u);
  EXPECT_EQ(Get("/v1/sessions/" + session_id)["spec"]["agents"].size(), 2u);

  // Server-Sent Events: one JSON frame per event, numbered from 1.
  std::string buffer;
  std::vector<json> frames;
  httplib::Result events =
      http_->Get(("/v1/sessions/" + session_id + "/events").c_str(), [&](const char* data, size_t length) {
        buffer.append(data, length);
        TakeSseFrames(buffer, [&](json frame) { frames.push_back(std::move(frame)); });
        return frames.size() < 5;  // then hang up
      });
  ASSERT_EQ(frames.size(), 5u);
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i]["seq"], std::to_string(i + 1));  // int64 is a string in the JSON mapping
    EXPECT_EQ(frames[i]["sessionId"], session_id);
    EXPECT_EQ(frames[i]["bars"].size(), 2u);
    EXPECT_EQ(frames[i]["agents"].size(), 2u);
    EXPECT_TRUE(frames[i]["agents"][0].contains("target"));
  }

  // Fleets on HTTP report positions too.
  const json reported =
      Post("/v1/sessions/" + session_id + "/reports", R"({"reports":[{"agentId":"r1","position":{"x":12,"y":11}},)"
                                                      R"({"agentId":"r1","position":{"x":12,"y":-0.1}},)"
                                                      R"({"agentId":"nobody","position":{"x":12,"y":11}}]})");
  ASSERT_EQ(reported["results"].size(), 3u) << reported.dump();
  EXPECT_EQ(reported["results"][0]["outcome"], "REPORT_ACCEPTED");
  EXPECT_EQ(reported["results"][1]["outcome"], "REPORT_PROJECTED");
  EXPECT_NEAR(reported["results"][1]["distance"].get<double>(), 0.1, 1e-9);
  EXPECT_EQ(reported["results"][2]["outcome"], "REPORT_REJECTED");
  EXPECT_NE(reported["results"][2]["error"].get<std::string>().find("reports[2].agent_id"), std::string::npos);

  httplib::Result deleted = http_->Delete(("/v1/sessions/" + session_id).c_str());
  ASSERT_TRUE(deleted);
  EXPECT_EQ(deleted->status, 200);
  ExpectError(Get("/v1/sessions/" + session_id, 404), 404, "NOT_FOUND", session_id);

  const json health = Get("/healthz");
  EXPECT_EQ(health["status"], "SERVING");
  httplib::Result metrics = http_->Get("/metrics");
  ASSERT_TRUE(metrics);
  for (const char* name :
       {"covplan_requests_total{transport=\"http\",method=\"CreateRegion\",code=\"OK\"} 2",
        "covplan_request_seconds_bucket", "covplan_cache_hits_total", "covplan_cache_misses_total",
        "covplan_sessions 0", "covplan_streams_open", "covplan_frames_sent_total", "covplan_frames_skipped_total"}) {
    EXPECT_NE(metrics->body.find(name), std::string::npos) << name;
  }
}

// The web view is built into the binary: / leads to it, its files are served with a policy that
// keeps the page on this server, every module the page imports is there, and its mesh call works.
TEST_F(HttpTest, ServesTheWebViewWithEveryModuleItImports) {
  httplib::Result root = http_->Get("/");
  ASSERT_TRUE(root);
  EXPECT_EQ(root->status, 302);
  EXPECT_EQ(root->get_header_value("Location"), "/ui/");
  httplib::Result index = http_->Get("/ui/");
  ASSERT_TRUE(index);
  EXPECT_EQ(index->status, 200);
  EXPECT_EQ(index->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_NE(index->get_header_value("Content-Security-Policy").find("default-src 'self'"), std::string::npos);
  EXPECT_EQ(index->get_header_value("X-Content-Type-Options"), "nosniff");
  EXPECT_NE(index->body.find(R"(<script type="module" src="app.js">)"), std::string::npos);
  EXPECT_EQ(http_->Get("/ui/index.html")->body, index->body);

  // Follow the imports from app.js: each named module is served as JavaScript.
  std::vector<std::string> todo = {"app.js"};
  std::set<std::string> seen;
  const std::regex import_re(R"re(from '\./([a-z_]+\.js)')re");
  while (!todo.empty()) {
    const std::string name = todo.back();
    todo.pop_back();
    if (!seen.insert(name).second) continue;
    httplib::Result js = http_->Get(("/ui/" + name).c_str());
    ASSERT_TRUE(js) << name;
    ASSERT_EQ(js->status, 200) << name;
    EXPECT_EQ(js->get_header_value("Content-Type"), "text/javascript; charset=utf-8") << name;
    for (std::sregex_iterator m(js->body.begin(), js->body.end(), import_re), end; m != end; ++m)
      todo.push_back((*m)[1]);
  }
  EXPECT_GE(seen.size(), 8u) << "app.js and the modules it imports";
  EXPECT_EQ(http_->Get("/ui/style.css")->get_header_value("Content-Type"), "text/css; charset=utf-8");
  ExpectError(Get("/ui/secret.js", 404), 404, "NOT_FOUND", "/ui/secret.js");

  const std::string geojson = ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson");
  const std::string id = Post("/v1/regions", geojson)["id"];
  const json mesh = Get("/v1/regions/" + id + "/mesh");
  const json map = Get("/v1/regions/" + id + "/map");
  EXPECT_EQ(mesh["world"].size(), 2 * map["vertices"].get<size_t>());
  EXPECT_EQ(mesh["triangles"].size(), 3 * map["triangles"].get<size_t>());
  EXPECT_EQ(mesh["mu"].size(), map["triangles"].get<size_t>());
  ExpectError(Get("/v1/regions/rgn_0000000000000000/mesh", 404), 404, "NOT_FOUND", "rgn_0000000000000000");
  ExpectError(Get("/v1/regions/" + id + "/mesh?target_vertices=7", 400), 400, "INVALID_ARGUMENT", "target_vertices");
  ExpectError(Get("/v1/regions/" + id + "/mesh?target_vertices=400000", 400), 400, "INVALID_ARGUMENT",
              "target_vertices: the mesh is sent for maps of at most 250000 vertices");
}

TEST_F(HttpTest, ErrorsHaveOneShapeAndNameTheField) {
  ExpectError(Post("/v1/regions", "{\"type\": \"Polygon\"}", 400), 400, "INVALID_ARGUMENT", "geojson");
  ExpectError(Post("/v1/sessions", "{\"regionId\": 7", 400), 400, "INVALID_ARGUMENT", "body");
  ExpectError(Post("/v1/sessions", R"({"regionId": "rgn_x", "agents": [{"id": "a"}], "rateHz": "fast"})", 400), 400,
              "INVALID_ARGUMENT", "body");
  ExpectError(Post("/v1/sessions", R"({"regionId": "rgn_x", "agents": [{"id": "a"}]})", 404), 404, "NOT_FOUND",
              "rgn_x");
  ExpectError(Post("/v1/densities", R"({"type": "raster", "width": 1})", 400), 400, "INVALID_ARGUMENT", "density.");
  ExpectError(Get("/v1/regions/rgn_nope", 404), 404, "NOT_FOUND", "rgn_nope");
  ExpectError(Get("/v1/regions?page_size=abc", 400), 400, "INVALID_ARGUMENT", "page_size");
  ExpectError(Get("/v1/regions?pageSize=abc", 400), 400, "INVALID_ARGUMENT", "page_size");  // camelCase too
  ExpectError(Get("/v1/regions?pageToken=nope", 400), 400, "INVALID_ARGUMENT", "page_token");
  ExpectError(Get("/v1/sessions?page_token=nope", 400), 400, "INVALID_ARGUMENT", "page_token");
  ExpectError(Get("/v1/nothing", 404), 404, "NOT_FOUND", "/v1/nothing");
  ExpectError(Get("/v1/sessions/ses_nope/events", 404), 404, "NOT_FOUND", "ses_nope");
}

TEST_F(HttpTest, SitesWithManyObstaclesAreStoredAndMappedAndOpenSitesArePlanned) {
  // Six buildings, a pond and a loading bay over the fence (keep-out zones): 7 obstacles.
  const json campus = Post("/v1/regions", ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/campus.geojson"));
  EXPECT_EQ(campus["obstacles"], 7) << campus.dump();
  const std::string id = campus["id"];
  const json map = Get("/v1/regions/" + id + "/map?target_vertices=4000");
  ASSERT_EQ(map["obstacles"].size(), 7u) << map.dump();
  for (size_t k = 1; k < 7; ++k) {
    EXPECT_GT(map["obstacles"][k]["slitRadius"].get<double>(), map["innerRadius"].get<double>());
    EXPECT_LT(map["obstacles"][k]["slitRadius"].get<double>(), 1.0);
  }
  // Every radius with its certified bracket, the centre's included.
  for (const json& o : map["obstacles"]) {
    EXPECT_GT(o["slitRadiusLower"].get<double>(), 0) << o.dump();
    EXPECT_LE(o["slitRadiusLower"].get<double>(), o["slitRadius"].get<double>()) << o.dump();
    EXPECT_GE(o["slitRadiusUpper"].get<double>(), o["slitRadius"].get<double>()) << o.dump();
    EXPECT_LT(o["slitRadiusUpper"].get<double>(), 1.0) << o.dump();
  }
  // The pond named as the centre in the body: another region, its centre given back; a centre in
  // no obstacle is a 400 naming the field.
  const std::string campus_text = ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/campus.geojson");
  const json pond = Post("/v1/regions", json({{"geojson", campus_text}, {"centre", {{"x", 78}, {"y", 68}}}}).dump());
  EXPECT_EQ(pond["obstacles"], 7) << pond.dump();
  EXPECT_NE(pond["id"], campus["id"]);
  EXPECT_EQ(pond["centre"], json({{"x", 78}, {"y", 68}})) << pond.dump();
  ExpectError(Post("/v1/regions", json({{"geojson", campus_text}, {"centre", {{"x", 70}, {"y", 5}}}}).dump(), 400), 400,
              "INVALID_ARGUMENT", "centre: (70, 5) lies in no obstacle");
  // Planned: balanced, its bars in pieces round the buildings.
  const json campus_plan =
      Post("/v1/plans",
           json({{"regionId", id}, {"agents", 5}, {"targetVertices", 4000}, {"parameters", {{"kStar", 6}}}}).dump());
  EXPECT_EQ(campus_plan["balanced"], true) << campus_plan.dump();
  EXPECT_EQ(campus_plan.value("collisions", 0), 0);
  ASSERT_EQ(campus_plan["bars"].size(), 5u);
  // A strategy that moves agents in the annulus: its steps across slits go round the buildings.
  const json mapped =
      Post("/v1/plans",
           json({{"regionId", id}, {"agents", 3}, {"targetVertices", 4000}, {"strategy", "voronoi-mapped"}}).dump());
  EXPECT_EQ(mapped.value("collisions", 0), 0) << mapped.dump();
  EXPECT_EQ(mapped["paths"].size(), 3u);
  // In longitude/latitude: a 0.001 x 0.001 degree yard (about 68 x 111 m at 52.5 N) with a
  // building and a keep-out zone over its east fence, both taken out of the site.
  const std::string lonlat = R"({"type":"FeatureCollection","features":[
      {"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[
        [[13.4,52.5],[13.401,52.5],[13.401,52.501],[13.4,52.501],[13.4,52.5]],
        [[13.4003,52.5003],[13.4003,52.5006],[13.4006,52.5006],[13.4006,52.5003],[13.4003,52.5003]]]}},
      {"type":"Feature","properties":{"role":"keep-out"},"geometry":{"type":"Polygon","coordinates":[
        [[13.4008,52.5008],[13.4012,52.5008],[13.4012,52.5009],[13.4008,52.5009],[13.4008,52.5008]]]}}]})";
  const json geo = Post("/v1/regions", lonlat);
  EXPECT_EQ(geo["obstacles"], 1) << geo.dump();  // the keep-out zone joins the fence
  EXPECT_EQ(geo["frame"]["crs"], "EPSG:4326") << geo.dump();
  // 67.9 m x 111.3 m less the building (20.4 x 33.4) and the keep-out's part inside (13.6 x 11.1).
  EXPECT_NEAR(geo["area"].get<double>(), 67.88 * 111.26 - 20.36 * 33.38 - 13.58 * 11.13, 40) << geo.dump();
  // The same yard with the keep-out zone inside: two obstacles, planned in longitude/latitude.
  std::string inside = lonlat;
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{{"13.4012", "13.4009"}}) {
    for (size_t at = inside.find(from); at != std::string::npos; at = inside.find(from, at))
      inside.replace(at, from.size(), to);
  }
  const json two = Post("/v1/regions", inside);
  EXPECT_EQ(two["obstacles"], 2) << two.dump();
  const json geo_plan = Post("/v1/plans", json({{"regionId", two["id"]},
                                                {"agents", 4},
                                                {"targetVertices", 4000},
                                                {"inputCoordinates", true},
                                                {"parameters", {{"kStar", 6}}}})
                                              .dump());
  EXPECT_EQ(geo_plan["balanced"], true) << geo_plan.dump();
  ASSERT_EQ(geo_plan["bars"].size(), 4u);
  for (const json& bar : geo_plan["bars"]) {
    for (const json& p : bar["polyline"]) {
      EXPECT_GE(p.value("x", 0.0), 13.4 - 1e-7);
      EXPECT_LE(p.value("x", 0.0), 13.401 + 1e-7);
      EXPECT_GE(p.value("y", 0.0), 52.5 - 1e-7);
      EXPECT_LE(p.value("y", 0.0), 52.501 + 1e-7);
    }
  }
  // An open yard: no obstacle, planned about its virtual one.
  const json yard = Post("/v1/regions", ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/open_yard.geojson"));
  EXPECT_EQ(yard.value("obstacles", 0), 0) << yard.dump();
  EXPECT_EQ(yard.value("holeVertices", 0), 0) << yard.dump();
  const json plan = Post("/v1/plans", json({{"regionId", yard["id"]}, {"agents", 4}, {"targetVertices", 4000}}).dump());
  EXPECT_EQ(plan["workloads"].size(), 4u);
  EXPECT_EQ(plan["balanced"], true) << plan.dump();
}

class HttpLimitsTest : public HttpTest {
  ServerConfig TestConfigFor() override {
    ServerConfig c = TestConfig(FreshDataDir("http_limits"));
    c.max_sessions = 1;
    return c;
  }
};

TEST_F(HttpLimitsTest, TooManySessionsIs429) {
  const std::string id =
      Post("/v1/regions", ReadFile(std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson"))["id"];
  const std::string body = json({{"regionId", id}, {"agents", {{{"id", "a"}}}}}).dump();
  Post("/v1/sessions", body);
  ExpectError(Post("/v1/sessions", body, 429), 429, "RESOURCE_EXHAUSTED", "sessions");
}

}  // namespace
}  // namespace covplan::testing
