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

namespace covplan {
namespace {

absl::Status FromGrpc(const grpc::Status& s) {
  return absl::Status(static_cast<absl::StatusCode>(s.error_code()), s.error_message());
}

std::string Json(const google::protobuf::Message& m) { return MessageToJson(m); }

absl::StatusOr<std::string> ReadInput(const std::string& path) {
  if (path == "-") return std::string(std::istreambuf_iterator<char>(std::cin), std::istreambuf_iterator<char>());
  return ReadFile(path);
}

std::shared_ptr<grpc::ChannelCredentials> CredentialsFor(const RemoteContext& c) {
  if (!c.tls && c.ca.empty()) return grpc::InsecureChannelCredentials();
  grpc::SslCredentialsOptions options;
  if (!c.ca.empty()) {
    std::ifstream in(c.ca);
    std::stringstream pem;
    pem << in.rdbuf();
    options.pem_root_certs = pem.str();
  }
  return grpc::SslCredentials(options);
}

// Stubs on one channel to the server, and a context factory with the deadline and the API key.
struct Remote {
  explicit Remote(const RemoteContext& c)
      : context(c),
        channel(grpc::CreateChannel(c.server, CredentialsFor(c))),
        regions(v1::Regions::NewStub(channel)),
        densities(v1::Densities::NewStub(channel)),
        plans(v1::Plans::NewStub(channel)),
        sessions(v1::Sessions::NewStub(channel)) {}
  std::unique_ptr<grpc::ClientContext> Context(bool streaming = false) const {
    auto ctx = std::make_unique<grpc::ClientContext>();
    if (!context.api_key.empty()) ctx->AddMetadata("authorization", "Bearer " + context.api_key);
    if (!streaming) {
      ctx->set_deadline(std::chrono::system_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(context.deadline_s * 1000)));
    }
    return ctx;
  }
  // UNAVAILABLE gets the address in its message: the usual cause is a wrong --server.
  absl::Status Check(const grpc::Status& s) const {
    if (s.error_code() == grpc::StatusCode::UNAVAILABLE) {
      return absl::UnavailableError(absl::StrCat("server ", context.server, " unavailable: ", s.error_message()));
    }
    return FromGrpc(s);
  }
  const RemoteContext& context;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::Regions::Stub> regions;
  std::unique_ptr<v1::Densities::Stub> densities;
  std::unique_ptr<v1::Plans::Stub> plans;
  std::unique_ptr<v1::Sessions::Stub> sessions;
};

// Streams `text` in parts on an upload call, with the bytes sent on the progress bar.
template <typename Response, typename Open>
absl::Status StreamFile(const Remote& remote, const std::string& file, const std::string& text, bool build_map,
                        Open open, Response* response, std::ostream& err) {
  constexpr size_t kPart = 64 << 10;
  auto ctx = remote.Context();
  std::unique_ptr<grpc::ClientWriter<v1::UploadChunk>> writer = open(ctx.get(), response);
  ProgressBar bar(err, remote.context.quiet);
  for (size_t at = 0; at < text.size() || at == 0; at += kPart) {
    v1::UploadChunk chunk;
    chunk.set_data(text.substr(at, kPart));
    chunk.set_build_map(build_map && at == 0);
    if (!writer->Write(chunk)) break;  // the server ended the call: Finish says why
    bar.Update("upload", text.empty() ? 1.0 : std::min(1.0, static_cast<double>(at + kPart) / text.size()));
  }
  writer->WritesDone();
  bar.Finish();
  absl::Status s = remote.Check(writer->Finish());
  if (!s.ok() && s.code() == absl::StatusCode::kInvalidArgument) {
    return absl::InvalidArgumentError(absl::StrCat(file == "-" ? "<stdin>" : file, ": ", s.message()));
  }
  return s;
}

absl::Status Upload(const Remote& remote, const std::string& file, bool build_map, v1::Region* region,
                    std::ostream& err) {
  absl::StatusOr<std::string> text = ReadInput(file);
  if (!text.ok()) return text.status();
  return StreamFile(
      remote, file, *text, build_map,
      [&](grpc::ClientContext* ctx, v1::Region* r) { return remote.regions->UploadRegion(ctx, r); }, region, err);
}

absl::StatusOr<v1::DensitySpec> ReadDensity(const std::string& file) {
  absl::StatusOr<std::string> text = ReadInput(file);
  if (!text.ok()) return text.status();
  absl::StatusOr<DensityModel> model = ReadDensityJson(*text);
  if (!model.ok()) return absl::InvalidArgumentError(absl::StrCat(file, ": ", model.status().message()));
  return DensityToProto(*model);
}

// "id" or "id=x,y" (a world start position).
absl::Status ParseAgent(const std::string& text, const char* flag, v1::AgentSpec* agent) {
  const size_t eq = text.find('=');
  agent->set_id(text.substr(0, eq));
  if (eq == std::string::npos) return absl::OkStatus();
  double x = 0, y = 0;
  char tail = 0;
  if (std::sscanf(text.c_str() + eq + 1, "%lf,%lf%c", &x, &y, &tail) != 2) {
    return absl::InvalidArgumentError(absl::StrCat(flag, ": \"", text, "\" is not ID or ID=X,Y"));
  }
  agent->mutable_position()->set_x(x);
  agent->mutable_position()->set_y(y);
  return absl::OkStatus();
}

// Every page of a list call: one line per item, or (--json) one JSON array of them.
template <typename Page, typename Call, typename Items, typename Line>
int ListAll(const Remote& remote, Call call, Items items_of, Line line_of, std::ostream& out, std::ostream& err) {
  v1::ListRequest request;
  request.set_page_size(1000);
  nlohmann::json all = nlohmann::json::array();
  for (;;) {
    Page page;
    if (absl::Status s = remote.Check(call(remote.Context().get(), request, &page)); !s.ok()) return Fail(err, s);
    for (const auto& item : items_of(page)) {
      if (remote.context.json) {
        all.push_back(nlohmann::json::parse(Json(item)));
      } else {
        out << line_of(item) << "\n";
      }
    }
    if (page.next_page_token().empty()) break;
    request.set_page_token(page.next_page_token());
  }
  if (remote.context.json) out << all.dump() << "\n";
  return kExitOk;
}

// A delete call by id; prints "<done> <id>" unless --quiet or --json.
template <typename Call>
int DeleteById(const Remote& remote, const std::string& id, const char* done, std::ostream& out, std::ostream& err,
               Call call) {
  v1::DeleteRequest request;
  request.set_id(id);
  google::protobuf::Empty empty;
  if (absl::Status s = remote.Check(call(remote.Context().get(), request, &empty)); !s.ok()) return Fail(err, s);
  if (!remote.context.quiet && !remote.context.json) out << done << " " << id << "\n";
  return kExitOk;
}

bool IsId(const std::string& s, const char* prefix) {
  return s.rfind(prefix, 0) == 0 && s.find('.') == std::string::npos;
}

// A --density argument on a request: a stored density's id, or a density file sent inline.
template <typename Request>
absl::Status SetDensity(const std::string& density, Request* request) {
  if (IsId(density, "dns_")) {
    request->set_density_id(density);
    return absl::OkStatus();
  }
  absl::StatusOr<v1::DensitySpec> spec = ReadDensity(density);
  if (!spec.ok()) return spec.status();
  *request->mutable_density() = *spec;
  return absl::OkStatus();
}

void PrintFrameSummary(std::ostream& out, const v1::Frame& f, double fps, bool terminal) {
  if (terminal) out << "\x1b[H\x1b[2J";  // home and clear: a refreshing view
  char line[256];
  std::snprintf(line, sizeof line, "session %s  revision %lld  tick %lld  t = %.2f  %.1f frames/s\n",
                f.session_id().c_str(), static_cast<long long>(f.revision()), static_cast<long long>(f.tick()),
                f.sim_time(), fps);
  out << line;
  std::snprintf(line, sizeof line, "imbalance %.3g   cost %.4g   total workload %.6g\n", f.imbalance(), f.cost(),
                f.total_mass());
  out << line;
  std::snprintf(line, sizeof line, "%-16s %-7s %10s %10s %10s %10s %10s\n", "agent", "state", "x", "y", "target x",
                "target y", "workload %");
  out << line;
  for (const v1::AgentState& a : f.agents()) {
    const bool active = a.mode() == v1::AGENT_ACTIVE;
    std::snprintf(line, sizeof line, "%-16s %-7s %10.2f %10.2f %10.2f %10.2f %10.2f\n", a.id().c_str(),
                  active ? "active" : "lost", active ? a.position().x() : a.reported().x(),
                  active ? a.position().y() : a.reported().y(), a.target().x(), a.target().y(),
                  f.total_mass() > 0 ? 100 * a.workload() / f.total_mass() : 0.0);
    out << line;
  }
  out << std::flush;
}

}  // namespace

