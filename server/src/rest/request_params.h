// What a REST handler reads from a request: its JSON body as a message, its query parameters
// (snake_case or lowerCamelCase, as the protobuf JSON mapping accepts both in bodies), and the
// check that every part it reads as text is UTF-8. Errors name the part.
//
//   absl::StatusOr<int> size = rest::IntParam(req, "page_size");
#ifndef COVPLAN_SERVER_REST_REQUEST_PARAMS_H_
#define COVPLAN_SERVER_REST_REQUEST_PARAMS_H_

#include <string>
#include <vector>

#include <google/protobuf/message.h>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "covplan/server/http_server.h"
#include "covplan/v1/covplan.pb.h"

namespace covplan::rest {

// `body` (protobuf JSON) into `message`; an empty body leaves it as it is.
absl::Status ParseJson(const std::string& body, google::protobuf::Message* message);

// The query parameter `snake` (page_size) or its lowerCamelCase spelling (pageSize).
bool HasParam(const HttpRequest& req, const std::string& snake);
std::string Param(const HttpRequest& req, const std::string& snake);
// An integer parameter; 0 when absent.
absl::StatusOr<int> IntParam(const HttpRequest& req, const char* name);
// A finite number; 0 when absent.
absl::StatusOr<double> NumberParam(const HttpRequest& req, const char* name);

// ?page_size= and ?page_token= as a ListRequest.
absl::StatusOr<v1::ListRequest> ListRequestOf(const HttpRequest& req);

// Everything a client put in the request that the handlers read as text: UTF-8 or a 400 naming
// the part (`param_names` name the path's {} segments; a query parameter's name; `body`).
absl::Status CheckText(const HttpRequest& req, const std::vector<std::string>& param_names);

}  // namespace covplan::rest

#endif  // COVPLAN_SERVER_REST_REQUEST_PARAMS_H_
