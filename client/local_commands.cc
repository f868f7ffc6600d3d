// The commands that run here, or on the server with --server: map, plan, render (cli_command.h).
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "cli.h"
#include "cli_command.h"
#include "map_command.h"
#include "plan_command.h"
#include "remote_commands.h"
#include "render.h"

namespace covplan {
namespace {

void AddMap(CLI::App& app, RemoteContext& remote, std::vector<CliCommand>* commands) {
  auto args = std::make_shared<MapArgs>();
  CLI::App* map = app.add_subcommand("map", "Map a region conformally onto a round annulus");
  map->add_option("REGION", args->region, "GeoJSON region (- for stdin) or an OFF/OBJ mesh")->required();
  map->add_option("--vertices", args->vertices, "Target mesh vertex count (GeoJSON input)")
      ->check(CLI::Range(16, 20000000));
  map->add_option("--export-mesh", args->export_mesh, "Write the mesh (OFF, world coordinates)");
  map->add_option("--export-map", args->export_map, "Write the mesh in annulus coordinates (OFF)");
  map->add_option("--save-map", args->save_map, "Write the map in covplan's binary format");
  map->add_flag("--json", remote.json, "Print one JSON object");
  commands->push_back({map, false, [map, args, &remote](std::ostream& out, std::ostream& err) {
                         args->json = remote.json;
                         args->quiet = remote.quiet;
                         if (remote.server.empty()) return RunMap(*args, out, err);
                         // Against a server, a mesh size not given is the server's default.
                         return RunRemoteMap(remote, args->region, map->count("--vertices") ? args->vertices : 0, out,
                                             err);
                       }});
}

void AddPlan(CLI::App& app, RemoteContext& remote, std::vector<CliCommand>* commands) {
  auto args = std::make_shared<PlanArgs>();
  PlanOptions& po = args->options;
  CLI::App* plan = app.add_subcommand("plan", "Plan coverage of a region by N agents");
  plan->add_option("REGION", args->region, "GeoJSON region (- for stdin) or an OFF/OBJ mesh")->required();
  plan->add_option("--agents", po.agents, "Number of agents N")->required()->check(CLI::Range(1, 1024));
  plan->add_option("--density", args->density, "Density JSON file (default uniform)");
  plan->add_option("--strategy", args->strategy, "sectorial, sectorial-cbf, voronoi-mapped or voronoi")
      ->capture_default_str();
  plan->add_option("--search", args->search, "computed (balanced partitions computed) or literal (the paper's)")
      ->capture_default_str();
  plan->add_option("--placement", args->placement,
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
  plan->add_option("--start", args->start, "JSON file with the agents' start positions [[x, y], ...]");
  plan->add_option("--vertices", args->vertices, "Target mesh vertex count (GeoJSON input)")
      ->check(CLI::Range(16, 20000000));
  plan->add_option("--robot-radius", args->robot_radius,
                   "Robots' radius, metres: plan in the region shrunk by it (default 0)");
  plan->add_flag("--json", remote.json, "Print one JSON object");
  plan->add_flag("--input-coordinates", args->input_coordinates,
                 "--start, --density and the plan's positions in the region's own CRS (longitude/latitude, ...), "
                 "not local metres");
  commands->push_back({plan, false, [plan, args, &remote](std::ostream& out, std::ostream& err) {
                         args->json = remote.json;
                         args->quiet = remote.quiet;
                         if (remote.server.empty()) return RunPlan(*args, out, err);
                         if (plan->count("--vertices") == 0) args->vertices = 0;  // the server's default
                         return RunRemotePlan(remote, *args, out, err);
                       }});
}

void AddRender(CLI::App& app, RemoteContext& remote, std::vector<CliCommand>* commands) {
  struct Args {
    RenderArgs render;
    std::string session;
    int frames = 20;
  };
  auto args = std::make_shared<Args>();
  RenderArgs& r = args->render;
  CLI::App* render =
      app.add_subcommand("render", "Draw a region, its map, a plan's partition or a strategy comparison (SVG or PNG)");
  render->add_option("REGION", r.region, "GeoJSON region (- for stdin); not with --session");
  render->add_option("--what", r.what, "region, map, partition or compare")->capture_default_str();
  render->add_option("--plan", r.plan, "A covplan plan --json file (partition; default: plan here)");
  render->add_option("--density", r.density, "Density JSON file (default uniform)");
  render->add_option("--agents", r.agents, "Agents of a plan made here")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  render->add_option("--vertices", r.vertices, "Mesh size of the map drawn")
      ->check(CLI::Range(16, 2000000))
      ->capture_default_str();
  render->add_option("-o,--output", r.output, "FILE.svg or FILE.png, or - for SVG on stdout")->required();
  render->add_option("--session", args->session,
                     "Draw a live session's partition (needs --server; REGION is then a label)");
  render->add_option("--frames", args->frames, "Frames of the session to gather trajectories over")
      ->capture_default_str();
  commands->push_back({render, false, [args, &remote](std::ostream& out, std::ostream& err) {
                         RenderArgs& r = args->render;
                         if (args->session.empty() && r.region.empty()) {
                           err << "covplan: error: REGION: missing (a GeoJSON file, or --session ID)\n";
                           return kExitUsage;
                         }
                         if (!args->session.empty()) {
                           if (remote.server.empty()) {
                             err << "covplan: error: --session: needs a server (--server host:port or "
                                    "COVPLAN_SERVER)\n";
                             return kExitUsage;
                           }
                           absl::StatusOr<SessionPicture> picture =
                               FetchSessionPicture(remote, args->session, args->frames);
                           if (!picture.ok()) return Fail(err, picture.status());
                           r.what = "partition";
                           r.given_plan = std::move(picture->plan);
                           r.region_geojson = std::move(picture->region_geojson);
                         }
                         return RunRender(r, out, err);
                       }});
}

}  // namespace

void AddLocalCommands(CLI::App& app, RemoteContext& remote, std::vector<CliCommand>* commands) {
  AddMap(app, remote, commands);
  AddPlan(app, remote, commands);
  AddRender(app, remote, commands);
}

}  // namespace covplan
