#include "cli.h"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "covplan/conformal/annulus_map.h"
#include "covplan/mesh/mesh_io.h"
#include "server/lonlat_site.h"
#include "testing/regions.h"

namespace covplan {
namespace {

struct CliRun {
  int code;
  std::string out, err;
};

CliRun Cli(std::vector<std::string> args) {
  args.insert(args.begin(), "covplan");
  std::ostringstream out, err;
  const int code = RunCli(args, out, err);
  return {code, out.str(), err.str()};
}

std::string Yard() { return std::string(COVPLAN_SOURCE_DIR) + "/examples/yard.geojson"; }

std::string WriteTemp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  EXPECT_TRUE(WriteFile(path, text).ok());
  return path;
}

TEST(CliMap, PrintsTheJsonContract) {
  const CliRun run = Cli({"map", Yard(), "--vertices", "3000", "--json"});
  ASSERT_EQ(run.code, kExitOk) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  for (const char* key : {"modulus", "modulusLower", "modulusUpper", "vertices", "triangles", "flippedTriangles",
                          "beltramiMean", "beltramiP95", "beltramiMax", "seconds", "stages"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_LE(j["modulusLower"].get<double>(), j["modulus"].get<double>());
  EXPECT_LE(j["modulus"].get<double>(), j["modulusUpper"].get<double>());
  EXPECT_EQ(j["flippedTriangles"], 0);
  EXPECT_GT(j["vertices"].get<int>(), 2000);
  bool has_mesh_stage = false;  // stages: a list of {name, seconds}, as the server's
  for (const auto& stage : j["stages"]) has_mesh_stage = has_mesh_stage || stage["name"] == "mesh";
  EXPECT_TRUE(has_mesh_stage);
  EXPECT_GT(j["seconds"].get<double>(), 0);
}

TEST(CliMap, PrintsAHumanSummary) {
  const CliRun run = Cli({"map", Yard(), "--vertices", "2000"});
  ASSERT_EQ(run.code, kExitOk) << run.err;
  EXPECT_NE(run.out.find("modulus     L* = "), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("flipped triangles 0"), std::string::npos) << run.out;
}

TEST(CliMap, BadInputExitsWithTwoAndOneLineNamingTheProblem) {
  const std::string outside = WriteTemp(
      "outside.geojson", R"({"type":"Polygon","coordinates":[[[0,0],[1,0],[1,1],[0,1]],[[3,3],[4,3],[4,4]]]})");
  const std::string garbage = WriteTemp("garbage.geojson", "{]");
  const std::string quad = WriteTemp("quad.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"map", outside}, "interior ring lies outside the exterior ring"},
      {{"map", garbage}, "not valid JSON"},
      {{"map", quad}, "only triangles are supported"},
      {{"map", "/nonexistent/region.geojson"}, "cannot open file"},
      {{"map", Yard(), "--vertices", "5"}, "--vertices"},
      {{"map"}, "REGION"},
      {{"frobnicate"}, "frobnicate"},
  };
  for (const auto& [args, needle] : cases) {
    const CliRun run = Cli(args);
    EXPECT_EQ(run.code, kExitUsage) << args.back();
    EXPECT_NE(run.err.find(needle), std::string::npos) << run.err;
    EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
    EXPECT_TRUE(run.out.empty());
  }
}

TEST(CliMap, ExportedMeshAndMapRoundTripThroughOffImport) {
  const std::string mesh_path = ::testing::TempDir() + "/yard_mesh.off";
  const std::string map_path = ::testing::TempDir() + "/yard_map.off";
  const CliRun run =
      Cli({"map", Yard(), "--vertices", "3000", "--json", "--export-mesh", mesh_path, "--export-map", map_path});
  ASSERT_EQ(run.code, kExitOk) << run.err;
  const nlohmann::json first = nlohmann::json::parse(run.out);

  absl::StatusOr<TriMesh> mesh = ReadMeshFile(mesh_path);
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  EXPECT_EQ(mesh->V.rows(), first["vertices"].get<int>());
  EXPECT_EQ(mesh->F.rows(), first["triangles"].get<int>());
  // Mapping the exported mesh as it is reproduces the modulus (same mesh, same equations).
  const CliRun again = Cli({"map", mesh_path, "--json"});
  ASSERT_EQ(again.code, kExitOk) << again.err;
  const nlohmann::json second = nlohmann::json::parse(again.out);
  EXPECT_EQ(second["vertices"], first["vertices"]);
  EXPECT_NEAR(second["modulus"].get<double>(), first["modulus"].get<double>(), 1e-10);

  absl::StatusOr<TriMesh> image = ReadMeshFile(map_path);
  ASSERT_TRUE(image.ok()) << image.status();
  EXPECT_EQ(image->F, mesh->F);
  const double r0 = first["innerRadius"].get<double>();
  for (Eigen::Index v = 0; v < image->V.rows(); ++v) {
    EXPECT_GE(image->V.row(v).norm(), r0 * (1 - 1e-12));
    EXPECT_LE(image->V.row(v).norm(), 1 + 1e-12);
  }
  // The image is itself an annulus mesh whose modulus is the map's (conformal invariance).
  const CliRun image_run = Cli({"map", map_path, "--json"});
  ASSERT_EQ(image_run.code, kExitOk) << image_run.err;
  EXPECT_NEAR(nlohmann::json::parse(image_run.out)["modulus"].get<double>(), first["modulus"].get<double>(),
              5e-3 * first["modulus"].get<double>());
}

TEST(CliMap, SavesTheBinaryMap) {
  const std::string path = ::testing::TempDir() + "/yard.cvpmap";
  ASSERT_EQ(Cli({"map", Yard(), "--vertices", "2000", "--save-map", path}).code, kExitOk);
  absl::StatusOr<AnnulusMap> map = AnnulusMap::Load(path);
  ASSERT_TRUE(map.ok()) << map.status();
  EXPECT_GT(map->modulus(), 0);
}

std::string Example(const std::string& name) { return std::string(COVPLAN_SOURCE_DIR) + "/examples/" + name; }

TEST(CliMap, ASiteWithManyObstaclesListsEachObstaclesSlit) {
  const CliRun run = Cli({"map", Example("warehouse.geojson"), "--vertices", "6000", "--json"});
  ASSERT_EQ(run.code, kExitOk) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  ASSERT_EQ(j["obstacles"].size(), 12u) << run.out;
  EXPECT_EQ(j["obstacles"][0].value("index", 0), 0);
  EXPECT_EQ(j["obstacles"][0]["slitRadius"], j["innerRadius"]);
  double last = j["innerRadius"].get<double>();
  for (size_t k = 1; k < 12; ++k) {
    const nlohmann::json& o = j["obstacles"][k];
    EXPECT_EQ(o["index"].get<int>(), static_cast<int>(k));
    // Along the row of racks, away from the centre one: nearer the fence's circle.
    EXPECT_GT(o["slitRadius"].get<double>(), last) << k;
    EXPECT_LT(o["slitRadius"].get<double>(), 1.0) << k;
    EXPECT_LT(o["angleFrom"].get<double>(), o["angleTo"].get<double>()) << k;
    last = o["slitRadius"].get<double>();
  }
  const CliRun text = Cli({"map", Example("campus.geojson"), "--vertices", "6000"});
  ASSERT_EQ(text.code, kExitOk) << text.err;
  EXPECT_NE(text.out.find("obstacle 6   slit at radius"), std::string::npos) << text.out;  // 6 buildings and a pond
  EXPECT_EQ(text.out.find("obstacle 7 "), std::string::npos) << text.out;  // the loading bay joins the fence
}

TEST(CliPlan, ASiteWithManyObstaclesIsPlannedWithBarsInPieces) {
  const CliRun run =
      Cli({"plan", Example("campus.geojson"), "--agents", "6", "--vertices", "6000", "--k-star", "6", "--json"});
  ASSERT_EQ(run.code, kExitOk) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  EXPECT_EQ(j["balanced"], true);
  EXPECT_EQ(j["collisions"], 0);
  ASSERT_EQ(j["bars"].size(), 6u);
  size_t pieces = 0;
  for (const nlohmann::json& bar : j["bars"]) {
    EXPECT_GE(bar["polyline"].size(), 2u);
    pieces += 1 + (bar.contains("morePieces") ? bar["morePieces"].size() : 0);
  }
  EXPECT_GT(pieces, 6u);  // the campus's buildings cut some bars
  // A strategy that moves agents in the annulus: balanced, its steps across slits round the
  // buildings in the site.
  const CliRun cbf = Cli({"plan", Example("campus.geojson"), "--agents", "4", "--vertices", "3000", "--strategy",
                          "sectorial-cbf", "--k-star", "4", "--json"});
  ASSERT_EQ(cbf.code, kExitOk) << cbf.err;
  const nlohmann::json c = nlohmann::json::parse(cbf.out);
  EXPECT_EQ(c["balanced"], true);
  EXPECT_EQ(c["collisions"], 0);
}

TEST(CliMap, ACentreInTheGeoJsonPicksTheObstacleOfTheInnerCircle) {
  // The campus with the pond (a keep-out zone) named as the centre instead of the largest building.
  std::ifstream in(Example("campus.geojson"));
  nlohmann::json campus = nlohmann::json::parse(in);
  campus["features"][0]["properties"]["centre"] = {78, 68};
  const std::string named = WriteTemp("campus_pond.geojson", campus.dump());
  const std::string mesh_path = ::testing::TempDir() + "/campus_pond_mesh.off";
  const std::string map_path = ::testing::TempDir() + "/campus_pond_map.off";
  const CliRun pond =
      Cli({"map", named, "--vertices", "3000", "--json", "--export-mesh", mesh_path, "--export-map", map_path});
  ASSERT_EQ(pond.code, kExitOk) << pond.err;
  const nlohmann::json b = nlohmann::json::parse(pond.out);
  ASSERT_EQ(b["obstacles"].size(), 7u);
  // The vertices on the inner circle are the pond's, in the world.
  absl::StatusOr<TriMesh> mesh = ReadMeshFile(mesh_path), image = ReadMeshFile(map_path);
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  ASSERT_TRUE(image.ok()) << image.status();
  const Region pond_ring =
      testing::MustRegion({testing::BoxPoints(0, 0, 200, 140), {{65, 60}, {85, 58}, {92, 70}, {80, 78}, {66, 74}}});
  const double r0 = b["innerRadius"].get<double>();
  int inner = 0;
  for (Eigen::Index v = 0; v < image->V.rows(); ++v) {
    if (std::abs(image->V.row(v).norm() - r0) > 1e-9) continue;
    ++inner;
    EXPECT_LT(DistanceToRing(pond_ring.hole, mesh->V.row(v).transpose()), 1e-6) << mesh->V.row(v);
  }
  EXPECT_GE(inner, 10);
  const CliRun plan = Cli({"plan", named, "--agents", "5", "--vertices", "3000", "--k-star", "6", "--json"});
  ASSERT_EQ(plan.code, kExitOk) << plan.err;
  EXPECT_EQ(nlohmann::json::parse(plan.out)["balanced"], true);
  // A centre in no obstacle is a usage error naming the property.
  campus["features"][0]["properties"]["centre"] = {70, 5};
  const CliRun bad = Cli({"map", WriteTemp("campus_bad.geojson", campus.dump()), "--vertices", "3000"});
  EXPECT_EQ(bad.code, kExitUsage);
  EXPECT_NE(bad.err.find("features[0].properties.centre: (70, 5) lies in no obstacle"), std::string::npos) << bad.err;
  EXPECT_EQ(bad.out, "");
}

TEST(CliPlan, AnOpenYardIsPlannedAboutItsVirtualObstacle) {
  const CliRun run =
      Cli({"plan", Example("open_yard.geojson"), "--agents", "5", "--vertices", "3000", "--k-star", "6", "--json"});
  ASSERT_EQ(run.code, kExitOk) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  EXPECT_EQ(j["balanced"], true);
  EXPECT_EQ(j["collisions"], 0);
  EXPECT_LT(j["imbalance"].get<double>(), 1e-9);
  EXPECT_EQ(j["bars"].size(), 5u);
}

TEST(CliPlan, PrintsTheJsonContract) {
  const std::string density = WriteTemp("mixture.json", R"({"type": "gaussian_mixture", "floor": 0.1,
      "components": [{"weight": 3000, "mean": [20, 55], "covariance": [[90, 20], [20, 60]]}]})");
  const CliRun run =
      Cli({"plan", Yard(), "--agents", "3", "--density", density, "--vertices", "2500", "--k-star", "6", "--json"});
  ASSERT_EQ(run.code, kExitOk) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  for (const char* key :
       {"strategy",   "searchMode",  "balanced", "massError", "agents",    "workloads", "imbalance",
        "costWorld",  "costMapped",  "bars",     "centroids", "positions", "paths",     "pathLengths",
        "collisions", "convergedAt", "kBest",    "seconds",   "search",    "dt",        "totalMass"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["strategy"], "sectorial");
  EXPECT_EQ(j["agents"], 3);
  ASSERT_EQ(j["workloads"].size(), 3u);
  ASSERT_EQ(j["bars"].size(), 3u);
  EXPECT_TRUE(j["bars"][0].contains("angle"));
  EXPECT_GE(j["bars"][0]["polyline"].size(), 2u);
  EXPECT_EQ(j["positions"].size(), 3u);
  EXPECT_EQ(j["paths"].size(), 3u);
  EXPECT_GT(j["search"].size(), 6u);  // 6 samples, then the refinement
  EXPECT_EQ(j["collisions"], 0);
  EXPECT_LT(j["imbalance"].get<double>(), 1e-12);
  EXPECT_EQ(j["balanced"], true);
  EXPECT_EQ(j["searchMode"], "computed");
  EXPECT_TRUE(j["convergedAt"].is_number());
  EXPECT_GE(j["kBest"].get<int>(), 1);
  EXPECT_LE(j["kBest"].get<int>(), static_cast<int>(j["search"].size()));
  EXPECT_EQ(j["search"][j["kBest"].get<int>() - 1]["costWorld"], j["costWorld"]);
  double sum = 0;
  for (const auto& w : j["workloads"]) sum += w.get<double>();
  EXPECT_NEAR(sum, j["totalMass"].get<double>(), 1e-9 * sum);
}

TEST(CliPlan, ADensityFileInTheApisJsonIsTheSameDensity) {
  const std::string file_format = WriteTemp("mixture_file.json", R"({"type": "gaussian_mixture", "floor": 0.1,
      "components": [{"weight": 3000, "mean": [20, 55], "covariance": [[90, 20], [20, 60]]}]})");
  const std::string api_format = WriteTemp("mixture_api.json", R"({"gaussianMixture": {"floor": 0.1,
      "components": [{"weight": 3000, "mean": {"x": 20, "y": 55}, "covariance": [90, 20, 20, 60]}]}})");
  std::vector<nlohmann::json> plans;
  for (const std::string& density : {file_format, api_format}) {
    const CliRun run =
        Cli({"plan", Yard(), "--agents", "3", "--density", density, "--vertices", "1500", "--k-star", "3", "--json"});
    ASSERT_EQ(run.code, kExitOk) << run.err;
    plans.push_back(nlohmann::json::parse(run.out));
  }
  EXPECT_EQ(plans[0]["totalMass"], plans[1]["totalMass"]);
  EXPECT_EQ(plans[0]["workloads"], plans[1]["workloads"]);
  const std::string bad = WriteTemp("bad_api.json", R"({"gaussianMixture": {"components": [{"weight": "x"}]}})");
  const CliRun run = Cli({"plan", Yard(), "--agents", "2", "--density", bad, "--vertices", "1500"});
  EXPECT_EQ(run.code, kExitUsage);
  EXPECT_NE(run.err.find("density"), std::string::npos) << run.err;
}

