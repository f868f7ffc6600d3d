#include "cli.h"

#include <cstdio>
#include <memory>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "covplan/api/convert.h"
#include "covplan/mesh/mesh_io.h"
#include "plan_command.h"
#include "progress.h"
#include "region_input.h"
#include "remote_commands.h"
#include "render.h"

namespace covplan {

int ExitCodeFor(const absl::Status& status) {
  switch (status.code()) {
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kNotFound:
    case absl::StatusCode::kOutOfRange:
      return kExitUsage;
    default:
      return kExitFailure;
  }
}

int Fail(std::ostream& err, const absl::Status& status) {
  err << "covplan: error: " << status.message() << "\n";
  return ExitCodeFor(status);
}

namespace {

void PrintMapSummary(std::ostream& out, const std::string& input, const AnnulusMap& map) {
  const MapStats& s = map.stats();
  char line[256];
  out << "region      " << input << "\n";
  std::snprintf(line, sizeof line, "mesh        %d vertices, %d triangles (%d boundary ears split)\n", s.vertices,
                s.triangles, s.split_triangles);
  out << line;
  std::snprintf(line, sizeof line, "modulus     L* = %.10g   bracket [%.10g, %.10g]\n", s.modulus.value,
                s.modulus.lower, s.modulus.upper);
  out << line;
  std::snprintf(line, sizeof line, "annulus     inner radius %.6g, outer radius 1\n", map.inner_radius());
  out << line;
  std::snprintf(line, sizeof line, "distortion  |mu| mean %.3g, p95 %.3g, max %.3g; flipped triangles %d\n",
                s.distortion.mean, s.distortion.p95, s.distortion.max, s.distortion.flipped);
  out << line;
  for (const NarrowPart& p : map.narrow_parts()) {
    std::snprintf(line, sizeof line,
                  "narrow part of the %s at (%.2f, %.2f): %.2f m wide, %.2f m deep, swept lengthwise\n",
                  p.ring == kOuter ? "fence" : "obstacle", p.location.x(), p.location.y(), p.width, p.depth);
    out << line;
  }
  std::snprintf(line, sizeof line, "time        %.3f s:", s.seconds);
  out << line;
  for (const auto& [name, seconds] : s.stages) {
    std::snprintf(line, sizeof line, " %s %.3f", name.c_str(), seconds);
    out << line;
  }
  out << "\n";
}

struct MapArgs {
  std::string region;
  int vertices = 20000;
  bool json = false;
  bool quiet = false;
  std::string export_mesh, export_map, save_map;
};

int RunMap(const MapArgs& args, std::ostream& out, std::ostream& err) {
  absl::StatusOr<RegionInput> input = ReadRegionInput(args.region);
  if (!input.ok()) return Fail(err, input.status());
  MapOptions options;
  options.mesh.target_vertices = args.vertices;
  ProgressBar bar(err, args.quiet);
  options.progress = [&bar](std::string_view stage, double fraction) {
    bar.Update(stage, fraction);
    return true;
  };
  absl::StatusOr<AnnulusMap> map = MapRegionInput(*input, options);
  bar.Finish();
  if (!map.ok()) return Fail(err, map.status());
  if (!args.export_mesh.empty()) {
    const std::string off = FormatOff(map->WorldMesh(), "covplan mesh of " + args.region);
    if (absl::Status s = WriteFile(args.export_mesh, off); !s.ok()) return Fail(err, s);
  }
  if (!args.export_map.empty()) {
    const std::string comment =
        absl::StrCat("covplan annulus map of ", args.region, "\nvertices are tau(mesh vertices); modulus ",
                     map->modulus(), ", inner radius ", map->inner_radius());
    if (absl::Status s = WriteFile(args.export_map, FormatOff(map->AnnulusMesh(), comment)); !s.ok()) {
      return Fail(err, s);
    }
  }
  if (!args.save_map.empty()) {
    if (absl::Status s = map->Save(args.save_map); !s.ok()) return Fail(err, s);
  }
  if (args.json) {
    out << MessageToJson(MapSummaryToProto("", args.vertices, *map)) << "\n";  // as the server's
  } else {
    PrintMapSummary(out, args.region, *map);
  }
  return kExitOk;
}

}  // namespace

int RunCli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  CLI::App app{"covplan: coverage plans for robot fleets in regions with an obstacle", "covplan"};
  app.require_subcommand(1);
  app.fallthrough();  // --server, --quiet also after the subcommand (inherited by every subcommand)
  app.set_version_flag("--version", "covplan 0.1.0");

