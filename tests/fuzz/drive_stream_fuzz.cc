// libFuzzer target: a fleet's Drive stream (covplan.v1.Sessions/Drive) of the messages the input
// holds (each a varint length and a DriveRequest in the wire format, as protobuf's delimited
// streams are), to a live session of 2 agents of a real in-process server. The stream must go
// on (a bad message is answered in the frames, never the stream's end), every result must name a
// message and a report it sent, a message past the limit (16 reports) must be refused whole with
// one result, and no frame may carry more than 8192 results.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "fuzz_server.h"

namespace {

// The messages of `data`: up to 32, each a varint length then that many bytes; the rest dropped.
std::vector<covplan::v1::DriveRequest> Messages(const uint8_t* data, size_t size) {
  std::vector<covplan::v1::DriveRequest> out;
  size_t at = 0;
  while (at < size && out.size() < 32) {
    uint64_t length = 0;
    int shift = 0;
    while (at < size && shift < 35) {
      const uint8_t b = data[at++];
      length |= static_cast<uint64_t>(b & 0x7f) << shift;
      shift += 7;
      if ((b & 0x80) == 0) break;
    }
    if (length > size - at) length = size - at;
    covplan::v1::DriveRequest m;
    if (m.ParseFromArray(data + at, static_cast<int>(length))) out.push_back(std::move(m));
    at += length;
  }
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  covplan::fuzz::FuzzServer& s = covplan::fuzz::FuzzServer::Get();
  std::vector<covplan::v1::DriveRequest> messages = Messages(data, size);
  if (messages.empty()) return 0;
  constexpr int kLimit = 16;  // reports a message, for a session of 2 agents
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  auto stream = s.sessions().Drive(&ctx);
  for (covplan::v1::DriveRequest& m : messages) {
    m.set_session_id(s.session_id());
    m.set_input_coordinates(false);  // the yard is in planar metres either way
    if (!stream->Write(m)) break;
  }
  // Read until every message's results came (or were counted as dropped), or 3 s passed.
  size_t expected = 0;
  for (const auto& m : messages) expected += m.reports_size() > kLimit ? 1 : m.reports_size();
  size_t seen = 0;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  covplan::v1::Frame frame;
  while (seen < expected && std::chrono::steady_clock::now() < give_up && stream->Read(&frame)) {
    if (frame.report_results_size() > 8192) std::abort();
    seen += static_cast<size_t>(frame.report_results_dropped());
    for (const covplan::v1::ReportResult& r : frame.report_results()) {
      if (r.message() < 1 || r.message() > static_cast<int64_t>(messages.size())) std::abort();
      const covplan::v1::DriveRequest& sent = messages[static_cast<size_t>(r.message() - 1)];
      if (sent.reports_size() > kLimit ? r.index() != -1 : (r.index() < 0 || r.index() >= sent.reports_size())) {
        std::abort();
      }
      ++seen;
    }
  }
  ctx.TryCancel();
  const grpc::Status status = stream->Finish();
  // Ended by this client (or its deadline), never by the server over a message.
  if (status.error_code() != grpc::StatusCode::CANCELLED && status.error_code() != grpc::StatusCode::OK &&
      status.error_code() != grpc::StatusCode::DEADLINE_EXCEEDED) {
    std::abort();
  }
  return 0;
}
