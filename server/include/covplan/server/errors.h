// The server's one place where a status becomes an HTTP error: the HTTP status code and the
// stable JSON error body (gRPC's codes are Abseil's one to one: grpc_status.h)
//   {"error": {"code": 400, "status": "INVALID_ARGUMENT", "message": "...", "requestId": "..."}}
// where `code` is always the HTTP status the body is sent with.
//
//   int http = HttpStatusFor(status.code());
//   std::string body = ErrorJson(status, request_id);
#ifndef COVPLAN_SERVER_ERRORS_H_
#define COVPLAN_SERVER_ERRORS_H_

#include <string>

#include "absl/status/status.h"

namespace covplan {

int HttpStatusFor(absl::StatusCode code);
// The status an HTTP-level error the server answers itself maps to (413 RESOURCE_EXHAUSTED,
// 405 UNIMPLEMENTED, 414/431/400 INVALID_ARGUMENT, ...).
absl::StatusCode StatusCodeForHttp(int http_status);
// The canonical upper-case name ("INVALID_ARGUMENT").
std::string StatusCodeName(absl::StatusCode code);
std::string ErrorJson(const absl::Status& status, const std::string& request_id);
// The same sent with another HTTP status than HttpStatusFor's (413, 414, 431, 405).
std::string ErrorJson(const absl::Status& status, const std::string& request_id, int http_status);

}  // namespace covplan

#endif  // COVPLAN_SERVER_ERRORS_H_