  MapArgs map_args;
  CLI::App* map = app.add_subcommand("map", "Map a region conformally onto a round annulus");
  map->add_option("REGION", map_args.region, "GeoJSON region (- for stdin) or an OFF/OBJ mesh")->required();
  map->add_option("--vertices", map_args.vertices, "Target mesh vertex count (GeoJSON input)")
      ->check(CLI::Range(16, 20000000));
  map->add_option("--export-mesh", map_args.export_mesh, "Write the mesh (OFF, world coordinates)");
  map->add_option("--export-map", map_args.export_map, "Write the mesh in annulus coordinates (OFF)");
  map->add_option("--save-map", map_args.save_map, "Write the map in covplan's binary format");

  PlanArgs plan_args;
  PlanOptions& po = plan_args.options;
  CLI::App* plan = app.add_subcommand("plan", "Plan coverage of a region by N agents");
  plan->add_option("REGION", plan_args.region, "GeoJSON region (- for stdin) or an OFF/OBJ mesh")->required();
  plan->add_option("--agents", po.agents, "Number of agents N")->required()->check(CLI::Range(1, 1024));
  plan->add_option("--density", plan_args.density, "Density JSON file (default uniform)");
  plan->add_option("--strategy", plan_args.strategy, "sectorial, sectorial-cbf, voronoi-mapped or voronoi")
      ->capture_default_str();
  plan->add_option("--search", plan_args.search, "computed (balanced partitions computed) or literal (the paper's)")
      ->capture_default_str();
  plan->add_option("--placement", plan_args.placement,
                   "world (each agent at its sector's world-cost minimiser in the site) or annulus (the paper's)")
      ->capture_default_str();
  plan->add_option("--arrival-tolerance", po.arrival_tolerance,
                   "Converged: every agent within this many metres of its target")
      ->capture_default_str();
  plan->add_option("--separation", po.separation, "Least gap between two agents' bodies at their targets, metres")
      ->capture_default_str();
  plan->add_option("--k-star", po.k_star, "Samples (computed) or rotations (literal) of the search (K*)")
      ->capture_default_str();
  plan->add_option("--t-eps", po.t_eps, "Time per rotation of the literal search (T_eps)")->capture_default_str();
  plan->add_option("--k-psi", po.k_psi, "Bar gain")->capture_default_str();
  plan->add_option("--k-p", po.k_p, "Agent gain")->capture_default_str();
  plan->add_option("--dt", po.dt, "Time step (default 0.05; steps are implicit, any is stable)");
  plan->add_option("--max-time", po.max_time, "Longest final run (default K* x T_eps)");
  plan->add_option("--max-speed", po.max_speed, "Fastest an agent moves, metres per time unit (0: no limit)")
      ->capture_default_str();
  plan->add_option("--start", plan_args.start, "JSON file with the agents' start positions [[x, y], ...]");
  plan->add_option("--vertices", plan_args.vertices, "Target mesh vertex count (GeoJSON input)")
      ->check(CLI::Range(16, 20000000));
  plan->add_option("--robot-radius", plan_args.robot_radius,
                   "Robots' radius, metres: plan in the region shrunk by it (default 0)");

  RemoteContext remote;
  app.add_option("--server", remote.server, "covplan-server address host:port (default: work locally)")
      ->envname("COVPLAN_SERVER");
  app.add_flag("--tls", remote.tls, "TLS to the server (verified with the system's CAs, or --ca)")
      ->envname("COVPLAN_TLS");
  app.add_option("--ca", remote.ca, "PEM file of the CA that signed the server's certificate (implies --tls)")
      ->envname("COVPLAN_CA")
      ->check(CLI::ExistingFile);
  app.add_option("--api-key", remote.api_key, "API key sent on every call (better: COVPLAN_API_KEY)")
      ->envname("COVPLAN_API_KEY");
  app.add_flag("--quiet,-q", remote.quiet, "No progress bar");
  map->add_flag("--json", remote.json, "Print one JSON object");
  plan->add_flag("--json", remote.json, "Print one JSON object");

  CLI::App* region = app.add_subcommand("region", "Regions on the server: upload, list, show, delete");
  region->require_subcommand(1);
  std::string file, id;
  bool build_map = false;
  CLI::App* region_upload = region->add_subcommand("upload", "Upload a GeoJSON region; prints its id");
  region_upload->add_option("FILE", file, "GeoJSON file, - for stdin")->required();
  region_upload->add_flag("--build-map", build_map, "Build the map now instead of on first use");
  CLI::App* region_list = region->add_subcommand("list", "List the stored regions");
  CLI::App* region_show = region->add_subcommand("show", "Print a region's canonical GeoJSON");
  region_show->add_option("ID", id, "Region id")->required();
  CLI::App* region_delete = region->add_subcommand("delete", "Delete a region and its maps");
  region_delete->add_option("ID", id, "Region id")->required();
  bool to_world = false;
  int points_vertices = 0;
  CLI::App* region_points = region->add_subcommand("points", "Map points through tau (or tau^-1 with --to-world)");
  region_points->add_option("ID", id, "Region id")->required();
  region_points->add_option("FILE", file, "JSON array [[x, y], ...], - for stdin")->required();
  bool to_input = false, from_input = false;
  region_points->add_flag("--to-world", to_world, "Annulus points to the world (default: world to the annulus)");
  region_points->add_flag("--to-input", to_input, "Local metres to the region's input CRS (longitude/latitude, ...)");
  region_points->add_flag("--from-input", from_input, "The region's input CRS to local metres");
  region_points->add_option("--vertices", points_vertices, "Mesh size of the map (default: the server's)");