TEST(CliPlan, EveryStrategyAndAStartFile) {
  const std::string start = WriteTemp("start.json", "[[10, 10], [110, 10], [110, 60], [10, 60]]");
  for (const char* strategy : {"sectorial", "sectorial-cbf", "voronoi-mapped", "voronoi"}) {
    const CliRun run = Cli({"plan", Yard(), "--agents", "4", "--strategy", strategy, "--start", start, "--vertices",
                            "2000", "--k-star", "3", "--json"});
    ASSERT_EQ(run.code, kExitOk) << strategy << ": " << run.err;
    const nlohmann::json j = nlohmann::json::parse(run.out);
    EXPECT_EQ(j["strategy"], strategy);
    EXPECT_EQ(j["paths"][1]["points"][0]["x"].get<double>(), 110);  // the API JSON: paths are Polylines
    EXPECT_EQ(j["paths"][1]["points"][0]["y"].get<double>(), 10);
  }
}

// A site surveyed in longitude/latitude: with --input-coordinates the start file and the density
// are in degrees, and so is the plan printed; without it, degrees are metres off the site.
TEST(CliPlan, InputCoordinatesAreTheRegionsOwn) {
  const testing::Site site{11.5820, 48.1351};
  const std::string region = WriteTemp("munich_yard.geojson", testing::LonLatGeoJson(site));
  std::ostringstream start, density;
  start.precision(12);
  density.precision(12);
  start << "[";
  const std::vector<std::pair<double, double>> metres = {{10, 10}, {110, 10}, {110, 60}, {10, 60}};
  for (size_t i = 0; i < metres.size(); ++i) {
    const v1::Point p = site.LonLat(metres[i].first, metres[i].second);
    start << (i ? ", " : "") << "[" << p.x() << ", " << p.y() << "]";
  }
  start << "]";
  const v1::Point mean = site.LonLat(100, 60);
  density << R"({"type": "gaussian_mixture", "floor": 0.01, "components": [{"weight": 1000, "mean": [)" << mean.x()
          << ", " << mean.y() << R"(], "covariance": [[40, 0], [0, 40]]}]})";
  const std::string start_file = WriteTemp("start_degrees.json", start.str());
  const std::string density_file = WriteTemp("density_degrees.json", density.str());
  const CliRun run = Cli({"plan", region, "--agents", "4", "--start", start_file, "--density", density_file,
                          "--vertices", "2000", "--k-star", "3", "--input-coordinates", "--json"});
  ASSERT_EQ(run.code, kExitOk) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  EXPECT_EQ(j["balanced"], true);
  // Each path starts at its start, in degrees (to the round trip through the local frame).
  for (size_t i = 0; i < metres.size(); ++i) {
    const v1::Point p = site.LonLat(metres[i].first, metres[i].second);
    v1::Point got;
    got.set_x(j["paths"][i]["points"][0]["x"].get<double>());
    got.set_y(j["paths"][i]["points"][0]["y"].get<double>());
    EXPECT_LT(site.Metres(got, p), 1e-3) << i;
  }
  // The density's peak is in the north-east: the agent nearest it has the smallest sector there,
  // and every centroid lies on the site, in degrees.
  for (const auto& c : j["centroids"]) {
    EXPECT_GT(c["x"].get<double>(), site.lon0);
    EXPECT_LT(c["x"].get<double>(), site.LonLat(120, 0).x());
    EXPECT_GT(c["y"].get<double>(), site.lat0);
    EXPECT_LT(c["y"].get<double>(), site.LonLat(0, 70).y());
  }
  const CliRun metric = Cli({"plan", region, "--agents", "4", "--start", start_file, "--vertices", "2000", "--json"});
  EXPECT_EQ(metric.code, kExitUsage);
  EXPECT_NE(metric.err.find("start[0]"), std::string::npos) << metric.err;
}

