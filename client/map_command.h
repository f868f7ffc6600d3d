// `covplan map` run here: a region mapped conformally onto an annulus, its summary printed (or
// JSON as the server's), the mesh, the annulus mesh or the map written on request.
//
//   MapArgs args;  args.region = "yard.geojson";
//   int code = RunMap(args, std::cout, std::cerr);
#ifndef COVPLAN_CLIENT_MAP_COMMAND_H_
#define COVPLAN_CLIENT_MAP_COMMAND_H_

#include <ostream>
#include <string>

namespace covplan {

struct MapArgs {
  std::string region;
  int vertices = 20000;
  bool json = false;
  bool quiet = false;
  std::string export_mesh, export_map, save_map;
};

int RunMap(const MapArgs& args, std::ostream& out, std::ostream& err);

}  // namespace covplan

#endif  // COVPLAN_CLIENT_MAP_COMMAND_H_