  CLI::App* density = app.add_subcommand("density", "Densities on the server: upload, list, delete");
  density->require_subcommand(1);
  CLI::App* density_upload = density->add_subcommand("upload", "Upload a density file; prints its id");
  density_upload->add_option("FILE", file, "Density JSON file, - for stdin")->required();
  CLI::App* density_list = density->add_subcommand("list", "List the stored densities");
  CLI::App* density_delete = density->add_subcommand("delete", "Delete a density");
  density_delete->add_option("ID", id, "Density id")->required();

  SessionArgs session_args;
  CLI::App* session = app.add_subcommand("session", "Live sessions on the server: start, list, stop");
  session->require_subcommand(1);
  CLI::App* session_start = session->add_subcommand("start", "Start a live session; prints its id");
  session_start->add_option("REGION", session_args.region, "Region id or GeoJSON file")->required();
  session_start->add_option("--agent", session_args.agents, "An agent: ID or ID=X,Y (repeatable)");
  session_start->add_option("--agents", session_args.count, "N more agents a1..aN at the depot")
      ->check(CLI::Range(0, 1024));
  session_start->add_option("--density", session_args.density, "Density file or density id");
  session_start->add_option("--strategy", session_args.strategy, "sectorial (default) or sectorial-cbf");
  session_start->add_option("--rate", session_args.rate_hz, "Frames per second (default 10)");
  session_start->add_option("--time-scale", session_args.time_scale, "Dynamics time per second (default 1)");
  session_start->add_option("--lost-after", session_args.lost_after_s, "Seconds of silence before an agent is lost");
  session_start->add_option("--max-speed", session_args.max_speed, "Setpoint speed limit, m/s (default 2)");
  session_start->add_option("--robot-radius", session_args.robot_radius,
                            "Robots' radius, metres: the session runs in the region shrunk by it");
  SessionUpdateArgs update_args;
  CLI::App* session_update = session->add_subcommand("update", "Change a running session: one of the options");
  session_update->add_option("ID", id, "Session id")->required();
  session_update->add_option("--join", update_args.join, "An agent joins: ID or ID=X,Y");
  session_update->add_option("--leave", update_args.leave, "An agent leaves: its id");
  session_update->add_option("--density", update_args.density, "A new density: file or density id");
  session_update->add_option("--k-psi", update_args.k_psi, "New bar gain");
  session_update->add_option("--k-p", update_args.k_p, "New agent gain");
  CLI::App* session_list = session->add_subcommand("list", "List the running sessions");
  CLI::App* session_stop = session->add_subcommand("stop", "Stop a session");
  session_stop->add_option("ID", id, "Session id")->required();

  RenderArgs render_args;
  CLI::App* render =
      app.add_subcommand("render", "Draw a region, its map, a plan's partition or a strategy comparison (SVG or PNG)");
  render->add_option("REGION", render_args.region, "GeoJSON region (- for stdin); not with --session");
  render->add_option("--what", render_args.what, "region, map, partition or compare")->capture_default_str();
  render->add_option("--plan", render_args.plan, "A covplan plan --json file (partition; default: plan here)");
  render->add_option("--density", render_args.density, "Density JSON file (default uniform)");
  render->add_option("--agents", render_args.agents, "Agents of a plan made here")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  render->add_option("--vertices", render_args.vertices, "Mesh size of the map drawn")
      ->check(CLI::Range(16, 2000000))
      ->capture_default_str();
  render->add_option("-o,--output", render_args.output, "FILE.svg or FILE.png, or - for SVG on stdout")->required();
  std::string render_session;
  int render_frames = 20;
  render->add_option("--session", render_session,
                     "Draw a live session's partition (needs --server; REGION is then a label)");
  render->add_option("--frames", render_frames, "Frames of the session to gather trajectories over")
      ->capture_default_str();

