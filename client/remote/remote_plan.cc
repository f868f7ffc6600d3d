// `covplan plan --server`: a plan made by the server, printed as the local plan is.
#include "remote_commands.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "cli.h"
#include "covplan/api/convert.h"
#include "covplan/mesh/mesh_io.h"
#include "covplan/v1/covplan.grpc.pb.h"
#include "progress.h"
#include "remote/remote_call.h"

namespace covplan {

using remote::Json;
using remote::ReadInput;
using remote::Remote;
using remote::SetDensity;

int RunRemotePlan(const RemoteContext& context, const PlanArgs& args, std::ostream& out, std::ostream& err) {
  std::string region;
  if (int code = ResolveRegion(context, args.region, &region, err); code != kExitOk) return code;
  v1::CreatePlanRequest request;
  request.set_region_id(region);
  request.set_agents(args.options.agents);
  request.set_strategy(args.strategy);
  request.set_target_vertices(args.vertices);
  if (!args.density.empty()) {
    if (absl::Status s = SetDensity(args.density, &request); !s.ok()) return Fail(err, s);
  }
  if (!args.start.empty()) {
    absl::StatusOr<std::string> text = ReadInput(args.start);
    if (!text.ok()) return Fail(err, text.status());
    absl::StatusOr<Eigen::MatrixX2d> start = ParseStartJson(*text);
    if (!start.ok())
      return Fail(err, absl::InvalidArgumentError(absl::StrCat(args.start, ": ", start.status().message())));
    for (Eigen::Index i = 0; i < start->rows(); ++i) *request.add_start() = ToPoint(start->row(i).transpose());
  }
  const PlanOptions defaults;
  const PlanOptions& o = args.options;
  v1::PlanParameters* p = request.mutable_parameters();
  p->set_k_star(o.k_star);
  p->set_t_eps(o.t_eps);
  p->set_k_psi(o.k_psi);
  p->set_k_p(o.k_p);
  if (o.dt != defaults.dt) p->set_dt(o.dt);
  if (o.max_time != defaults.max_time) p->set_max_time(o.max_time);
  if (o.max_speed != defaults.max_speed) p->set_max_speed(o.max_speed);
  if (args.search != "computed") p->set_search(args.search);
  if (args.placement != "world") p->set_placement(args.placement);
  if (o.arrival_tolerance != defaults.arrival_tolerance) p->set_arrival_tolerance(o.arrival_tolerance);
  if (o.separation != defaults.separation) p->set_separation(o.separation);
  request.set_robot_radius(args.robot_radius);
  request.set_input_coordinates(args.input_coordinates);
  Remote remote(context);
  auto ctx = remote.Context();
  auto reader = remote.plans->StreamPlan(ctx.get(), request);
  ProgressBar bar(err, context.quiet);
  v1::PlanProgress progress;
  v1::Plan plan;
  while (reader->Read(&progress)) {
    bar.Update(progress.stage(), progress.fraction());
    if (progress.has_plan()) plan = progress.plan();
  }
  bar.Finish();
  if (absl::Status s = remote.Check(reader->Finish()); !s.ok()) return Fail(err, s);
  const CoveragePlan local = PlanFromProto(plan);
  if (context.json) {
    out << Json(plan) << "\n";
  } else {
    PrintPlanSummary(out, args, local);
  }
  WarnIfMissed(err, local);
  return kExitOk;
}

}  // namespace covplan
