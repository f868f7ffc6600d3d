// `covplan region ...` and `covplan map --server`: regions, their maps and points on the server.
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
using remote::IsId;
using remote::Json;
using remote::ListAll;
using remote::ReadInput;
using remote::Remote;
using remote::Upload;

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

}  // namespace covplan
