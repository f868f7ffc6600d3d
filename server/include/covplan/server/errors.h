// The server's one place where a status becomes a transport's error: the gRPC status (the codes
// are Abseil's, one to one), the HTTP status code, and the stable JSON error body
//   {"error": {"code": 400, "status": "INVALID_ARGUMENT", "message": "...", "requestId": "..."}}
//
//   grpc::Status g = ToGrpcStatus(status);
//   int http = HttpStatusFor(status.code());
#ifndef COVPLAN_SERVER_ERRORS_H_
#define COVPLAN_SERVER_ERRORS_H_

#include <string>

#include <grpcpp/support/status.h>

#include "absl/status/status.h"

namespace covplan {

grpc::Status ToGrpcStatus(const absl::Status& status);
int HttpStatusFor(absl::StatusCode code);
// The canonical upper-case name ("INVALID_ARGUMENT").
std::string StatusCodeName(absl::StatusCode code);
std::string ErrorJson(const absl::Status& status, const std::string& request_id);

}  // namespace covplan

#endif  // COVPLAN_SERVER_ERRORS_H_
