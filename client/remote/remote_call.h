// What the CLI's remote commands share: a connection to the server (stubs on one channel, call
// contexts with the deadline and the API key, statuses with the server's address), file input,
// uploads in parts, and the list, delete and density helpers. Private to the covplan_cli target.
//
//   remote::Remote r(context);
//   v1::Region region;
//   if (absl::Status s = r.Check(r.regions->GetRegion(r.Context().get(), request, &region)); !s.ok()) ...
#ifndef COVPLAN_CLIENT_REMOTE_REMOTE_CALL_H_
#define COVPLAN_CLIENT_REMOTE_REMOTE_CALL_H_

#include <algorithm>
#include <chrono>
#include <memory>
#include <ostream>
#include <string>

#include <google/protobuf/empty.pb.h>
#include <grpcpp/grpcpp.h>
#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "cli.h"
#include "covplan/v1/covplan.grpc.pb.h"
#include "progress.h"
#include "remote_commands.h"

namespace covplan::remote {

// A gRPC status as the absl::Status of the same code.
absl::Status FromGrpc(const grpc::Status& s);

// A message in the API's JSON.
std::string Json(const google::protobuf::Message& m);

// A file's text, or stdin's for "-".
absl::StatusOr<std::string> ReadInput(const std::string& path);

// The channel's credentials: plaintext, or TLS verified with the system's CAs or --ca.
std::shared_ptr<grpc::ChannelCredentials> CredentialsFor(const RemoteContext& c);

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

// Uploads the GeoJSON region in `file` ("-" for stdin) in parts.
absl::Status Upload(const Remote& remote, const std::string& file, bool build_map, v1::Region* region,
                    std::ostream& err);

// A density file as the API's DensitySpec (INVALID_ARGUMENT naming the file).
absl::StatusOr<v1::DensitySpec> ReadDensity(const std::string& file);

// "id" or "id=x,y" (a world start position).
absl::Status ParseAgent(const std::string& text, const char* flag, v1::AgentSpec* agent);

// Whether `s` is a stored record's id with `prefix` ("rgn_", "dns_") rather than a file name.
bool IsId(const std::string& s, const char* prefix);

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

}  // namespace covplan::remote

#endif  // COVPLAN_CLIENT_REMOTE_REMOTE_CALL_H_
