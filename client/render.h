// `covplan render`: the figures the paper uses to explain the method, as SVG (or PNG, rasterised
// from the same SVG by librsvg). A figure has a
// legend, a scale bar and axes in metres; colours follow viridis (its lightness rises
// monotonically, so figures read in greyscale) and agents differ by marker and dash too.
//   region     the region and obstacle, the density as a colour map
//   map        the mesh coloured by |mu| beside its annulus image
//   partition  the plan in the annulus (bars, agents, centroids) and in the region (bar
//              preimages, agents, centroids, trajectories)
//   compare    the four strategies on one region, with imbalance, cost and path length
//
//   int code = RunRender(args, std::cout, std::cerr);
#ifndef COVPLAN_CLIENT_RENDER_H_
#define COVPLAN_CLIENT_RENDER_H_

#include <optional>
#include <ostream>
#include <string>

#include "covplan/coverage/planner.h"

namespace covplan {

struct RenderArgs {
  std::string region;   // GeoJSON file
  std::string plan;     // a `covplan plan --json` file (partition); empty: planned here
  std::string density;  // density file; empty: uniform
  std::string what = "partition";
  std::string output;   // FILE.svg, FILE.png, or - for SVG on stdout
  int vertices = 3000;  // mesh of the map drawn (and of plans made here)
  int agents = 4;       // for plans made here
  // A partition taken from elsewhere (a live session's frames), and the region as GeoJSON text
  // (used instead of reading `region` when set).
  std::optional<CoveragePlan> given_plan;
  std::string region_geojson;
};

// Exit codes as RunCli.
int RunRender(const RenderArgs& args, std::ostream& out, std::ostream& err);

}  // namespace covplan

#endif  // COVPLAN_CLIENT_RENDER_H_