  int frames = 0;
  CLI::App* watch = app.add_subcommand("watch", "Watch a live session (a refreshing view on a terminal)");
  watch->add_option("SESSION", id, "Session id")->required();
  watch->add_option("--frames", frames, "Stop after this many frames (default: until the session ends)");
  std::string positions;
  CLI::App* drive = app.add_subcommand("drive", "Drive a session from a file of measured positions");
  drive->add_option("SESSION", id, "Session id")->required();
  drive->add_option("--positions", positions, "JSON lines of {\"reports\": [...]}, one per frame; - for stdin")
      ->required();
  for (CLI::App* sub : {region_upload, region_list, region_show, region_points, density_upload, density_list,
                        session_start, session_update, session_list, watch, drive}) {
    sub->add_flag("--json", remote.json, "Print JSON");
  }

  // CLI11 would only say "a subcommand is required"; name the unknown one instead.
  if (args.size() > 1 && !args[1].empty() && args[1][0] != '-') {
    try {
      app.get_subcommand(args[1]);
    } catch (const CLI::OptionNotFound&) {
      err << "covplan: error: unknown command '" << args[1] << "' (run with --help for the commands)\n";
      return kExitUsage;
    }
  }
  std::vector<std::string> reversed(args.rbegin(), args.rend() - (args.empty() ? 0 : 1));
  try {
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    // --help and --version arrive as "errors" with exit code 0; CLI11 prints the right page.
    if (e.get_exit_code() == 0) return app.exit(e, out, err);
    err << "covplan: error: " << e.what() << " (run with --help for usage)\n";
    return kExitUsage;
  }
  map_args.json = plan_args.json = remote.json;
  map_args.quiet = plan_args.quiet = remote.quiet;
  const bool local = remote.server.empty();
  // Against a server, a mesh size not given is the server's default.
  if (!local && map->count("--vertices") == 0) map_args.vertices = 0;
  if (!local && plan->count("--vertices") == 0) plan_args.vertices = 0;
  if (map->parsed())
    return local ? RunMap(map_args, out, err) : RunRemoteMap(remote, map_args.region, map_args.vertices, out, err);
  if (plan->parsed()) return local ? RunPlan(plan_args, out, err) : RunRemotePlan(remote, plan_args, out, err);
  if (render->parsed()) {
    if (render_session.empty() && render_args.region.empty()) {
      err << "covplan: error: REGION: missing (a GeoJSON file, or --session ID)\n";
      return kExitUsage;
    }
    if (!render_session.empty()) {
      if (local) {
        err << "covplan: error: --session: needs a server (--server host:port or COVPLAN_SERVER)\n";
        return kExitUsage;
      }
      absl::StatusOr<SessionPicture> picture = FetchSessionPicture(remote, render_session, render_frames);
      if (!picture.ok()) return Fail(err, picture.status());
      render_args.what = "partition";
      render_args.given_plan = std::move(picture->plan);
      render_args.region_geojson = std::move(picture->region_geojson);
    }
    return RunRender(render_args, out, err);
  }
  if (local) {
    err << "covplan: error: --server: this command needs a server (--server host:port or COVPLAN_SERVER)\n";
    return kExitUsage;
  }
  if (region_upload->parsed()) return RunRegionUpload(remote, file, build_map, out, err);
  if (region_list->parsed()) return RunRegionList(remote, out, err);
  if (region_show->parsed()) return RunRegionShow(remote, id, out, err);
  if (region_delete->parsed()) return RunRegionDelete(remote, id, out, err);
  if (density_upload->parsed()) return RunDensityUpload(remote, file, out, err);
  if (density_list->parsed()) return RunDensityList(remote, out, err);
  if (density_delete->parsed()) return RunDensityDelete(remote, id, out, err);
  if (session_start->parsed()) return RunSessionStart(remote, session_args, out, err);
  if (session_list->parsed()) return RunSessionList(remote, out, err);
  if (session_update->parsed()) return RunSessionUpdate(remote, id, update_args, out, err);
  if (region_points->parsed()) {
    if (to_world + to_input + from_input > 1) {
      return Fail(
          err, absl::InvalidArgumentError("region points: give at most one of --to-world, --to-input, --from-input"));
    }
    const v1::MapPointsRequest::Direction direction = to_world     ? v1::MapPointsRequest::TO_WORLD
                                                      : to_input   ? v1::MapPointsRequest::TO_INPUT
                                                      : from_input ? v1::MapPointsRequest::FROM_INPUT
                                                                   : v1::MapPointsRequest::TO_ANNULUS;
    return RunRegionPoints(remote, id, file, direction, points_vertices, out, err);
  }
  if (session_stop->parsed()) return RunSessionStop(remote, id, out, err);
  if (watch->parsed()) return RunWatch(remote, id, frames, out, err);
  if (drive->parsed()) return RunDrive(remote, id, positions, out, err);
  return kExitUsage;
}

}  // namespace covplan