int ResolveRegion(const RemoteContext& context, const std::string& region, std::string* id, std::ostream& err) {
  if (IsId(region, "rgn_")) {
    *id = region;
    return kExitOk;
  }
  Remote remote(context);
  v1::Region uploaded;
  if (absl::Status s = Upload(remote, region, false, &uploaded, err); !s.ok()) return Fail(err, s);
  *id = uploaded.id();
  return kExitOk;
}

int RunRegionUpload(const RemoteContext& context, const std::string& file, bool build_map, std::ostream& out,
                    std::ostream& err) {
  Remote remote(context);
  v1::Region region;
  if (absl::Status s = Upload(remote, file, build_map, &region, err); !s.ok()) return Fail(err, s);
  if (context.json) {
    out << Json(region) << "\n";
  } else {
    out << region.id() << (region.created() ? "" : " (already stored)") << "\n";
  }
  return kExitOk;
}

int RunRegionList(const RemoteContext& context, std::ostream& out, std::ostream& err) {
  Remote remote(context);
  return ListAll<v1::ListRegionsResponse>(
      remote,
      [&](grpc::ClientContext* c, const v1::ListRequest& r, v1::ListRegionsResponse* p) {
        return remote.regions->ListRegions(c, r, p);
      },
      [](const v1::ListRegionsResponse& page) { return page.regions(); },
      [](const v1::Region& r) {
        char line[160];
        std::snprintf(line, sizeof line, "%s  %10.1f m^2  %d + %d vertices", r.id().c_str(), r.area(),
                      r.outer_vertices(), r.hole_vertices());
        return std::string(line);
      },
      out, err);
}

