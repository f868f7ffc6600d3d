// The covplan CLI's commands that talk to a covplan-server (--server host:port or COVPLAN_SERVER):
// regions, densities, map summaries (with the build's progress), plans and live sessions
// (start, stop, list, watch, drive). Output is a short text for people, or JSON (--json) for
// scripts; errors are one line on stderr and exit 1 (runtime) or 2 (bad input).
//
//   RemoteContext remote{"127.0.0.1:50051", false, false};
//   int code = RunRegionUpload(remote, "yard.geojson", false, std::cout, std::cerr);
#ifndef COVPLAN_CLIENT_REMOTE_COMMANDS_H_
#define COVPLAN_CLIENT_REMOTE_COMMANDS_H_

#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "covplan/v1/covplan.pb.h"
#include "plan_command.h"

namespace covplan {

struct RemoteContext {
  std::string server;   // host:port
  bool tls = false;     // TLS to the server (the system's roots, or `ca`)
  std::string ca;       // PEM file of the CA that signed the server's certificate (implies tls)
  std::string api_key;  // sent as "authorization: Bearer <key>" on every call
  bool json = false;
  bool quiet = false;  // no progress bar
  double deadline_s = 600;
};

// A region argument: a region id ("rgn_...") as it is, or a GeoJSON file ("-" for stdin) that is
// uploaded first. Sets *id.
int ResolveRegion(const RemoteContext& remote, const std::string& region, std::string* id, std::ostream& err);

int RunRegionUpload(const RemoteContext& remote, const std::string& file, bool build_map, std::ostream& out,
                    std::ostream& err);
int RunRegionList(const RemoteContext& remote, std::ostream& out, std::ostream& err);
int RunRegionShow(const RemoteContext& remote, const std::string& id, std::ostream& out, std::ostream& err);
int RunRegionDelete(const RemoteContext& remote, const std::string& id, std::ostream& out, std::ostream& err);
// The map summary, following the build's progress stream (a bar on a terminal).
int RunRemoteMap(const RemoteContext& remote, const std::string& region, int vertices, std::ostream& out,
                 std::ostream& err);

int RunDensityUpload(const RemoteContext& remote, const std::string& file, std::ostream& out, std::ostream& err);
int RunDensityList(const RemoteContext& remote, std::ostream& out, std::ostream& err);
int RunDensityDelete(const RemoteContext& remote, const std::string& id, std::ostream& out, std::ostream& err);

// `covplan plan` against a server: the same output as the local plan.
int RunRemotePlan(const RemoteContext& remote, const PlanArgs& args, std::ostream& out, std::ostream& err);

struct SessionArgs {
  std::string region;
  std::vector<std::string> agents;  // "id" or "id=x,y"
  int count = 0;                    // or N agents named a1..aN at the depot
  std::string density;              // density file, or a density id ("dns_...")
  std::string strategy;
  double rate_hz = 0, time_scale = 0, lost_after_s = 0, max_speed = 0;
  double robot_radius = 0;         // metres
  bool input_coordinates = false;  // positions and the density in the region's input CRS
};
int RunSessionStart(const RemoteContext& remote, const SessionArgs& args, std::ostream& out, std::ostream& err);
struct SessionUpdateArgs {
  std::string join;     // "id" or "id=x,y"
  std::string leave;    // agent id
  std::string density;  // density file or density id
  std::optional<double> k_psi, k_p;
  bool input_coordinates = false;  // the join's position and the density in the region's input CRS
  bool pause = false, emergency_stop = false, resume = false;
  std::vector<std::string> agent_ids;  // whom pause, emergency_stop and resume name (none: all)
};
// Exactly one of join, leave, density, gains, pause, emergency_stop, resume.
int RunSessionUpdate(const RemoteContext& remote, const std::string& id, const SessionUpdateArgs& args,
                     std::ostream& out, std::ostream& err);
// The points in `file` (a JSON array [[x, y], ...]) through `direction` (TO_ANNULUS: tau,
// TO_WORLD: tau^-1, TO_INPUT / FROM_INPUT: local metres and the region's input CRS): a JSON array
// of [x, y], or with --json the MapPointsResponse in the API's JSON.
int RunRegionPoints(const RemoteContext& remote, const std::string& id, const std::string& file,
                    v1::MapPointsRequest::Direction direction, int vertices, std::ostream& out, std::ostream& err);
int RunSessionStop(const RemoteContext& remote, const std::string& id, std::ostream& out, std::ostream& err);
int RunSessionList(const RemoteContext& remote, std::ostream& out, std::ostream& err);
// frames: stop after this many (0: until the session ends or Ctrl-C).
int RunWatch(const RemoteContext& remote, const std::string& id, int frames, std::ostream& out, std::ostream& err);
// positions: JSON lines (or one JSON array) of {"reports": [{"agentId", "position": {x, y}}]},
// sent one per frame received.
int RunDrive(const RemoteContext& remote, const std::string& id, const std::string& positions, std::ostream& out,
             std::ostream& err);

// What `covplan render --session` draws: the session's region (GeoJSON) and its partition as a
// plan, with trajectories gathered over `frames` frames (bars, setpoints, centroids, workloads of
// the last one; cost_mapped is the frame's annulus cost J / total mass, cost_world NaN).
struct SessionPicture {
  std::string region_geojson;
  CoveragePlan plan;
};
absl::StatusOr<SessionPicture> FetchSessionPicture(const RemoteContext& remote, const std::string& id, int frames);

}  // namespace covplan

#endif  // COVPLAN_CLIENT_REMOTE_COMMANDS_H_
