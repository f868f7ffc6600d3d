// `covplan density ...`: densities on the server.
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
using remote::ReadInput;
using remote::Remote;
using remote::StreamFile;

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

}  // namespace covplan