int RunRegionShow(const RemoteContext& context, const std::string& id, std::ostream& out, std::ostream& err) {
  Remote remote(context);
  v1::GetRegionRequest request;
  request.set_id(id);
  v1::Region region;
  if (absl::Status s = remote.Check(remote.regions->GetRegion(remote.Context().get(), request, &region)); !s.ok()) {
    return Fail(err, s);
  }
  out << (context.json ? Json(region) : region.geojson()) << "\n";
  return kExitOk;
}

int RunRegionDelete(const RemoteContext& context, const std::string& id, std::ostream& out, std::ostream& err) {
  Remote remote(context);
  return DeleteById(remote, id, "deleted", out, err,
                    [&](grpc::ClientContext* c, const v1::DeleteRequest& r, google::protobuf::Empty* e) {
                      return remote.regions->DeleteRegion(c, r, e);
                    });
}

int RunRemoteMap(const RemoteContext& context, const std::string& region, int vertices, std::ostream& out,
                 std::ostream& err) {
  std::string id;
  if (int code = ResolveRegion(context, region, &id, err); code != kExitOk) return code;
  Remote remote(context);
  v1::GetMapRequest request;
  request.set_region_id(id);
  request.set_target_vertices(vertices);
  auto ctx = remote.Context();
  auto reader = remote.regions->WatchMapBuild(ctx.get(), request);
  ProgressBar bar(err, context.quiet);
  v1::MapBuildProgress progress;
  v1::MapSummary summary;
  while (reader->Read(&progress)) {
    bar.Update(progress.stage(), progress.fraction());
    if (progress.has_summary()) summary = progress.summary();
  }
  bar.Finish();
  if (absl::Status s = remote.Check(reader->Finish()); !s.ok()) return Fail(err, s);
  if (context.json) {
    out << Json(summary) << "\n";
    return kExitOk;
  }
  char line[256];
  std::snprintf(line, sizeof line, "region      %s\nmesh        %d vertices, %d triangles\n", id.c_str(),
                summary.vertices(), summary.triangles());
  out << line;
  std::snprintf(line, sizeof line, "modulus     L* = %.10g   bracket [%.10g, %.10g]\n", summary.modulus(),
                summary.modulus_lower(), summary.modulus_upper());
  out << line;
  std::snprintf(line, sizeof line, "distortion  |mu| mean %.3g, p95 %.3g, max %.3g; flipped triangles %d\n",
                summary.beltrami_mean(), summary.beltrami_p95(), summary.beltrami_max(), summary.flipped_triangles());
  out << line;
  return kExitOk;
}

