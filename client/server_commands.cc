// The commands that need a server: region, density, session, watch, drive (cli_command.h).
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "cli.h"
#include "cli_command.h"
#include "covplan/v1/covplan.pb.h"
#include "remote_commands.h"

namespace covplan {
namespace {

// A command's arguments, shared by its flags and its run.
struct IdArgs {
  std::string id, file;
};

void Add(std::vector<CliCommand>* commands, CLI::App* app, std::function<int(std::ostream&, std::ostream&)> run) {
  commands->push_back({app, true, std::move(run)});
}

void AddRegion(CLI::App& app, RemoteContext& remote, std::vector<CliCommand>* commands) {
  CLI::App* region = app.add_subcommand("region", "Regions on the server: upload, list, show, delete");
  region->require_subcommand(1);

  struct Upload {
    std::string file;
    bool build_map = false;
  };
  auto upload = std::make_shared<Upload>();
  CLI::App* upload_app = region->add_subcommand("upload", "Upload a GeoJSON region; prints its id");
  upload_app->add_option("FILE", upload->file, "GeoJSON file, - for stdin")->required();
  upload_app->add_flag("--build-map", upload->build_map, "Build the map now instead of on first use");
  upload_app->add_flag("--json", remote.json, "Print JSON");
  Add(commands, upload_app, [upload, &remote](std::ostream& out, std::ostream& err) {
    return RunRegionUpload(remote, upload->file, upload->build_map, out, err);
  });

  CLI::App* list = region->add_subcommand("list", "List the stored regions");
  list->add_flag("--json", remote.json, "Print JSON");
  Add(commands, list, [&remote](std::ostream& out, std::ostream& err) { return RunRegionList(remote, out, err); });

  auto show = std::make_shared<IdArgs>();
  CLI::App* show_app = region->add_subcommand("show", "Print a region's canonical GeoJSON");
  show_app->add_option("ID", show->id, "Region id")->required();
  show_app->add_flag("--json", remote.json, "Print JSON");
  Add(commands, show_app,
      [show, &remote](std::ostream& out, std::ostream& err) { return RunRegionShow(remote, show->id, out, err); });

  auto del = std::make_shared<IdArgs>();
  CLI::App* delete_app = region->add_subcommand("delete", "Delete a region and its maps");
  delete_app->add_option("ID", del->id, "Region id")->required();
  Add(commands, delete_app,
      [del, &remote](std::ostream& out, std::ostream& err) { return RunRegionDelete(remote, del->id, out, err); });

  struct Points {
    std::string id, file;
    bool to_world = false, to_input = false, from_input = false;
    int vertices = 0;
  };
  auto points = std::make_shared<Points>();
  CLI::App* points_app = region->add_subcommand("points", "Map points through tau (or tau^-1 with --to-world)");
  points_app->add_option("ID", points->id, "Region id")->required();
  points_app->add_option("FILE", points->file, "JSON array [[x, y], ...], - for stdin")->required();
  points_app->add_flag("--to-world", points->to_world, "Annulus points to the world (default: world to the annulus)");
  points_app->add_flag("--to-input", points->to_input,
                       "Local metres to the region's input CRS (longitude/latitude, ...)");
  points_app->add_flag("--from-input", points->from_input, "The region's input CRS to local metres");
  points_app->add_option("--vertices", points->vertices, "Mesh size of the map (default: the server's)");
  points_app->add_flag("--json", remote.json, "Print JSON");
  Add(commands, points_app, [points, &remote](std::ostream& out, std::ostream& err) {
    const Points& p = *points;
    if (p.to_world + p.to_input + p.from_input > 1) {
      return Fail(
          err, absl::InvalidArgumentError("region points: give at most one of --to-world, --to-input, --from-input"));
    }
    const v1::MapPointsRequest::Direction direction = p.to_world     ? v1::MapPointsRequest::TO_WORLD
                                                      : p.to_input   ? v1::MapPointsRequest::TO_INPUT
                                                      : p.from_input ? v1::MapPointsRequest::FROM_INPUT
                                                                     : v1::MapPointsRequest::TO_ANNULUS;
    return RunRegionPoints(remote, p.id, p.file, direction, p.vertices, out, err);
  });
}

void AddDensity(CLI::App& app, RemoteContext& remote, std::vector<CliCommand>* commands) {
  CLI::App* density = app.add_subcommand("density", "Densities on the server: upload, list, delete");
  density->require_subcommand(1);

  auto upload = std::make_shared<IdArgs>();
  CLI::App* upload_app = density->add_subcommand("upload", "Upload a density file; prints its id");
  upload_app->add_option("FILE", upload->file, "Density JSON file, - for stdin")->required();
  upload_app->add_flag("--json", remote.json, "Print JSON");
  Add(commands, upload_app, [upload, &remote](std::ostream& out, std::ostream& err) {
    return RunDensityUpload(remote, upload->file, out, err);
  });

  CLI::App* list = density->add_subcommand("list", "List the stored densities");
  list->add_flag("--json", remote.json, "Print JSON");
  Add(commands, list, [&remote](std::ostream& out, std::ostream& err) { return RunDensityList(remote, out, err); });

  auto del = std::make_shared<IdArgs>();
  CLI::App* delete_app = density->add_subcommand("delete", "Delete a density");
  delete_app->add_option("ID", del->id, "Density id")->required();
  Add(commands, delete_app,
      [del, &remote](std::ostream& out, std::ostream& err) { return RunDensityDelete(remote, del->id, out, err); });
}

void AddSession(CLI::App& app, RemoteContext& remote, std::vector<CliCommand>* commands) {
  CLI::App* session = app.add_subcommand("session", "Live sessions on the server: start, list, stop");
  session->require_subcommand(1);

  auto start = std::make_shared<SessionArgs>();
  CLI::App* start_app = session->add_subcommand("start", "Start a live session; prints its id");
  start_app->add_option("REGION", start->region, "Region id or GeoJSON file")->required();
  start_app->add_option("--agent", start->agents, "An agent: ID or ID=X,Y (repeatable)");
  start_app->add_option("--agents", start->count, "N more agents a1..aN at the depot")->check(CLI::Range(0, 1024));
  start_app->add_option("--density", start->density, "Density file or density id");
  start_app->add_option("--strategy", start->strategy, "sectorial (default) or sectorial-cbf");
  start_app->add_option("--rate", start->rate_hz, "Frames per second (default 10)");
  start_app->add_option("--time-scale", start->time_scale, "Dynamics time per second (default 1)");
  start_app->add_option("--lost-after", start->lost_after_s, "Seconds of silence before an agent is lost");
  start_app->add_option("--max-speed", start->max_speed, "Setpoint speed limit, m/s (default 2)");
  start_app->add_option("--robot-radius", start->robot_radius,
                        "Robots' radius, metres: the session runs in the region shrunk by it");
  start_app->add_flag("--input-coordinates", start->input_coordinates,
                      "--agent positions and --density in the region's own CRS (longitude/latitude, ...)");
  start_app->add_flag("--json", remote.json, "Print JSON");
  Add(commands, start_app,
      [start, &remote](std::ostream& out, std::ostream& err) { return RunSessionStart(remote, *start, out, err); });

  struct Update {
    std::string id;
    SessionUpdateArgs args;
  };
  auto update = std::make_shared<Update>();
  CLI::App* update_app = session->add_subcommand("update", "Change a running session: one of the options");
  update_app->add_option("ID", update->id, "Session id")->required();
  update_app->add_option("--join", update->args.join, "An agent joins: ID or ID=X,Y");
  update_app->add_option("--leave", update->args.leave, "An agent leaves: its id");
  update_app->add_option("--density", update->args.density, "A new density: file or density id");
  update_app->add_option("--k-psi", update->args.k_psi, "New bar gain");
  update_app->add_option("--k-p", update->args.k_p, "New agent gain");
  update_app->add_flag("--pause", update->args.pause, "Pause (every agent, or --agent-ids): setpoints brake and hold");
  update_app->add_flag("--emergency-stop", update->args.emergency_stop, "Stop at once (every agent, or --agent-ids)");
  update_app->add_flag("--resume", update->args.resume, "Resume paused or stopped agents (every one, or --agent-ids)");
  update_app->add_option("--agent-ids", update->args.agent_ids, "Agents --pause, --emergency-stop or --resume act on")
      ->delimiter(',');
  update_app->add_flag("--input-coordinates", update->args.input_coordinates,
                       "--join's position and --density in the region's own CRS (longitude/latitude, ...)");
  update_app->add_flag("--json", remote.json, "Print JSON");
  Add(commands, update_app, [update, &remote](std::ostream& out, std::ostream& err) {
    return RunSessionUpdate(remote, update->id, update->args, out, err);
  });

  CLI::App* list = session->add_subcommand("list", "List the running sessions");
  list->add_flag("--json", remote.json, "Print JSON");
  Add(commands, list, [&remote](std::ostream& out, std::ostream& err) { return RunSessionList(remote, out, err); });

  auto stop = std::make_shared<IdArgs>();
  CLI::App* stop_app = session->add_subcommand("stop", "Stop a session");
  stop_app->add_option("ID", stop->id, "Session id")->required();
  Add(commands, stop_app,
      [stop, &remote](std::ostream& out, std::ostream& err) { return RunSessionStop(remote, stop->id, out, err); });
}

void AddWatchAndDrive(CLI::App& app, RemoteContext& remote, std::vector<CliCommand>* commands) {
  struct Watch {
    std::string id;
    int frames = 0;
  };
  auto watch = std::make_shared<Watch>();
  CLI::App* watch_app = app.add_subcommand("watch", "Watch a live session (a refreshing view on a terminal)");
  watch_app->add_option("SESSION", watch->id, "Session id")->required();
  watch_app->add_option("--frames", watch->frames, "Stop after this many frames (default: until the session ends)");
  watch_app->add_flag("--json", remote.json, "Print JSON");
  Add(commands, watch_app, [watch, &remote](std::ostream& out, std::ostream& err) {
    return RunWatch(remote, watch->id, watch->frames, out, err);
  });

  auto drive = std::make_shared<IdArgs>();  // file: the positions
  CLI::App* drive_app = app.add_subcommand("drive", "Drive a session from a file of measured positions");
  drive_app->add_option("SESSION", drive->id, "Session id")->required();
  drive_app->add_option("--positions", drive->file, "JSON lines of {\"reports\": [...]}, one per frame; - for stdin")
      ->required();
  drive_app->add_flag("--json", remote.json, "Print JSON");
  Add(commands, drive_app, [drive, &remote](std::ostream& out, std::ostream& err) {
    return RunDrive(remote, drive->id, drive->file, out, err);
  });
}

}  // namespace

void AddRemoteCommands(CLI::App& app, RemoteContext& remote, std::vector<CliCommand>* commands) {
  AddRegion(app, remote, commands);
  AddDensity(app, remote, commands);
  AddSession(app, remote, commands);
  AddWatchAndDrive(app, remote, commands);
}

}  // namespace covplan
