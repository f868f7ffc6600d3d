// libFuzzer target: a fleet's report message (a DriveRequest in the wire format, as a Drive stream
// or the unary Report carries it) against a live session of a real in-process server. Every
// report must be answered (accepted, projected or rejected), never crash the session's loop.
#include <cstddef>
#include <cstdint>

#include "fuzz_server.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  covplan::fuzz::FuzzServer& s = covplan::fuzz::FuzzServer::Get();
  covplan::v1::DriveRequest request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) return 0;
  request.set_session_id(s.session_id());
  covplan::v1::ReportResponse response;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  const grpc::Status status = s.sessions().Report(&ctx, request, &response);
  if (status.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED) std::abort();  // a hang
  if (status.ok() && response.results_size() != request.reports_size()) std::abort();
  return 0;
}