int RunDensityUpload(const RemoteContext& context, const std::string& file, std::ostream& out, std::ostream& err) {
  absl::StatusOr<std::string> text = ReadInput(file);
  if (!text.ok()) return Fail(err, text.status());
  Remote remote(context);
  v1::Density density;
  absl::Status s = StreamFile(
      remote, file, *text, false,
      [&](grpc::ClientContext* ctx, v1::Density* d) { return remote.densities->UploadDensity(ctx, d); }, &density, err);
  if (!s.ok()) return Fail(err, s);
  out << (context.json ? Json(density) : density.id()) << "\n";
  return kExitOk;
}

int RunDensityList(const RemoteContext& context, std::ostream& out, std::ostream& err) {
  Remote remote(context);
  return ListAll<v1::ListDensitiesResponse>(
      remote,
      [&](grpc::ClientContext* c, const v1::ListRequest& r, v1::ListDensitiesResponse* p) {
        return remote.densities->ListDensities(c, r, p);
      },
      [](const v1::ListDensitiesResponse& page) { return page.densities(); },
      [](const v1::Density& d) {
        const char* model = d.density().has_gaussian_mixture() ? "gaussian_mixture"
                            : d.density().has_raster()         ? "raster"
                                                               : "uniform";
        return d.id() + "  " + model;
      },
      out, err);
}