TEST(CliPlan, PrintsAHumanSummary) {
  const CliRun run = Cli({"plan", Yard(), "--agents", "2", "--vertices", "2000", "--k-star", "4"});
  ASSERT_EQ(run.code, kExitOk) << run.err;
  EXPECT_NE(run.out.find("strategy sectorial"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("collisions  0"), std::string::npos) << run.out;
}

TEST(CliPlan, BadInputExitsWithTwoAndNamesTheField) {
  const std::string bad_density = WriteTemp("bad_density.json", R"({"type": "gaussian_mixture", "components": [
      {"weight": 1, "mean": [0, 0], "covariance": [[1, 3], [3, 1]]}]})");
  const std::string bad_start = WriteTemp("bad_start.json", "[[10, 10], [50, 44]]");
  const std::string short_start = WriteTemp("short_start.json", "[[10, 10]]");
  const std::string not_points = WriteTemp("not_points.json", "[[10, 10], [1]]");
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"--agents", "0"}, "--agents"},
      {{"--agents", "2", "--strategy", "lloyd"}, "--strategy: unknown strategy \"lloyd\""},
      {{"--agents", "2", "--k-star", "0"}, "--k-star: must be 1 to 3600, got 0"},
      {{"--agents", "2", "--search", "fast"}, "--search: unknown search \"fast\""},
      {{"--agents", "2", "--max-speed", "-1"}, "--max-speed: must be 0 (no limit) or a positive number"},
      {{"--agents", "2", "--t-eps", "-1"}, "--t-eps: must be a positive number"},
      {{"--agents", "2", "--density", bad_density},
       bad_density + ": density.components[0].covariance: is not positive definite"},
      {{"--agents", "2", "--density", "/nonexistent.json"}, "/nonexistent.json"},
      {{"--agents", "2", "--start", bad_start}, bad_start + ": start[1]"},
      {{"--agents", "2", "--start", short_start}, short_start + ": start: has 1 positions for 2 agents"},
      {{"--agents", "2", "--start", not_points}, not_points + ": start[1]: must be [x, y] with two numbers"},
      {{"--agents", "2", "--robot-radius", "-0.5"}, "--robot-radius: must be a non-negative number of metres"},
      // The 120 x 70 yard: a robot of 40 m radius fits nowhere in it.
      {{"--agents", "2", "--robot-radius", "40"}, "--robot-radius: a robot of radius 40 m does not fit anywhere"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = {"plan", Yard(), "--vertices", "1500"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    const CliRun run = Cli(args);
    EXPECT_EQ(run.code, kExitUsage) << c.message << "\n" << run.err;
    EXPECT_NE(run.err.find(c.message), std::string::npos) << "wanted: " << c.message << "\ngot: " << run.err;
    EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
    EXPECT_TRUE(run.out.empty());
  }
}

TEST(CliBinary, ExitCodesFromTheRealExecutable) {
  const std::string bin = COVPLAN_CLI_PATH;
  EXPECT_EQ(WEXITSTATUS(std::system((bin + " --help > /dev/null").c_str())), 0);
  EXPECT_EQ(WEXITSTATUS(std::system((bin + " map --help > /dev/null").c_str())), 0);
  EXPECT_EQ(WEXITSTATUS(std::system((bin + " map /nonexistent.geojson 2> /dev/null").c_str())), 2);
  EXPECT_EQ(WEXITSTATUS(std::system((bin + " map " + Yard() + " --vertices 1500 --json > /dev/null").c_str())), 0);
  EXPECT_EQ(WEXITSTATUS(std::system((bin + " plan " + Yard() + " --agents 0 2> /dev/null").c_str())), 2);
  EXPECT_EQ(WEXITSTATUS(std::system(("cat " + Yard() + " | " + bin + " map - --vertices 1500 > /dev/null").c_str())),
            0);
}

}  // namespace
}  // namespace covplan
