#include "remote/remote_call.h"

#include <cstdio>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>

#include "covplan/api/convert.h"
#include "covplan/mesh/mesh_io.h"

namespace covplan::remote {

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

bool IsId(const std::string& s, const char* prefix) {
  return s.rfind(prefix, 0) == 0 && s.find('.') == std::string::npos;
}

}  // namespace covplan::remote
