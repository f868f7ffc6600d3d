// `covplan session ...` and `covplan render --session`: live sessions on the server.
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

using remote::DeleteById;
using remote::Json;
using remote::ListAll;
using remote::ParseAgent;
using remote::Remote;
using remote::SetDensity;

int RunSessionStart(const RemoteContext& context, const SessionArgs& args, std::ostream& out, std::ostream& err) {
  v1::CreateSessionRequest request;
  if (int code = ResolveRegion(context, args.region, request.mutable_region_id(), err); code != kExitOk) return code;
  for (const std::string& a : args.agents) {
    if (absl::Status s = ParseAgent(a, "--agent", request.add_agents()); !s.ok()) return Fail(err, s);
  }
  for (int i = 0; i < args.count; ++i) request.add_agents()->set_id(absl::StrCat("a", i + 1));
  if (!args.density.empty()) {
    if (absl::Status s = SetDensity(args.density, &request); !s.ok()) return Fail(err, s);
  }
  request.set_strategy(args.strategy);
  request.set_rate_hz(args.rate_hz);
  request.set_time_scale(args.time_scale);
  request.set_lost_after_s(args.lost_after_s);
  request.set_max_speed(args.max_speed);
  request.set_robot_radius(args.robot_radius);
  request.set_input_coordinates(args.input_coordinates);
  Remote remote(context);
  v1::Session session;
  if (absl::Status s = remote.Check(remote.sessions->CreateSession(remote.Context().get(), request, &session));
      !s.ok()) {
    return Fail(err, s);
  }
  out << (context.json ? Json(session) : session.id()) << "\n";
  return kExitOk;
}

int RunSessionUpdate(const RemoteContext& context, const std::string& id, const SessionUpdateArgs& args,
                     std::ostream& out, std::ostream& err) {
  v1::UpdateSessionRequest request;
  request.set_id(id);
  request.set_input_coordinates(args.input_coordinates);
  const int given = !args.join.empty() + !args.leave.empty() + !args.density.empty() + (args.k_psi || args.k_p) +
                    args.pause + args.emergency_stop + args.resume;
  if (given != 1) {
    return Fail(err, absl::InvalidArgumentError("update: give exactly one of --join, --leave, --density, "
                                                "--k-psi/--k-p, --pause, --emergency-stop, --resume"));
  }
  if (!args.agent_ids.empty() && !(args.pause || args.emergency_stop || args.resume)) {
    return Fail(err,
                absl::InvalidArgumentError("--agent-ids: names whom --pause, --emergency-stop or --resume act on"));
  }
  if (args.pause || args.emergency_stop) {
    for (const std::string& a : args.agent_ids) request.mutable_pause()->add_agent_ids(a);
    request.mutable_pause()->set_emergency(args.emergency_stop);
  } else if (args.resume) {
    for (const std::string& a : args.agent_ids) request.mutable_resume()->add_agent_ids(a);
    request.mutable_resume();
  } else if (!args.join.empty()) {
    if (absl::Status s = ParseAgent(args.join, "--join", request.mutable_join()); !s.ok()) return Fail(err, s);
  } else if (!args.leave.empty()) {
    request.set_leave(args.leave);
  } else if (!args.density.empty()) {
    if (absl::Status s = SetDensity(args.density, &request); !s.ok()) return Fail(err, s);
  } else {
    if (args.k_psi) request.mutable_gains()->set_k_psi(*args.k_psi);
    if (args.k_p) request.mutable_gains()->set_k_p(*args.k_p);
  }
  Remote remote(context);
  v1::Session session;
  if (absl::Status s = remote.Check(remote.sessions->UpdateSession(remote.Context().get(), request, &session));
      !s.ok()) {
    return Fail(err, s);
  }
  if (context.json) {
    out << Json(session) << "\n";
  } else {
    out << session.id() << " revision " << session.revision() << "\n";
  }
  return kExitOk;
}

int RunSessionStop(const RemoteContext& context, const std::string& id, std::ostream& out, std::ostream& err) {
  Remote remote(context);
  return DeleteById(remote, id, "stopped", out, err,
                    [&](grpc::ClientContext* c, const v1::DeleteRequest& r, google::protobuf::Empty* e) {
                      return remote.sessions->DeleteSession(c, r, e);
                    });
}