int RunDensityDelete(const RemoteContext& context, const std::string& id, std::ostream& out, std::ostream& err) {
  Remote remote(context);
  return DeleteById(remote, id, "deleted", out, err,
                    [&](grpc::ClientContext* c, const v1::DeleteRequest& r, google::protobuf::Empty* e) {
                      return remote.densities->DeleteDensity(c, r, e);
                    });
}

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
  const int given = !args.join.empty() + !args.leave.empty() + !args.density.empty() + (args.k_psi || args.k_p);
  if (given != 1) {
    return Fail(err,
                absl::InvalidArgumentError("update: give exactly one of --join, --leave, --density, --k-psi/--k-p"));
  }
  if (!args.join.empty()) {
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

int RunRegionPoints(const RemoteContext& context, const std::string& id, const std::string& file,
                    v1::MapPointsRequest::Direction direction, int vertices, std::ostream& out, std::ostream& err) {
  absl::StatusOr<std::string> text = ReadInput(file);
  if (!text.ok()) return Fail(err, text.status());
  absl::StatusOr<Eigen::MatrixX2d> points = ParseStartJson(*text);
  if (!points.ok()) {
    return Fail(err, absl::InvalidArgumentError(absl::StrCat(file, ": ", points.status().message())));
  }
  v1::MapPointsRequest request;
  request.set_region_id(id);
  request.set_target_vertices(vertices);
  request.set_direction(direction);
  for (Eigen::Index i = 0; i < points->rows(); ++i) *request.add_points() = ToPoint(points->row(i).transpose());
  Remote remote(context);
  v1::MapPointsResponse response;
  if (absl::Status s = remote.Check(remote.regions->MapPoints(remote.Context().get(), request, &response)); !s.ok()) {
    return Fail(err, s);
  }
  if (context.json) {
    out << Json(response) << "\n";
    return kExitOk;
  }
  nlohmann::json mapped = nlohmann::json::array();
  for (const v1::Point& p : response.points()) mapped.push_back({p.x(), p.y()});
  out << mapped.dump() << "\n";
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

int RunWatch(const RemoteContext& context, const std::string& id, int frames, std::ostream& out, std::ostream& err) {
  Remote remote(context);
  v1::WatchSessionRequest request;
  request.set_id(id);
  auto ctx = remote.Context(true);
  auto reader = remote.sessions->WatchSession(ctx.get(), request);
  const bool terminal = !context.json && &out == &std::cout && isatty(STDOUT_FILENO);
  v1::Frame frame;
  int seen = 0;
  auto window_start = std::chrono::steady_clock::now();
  int in_window = 0;
  double fps = 0;
  while (reader->Read(&frame)) {
    ++seen;
    ++in_window;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - window_start).count();
    if (elapsed >= 1) {
      fps = in_window / elapsed;
      in_window = 0;
      window_start = std::chrono::steady_clock::now();
    }
    if (context.json) {
      out << Json(frame) << "\n" << std::flush;
    } else {
      PrintFrameSummary(out, frame, fps, terminal);
    }
    if (frames > 0 && seen >= frames) {
      ctx->TryCancel();
      break;
    }
  }
  grpc::Status s = reader->Finish();
  if (frames > 0 && seen >= frames) return kExitOk;
  if (s.ok()) return kExitOk;  // the session stopped
  return Fail(err, remote.Check(s));
}

int RunDrive(const RemoteContext& context, const std::string& id, const std::string& positions, std::ostream& out,
             std::ostream& err) {
  absl::StatusOr<std::string> text = ReadInput(positions);
  if (!text.ok()) return Fail(err, text.status());
  std::vector<v1::DriveRequest> batches;
  auto add = [&](const std::string& json, const std::string& where) -> absl::Status {
    v1::DriveRequest r;
    auto s = google::protobuf::util::JsonStringToMessage(json, &r);
    if (!s.ok()) return absl::InvalidArgumentError(absl::StrCat(where, ": ", std::string(s.message())));
    batches.push_back(std::move(r));
    return absl::OkStatus();
  };
  nlohmann::json whole = nlohmann::json::parse(*text, nullptr, false);
  if (whole.is_array()) {
    for (size_t i = 0; i < whole.size(); ++i) {
      if (absl::Status s = add(whole[i].dump(), absl::StrCat(positions, "[", i, "]")); !s.ok()) return Fail(err, s);
    }
  } else {
    std::istringstream lines(*text);
    std::string line;
    for (int n = 1; std::getline(lines, line); ++n) {
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      if (absl::Status s = add(line, absl::StrCat(positions, ":", n)); !s.ok()) return Fail(err, s);
    }
  }
  Remote remote(context);
  auto ctx = remote.Context(true);
  auto stream = remote.sessions->Drive(ctx.get());
  v1::DriveRequest first;
  first.set_session_id(id);
  stream->Write(first);
  v1::Frame frame;
  // Message 1 names the session; batch i goes as message i + 2. Results come with later frames.
  std::vector<std::string> rejected;
  int projected = 0;
  int64_t answered = 1;
  int64_t answered_tick = 0;  // of the frame that brought the newest result
  auto take = [&](const v1::Frame& f) {
    for (const v1::ReportResult& r : f.report_results()) {
      if (r.message() > answered) answered_tick = f.tick();
      answered = std::max(answered, r.message());
      const size_t batch = static_cast<size_t>(r.message() - 2);
      const std::string where = batch < batches.size() ? absl::StrCat(positions, " batch ", batch + 1, ": ") : "";
      if (r.outcome() == v1::REPORT_REJECTED) rejected.push_back(where + r.error());
      if (r.outcome() == v1::REPORT_PROJECTED) ++projected;
    }
    if (context.json) out << Json(f) << "\n";
  };
  // One batch per frame received: the fleet reports at the session's rate.
  size_t sent = 0;
  while (sent < batches.size() && stream->Read(&frame)) {
    if (!stream->Write(batches[sent++])) break;
    take(frame);
  }
  // The results of the last batches ride on the next frames. The frame that brings a result (tick
  // T) was planned before the report arrived, and so may the next (the step after T can have
  // started before it): the frames go on to step T + 2, which shows it (`reported`).
  const int64_t last = static_cast<int64_t>(sent) + 1;
  int64_t tick = frame.tick();
  for (int k = 0; k < 100 && (answered < last || tick < answered_tick + 2) && stream->Read(&frame); ++k) {
    take(frame);
    tick = frame.tick();
  }
  stream->WritesDone();
  while (stream->Read(&frame)) {
  }
  if (absl::Status s = remote.Check(stream->Finish()); !s.ok()) return Fail(err, s);
  for (const std::string& r : rejected) err << "covplan: report refused: " << r << "\n";
  if (!rejected.empty()) {
    return Fail(err, absl::InvalidArgumentError(absl::StrCat(rejected.size(), " of the reports were refused")));
  }
  if (projected > 0 && !context.quiet) {
    err << "covplan: " << projected << " reports were outside the region and moved to the nearest point inside\n";
  }
  if (!context.json && !context.quiet) out << "sent " << sent << " position reports to " << id << "\n";
  return kExitOk;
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
    plan.bars.push_back({b.angle(), agent, FromPoints(b.polyline())});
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
