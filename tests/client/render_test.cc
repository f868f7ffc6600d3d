// `covplan render`: every figure is well-formed SVG (parsed as XML) holding what it should: one
// trajectory path per agent, one polyline per bar, a legend, a scale bar and axes.
#include "render.h"

#include <fstream>
#include <map>
#include <sstream>

#include <gtest/gtest.h>
#include <boost/property_tree/ptree.hpp>
#include <boost/property_tree/xml_parser.hpp>
#include <nlohmann/json.hpp>

#include "cli.h"

namespace covplan {
namespace {

namespace pt = boost::property_tree;

std::string Example(const char* name) { return std::string(COVPLAN_SOURCE_DIR) + "/examples/" + name; }

// Element counts by tag and by class attribute ("path.trajectory").
std::map<std::string, int> Count(const pt::ptree& node) {
  std::map<std::string, int> counts;
  for (const auto& [tag, child] : node) {
    if (tag == "<xmlattr>") continue;
    ++counts[tag];
    if (auto cls = child.get_optional<std::string>("<xmlattr>.class")) ++counts[tag + "." + *cls];
    for (const auto& [k, v] : Count(child)) counts[k] += v;
  }
  return counts;
}

std::map<std::string, int> Render(RenderArgs args) {
  args.output = ::testing::TempDir() + "/covplan_render_" + args.what + ".svg";
  std::ostringstream out, err;
  EXPECT_EQ(RunRender(args, out, err), 0) << err.str();
  pt::ptree tree;
  std::ifstream in(args.output);
  pt::read_xml(in, tree);  // throws on malformed XML
  EXPECT_EQ(tree.count("svg"), 1u);
  return Count(tree);
}

TEST(RenderTest, PartitionHasOnePathPerTrajectoryAndOnePolylinePerBar) {
  RenderArgs args;
  args.region = Example("case_study.geojson");
  args.what = "partition";
  args.agents = 5;
  const auto n = Render(args);
  EXPECT_EQ(n.at("path.trajectory"), 5);
  EXPECT_EQ(n.at("polyline.bar"), 5);
  EXPECT_EQ(n.at("line.bar"), 5);  // the bars in the annulus
  EXPECT_EQ(n.at("path.centroid"), 5);
  EXPECT_GE(n.at("g.legend"), 1);
  EXPECT_GE(n.at("g.scale-bar"), 1);
  EXPECT_GE(n.at("g.axes"), 2);
  EXPECT_EQ(n.at("circle.annulus"), 2);
}

TEST(RenderTest, PartitionFromAPlanFile) {
  const std::string plan = ::testing::TempDir() + "/covplan_render_plan.json";
  {
    std::ostringstream out, err;
    ASSERT_EQ(RunCli({"covplan", "plan", Example("case_study.geojson"), "--agents", "3", "--vertices", "3000",
                      "--k-star", "2", "--t-eps", "4", "--json"},
                     out, err),
              0)
        << err.str();
    std::ofstream(plan) << out.str();
  }
  RenderArgs args;
  args.region = Example("case_study.geojson");
  args.plan = plan;
  const auto n = Render(args);
  EXPECT_EQ(n.at("path.trajectory"), 3);
  EXPECT_EQ(n.at("polyline.bar"), 3);
}

// A site with several obstacles: a polyline per bar piece (the plan's, from its file), and each
// further obstacle's slit drawn in the annulus.
TEST(RenderTest, PartitionOfAWarehouseDrawsEveryBarPieceAndEverySlit) {
  const std::string plan = ::testing::TempDir() + "/covplan_render_warehouse.json";
  std::ostringstream out, err;
  ASSERT_EQ(RunCli({"covplan", "plan", Example("warehouse.geojson"), "--agents", "6", "--vertices", "6000", "--k-star",
                    "4", "--json"},
                   out, err),
            0)
      << err.str();
  std::ofstream(plan) << out.str();
  // The pieces the plan file holds: each bar's polyline and its further pieces.
  const nlohmann::json j = nlohmann::json::parse(out.str());
  int pieces = 0;
  for (const nlohmann::json& bar : j["bars"])
    pieces += 1 + static_cast<int>(bar.value("morePieces", nlohmann::json::array()).size());
  RenderArgs args;
  args.region = Example("warehouse.geojson");
  args.plan = plan;
  args.vertices = 6000;
  const auto n = Render(args);
  EXPECT_EQ(n.at("line.bar"), 6);
  EXPECT_GT(pieces, 6);  // the racks cut the bars
  EXPECT_EQ(n.at("polyline.bar"), pieces);
  EXPECT_EQ(n.at("polyline.slit"), 11);
  EXPECT_EQ(n.at("path.trajectory"), 6);
}

TEST(RenderTest, RegionMapAndCompareFigures) {
  RenderArgs args;
  args.region = Example("case_study.geojson");
  args.density = Example("case_study_density.json");
  args.what = "region";
  auto n = Render(args);
  EXPECT_GT(n.at("g.density"), 0);
  EXPECT_GT(n.at("rect"), 1000);  // the colour map's cells
  EXPECT_EQ(n.at("g.colorbar"), 1);
  EXPECT_EQ(n.at("path.obstacle"), 1);
  EXPECT_GE(n.at("g.scale-bar"), 1);

  args.what = "map";
  n = Render(args);
  EXPECT_EQ(n.at("g.mesh"), 1);
  EXPECT_EQ(n.at("g.annulus-mesh"), 1);
  EXPECT_EQ(n.at("g.legend"), 1);
  EXPECT_GE(n.at("g.scale-bar"), 1);
  EXPECT_GT(n.at("path"), 2 * 5000);  // every triangle on both sides
  EXPECT_EQ(n.at("g.colorbar"), 1);

  args.what = "compare";
  args.agents = 3;
  n = Render(args);
  EXPECT_EQ(n.at("path.trajectory"), 4 * 3);
  EXPECT_EQ(n.at("polyline.bar"), 2 * 3);  // the two sectorial strategies have bars
  EXPECT_EQ(n.at("g.legend"), 4);
}

TEST(RenderTest, PngIsTheSameFigureRasterised) {
  RenderArgs args;
  args.region = Example("case_study.geojson");
  args.what = "region";
  args.output = ::testing::TempDir() + "/covplan_render_region.png";
  std::ostringstream out, err;
  ASSERT_EQ(RunRender(args, out, err), 0) << err.str();
  std::ifstream in(args.output, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  ASSERT_GT(bytes.size(), 24u);
  EXPECT_EQ(bytes.substr(0, 8), "\x89PNG\r\n\x1a\n");
  // IHDR: width and height, big-endian, 1.5 times the SVG's 820 x 600.
  auto be32 = [&](size_t at) {
    return (static_cast<unsigned char>(bytes[at]) << 24) | (static_cast<unsigned char>(bytes[at + 1]) << 16) |
           (static_cast<unsigned char>(bytes[at + 2]) << 8) | static_cast<unsigned char>(bytes[at + 3]);
  };
  EXPECT_EQ(be32(16), 1230u);
  EXPECT_EQ(be32(20), 900u);
}

TEST(RenderTest, BadArgumentsAreUsageErrors) {
  std::ostringstream out, err;
  RenderArgs args;
  args.region = Example("case_study.geojson");
  args.what = "everything";
  args.output = "x.svg";
  EXPECT_EQ(RunRender(args, out, err), kExitUsage);
  EXPECT_NE(err.str().find("--what"), std::string::npos);
  args.what = "region";
  args.output = "picture.bmp";
  EXPECT_EQ(RunRender(args, out, err), kExitUsage);
  EXPECT_NE(err.str().find("-o"), std::string::npos);
  args.output = "-";
  args.plan = Example("yard.geojson");
  args.what = "partition";
  EXPECT_EQ(RunRender(args, out, err), kExitUsage);
  EXPECT_NE(err.str().find("not the output of covplan plan --json"), std::string::npos) << err.str();
}

}  // namespace
}  // namespace covplan