int RunSessionList(const RemoteContext& context, std::ostream& out, std::ostream& err) {
  Remote remote(context);
  return ListAll<v1::ListSessionsResponse>(
      remote,
      [&](grpc::ClientContext* c, const v1::ListRequest& r, v1::ListSessionsResponse* p) {
        return remote.sessions->ListSessions(c, r, p);
      },
      [](const v1::ListSessionsResponse& page) { return page.sessions(); },
      [](const v1::Session& s) {
        return absl::StrCat(s.id(), "  region ", s.spec().region_id(), "  ", s.spec().agents_size(), " agents  ",
                            s.spec().rate_hz(), " Hz  revision ", s.revision());
      },
      out, err);
}

absl::StatusOr<SessionPicture> FetchSessionPicture(const RemoteContext& context, const std::string& id, int frames) {
  Remote remote(context);
  v1::GetSessionRequest get;
  get.set_id(id);
  v1::Session session;
  if (absl::Status s = remote.Check(remote.sessions->GetSession(remote.Context().get(), get, &session)); !s.ok()) {
    return s;
  }
  v1::GetRegionRequest region_request;
  region_request.set_id(session.spec().region_id());
  v1::Region region;
  if (absl::Status s = remote.Check(remote.regions->GetRegion(remote.Context().get(), region_request, &region));
      !s.ok()) {
    return s;
  }
  v1::WatchSessionRequest watch;
  watch.set_id(id);
  auto ctx = remote.Context(true);
  auto reader = remote.sessions->WatchSession(ctx.get(), watch);
  std::map<std::string, std::vector<Eigen::Vector2d>> tracks;
  v1::Frame frame, last;
  int seen = 0;
  while (seen < std::max(1, frames) && reader->Read(&frame)) {
    for (const v1::AgentState& a : frame.agents()) {
      if (a.mode() == v1::AGENT_ACTIVE) tracks[a.id()].emplace_back(a.position().x(), a.position().y());
    }
    last = frame;
    ++seen;
  }
  ctx->TryCancel();
  reader->Finish().ok();
  if (seen == 0) return absl::UnavailableError(absl::StrCat("session ", id, " sent no frame"));
  SessionPicture picture;
  picture.region_geojson = region.geojson();
  CoveragePlan& plan = picture.plan;
  const int n = last.bars_size();
  plan.agents = n;
  plan.imbalance = last.imbalance();
  plan.strategy = ParseStrategy(session.spec().strategy()).value_or(Strategy::kSectorial);
  plan.cost_world = std::nan("");  // a frame has the annulus cost only
  plan.cost_mapped = last.cost();
  plan.total_mass = last.total_mass();
  std::vector<std::string> order;
  for (const v1::AgentState& a : last.agents()) {
    if (a.mode() == v1::AGENT_ACTIVE) order.push_back(a.id());
  }
  for (const v1::BarState& b : last.bars()) {
    const int agent = static_cast<int>(std::find(order.begin(), order.end(), b.agent_id()) - order.begin());
    PlanBar bar{b.angle(), agent, {FromPoints(b.polyline())}};
    for (const v1::Polyline& piece : b.more_pieces()) bar.pieces.push_back(FromPoints(piece.points()));
    plan.bars.push_back(std::move(bar));
  }
  plan.positions.resize(order.size(), 2);
  plan.centroids.resize(order.size(), 2);
  plan.workloads.resize(order.size());
  plan.path_lengths.resize(order.size());
  int i = 0;
  for (const v1::AgentState& a : last.agents()) {
    if (a.mode() != v1::AGENT_ACTIVE) continue;
    plan.positions.row(i) << a.position().x(), a.position().y();
    plan.centroids.row(i) << a.target().x(), a.target().y();
    plan.workloads[i] = a.workload();
    const std::vector<Eigen::Vector2d>& track = tracks[a.id()];
    Eigen::MatrixX2d path(track.size(), 2);
    double length = 0;
    for (size_t k = 0; k < track.size(); ++k) {
      path.row(k) = track[k].transpose();
      if (k > 0) length += (track[k] - track[k - 1]).norm();
    }
    plan.paths.push_back(path);
    plan.path_lengths[i] = length;
    ++i;
  }
  return picture;
}

}  // namespace covplan
