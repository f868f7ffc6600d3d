#include "rest/request_params.h"

#include <cctype>
#include <cmath>
#include <exception>

#include <google/protobuf/util/json_util.h>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "covplan/server/untrusted_text.h"

namespace covplan::rest {

absl::Status ParseJson(const std::string& body, google::protobuf::Message* message) {
  if (body.empty()) return absl::OkStatus();
  auto status = google::protobuf::util::JsonStringToMessage(body, message);
  if (!status.ok()) return absl::InvalidArgumentError(absl::StrCat("body: ", std::string(status.message())));
  return absl::OkStatus();
}

namespace {

std::string CamelCase(const std::string& snake) {
  std::string out;
  for (size_t i = 0; i < snake.size(); ++i) {
    if (snake[i] == '_' && i + 1 < snake.size()) {
      out += static_cast<char>(std::toupper(static_cast<unsigned char>(snake[++i])));
    } else {
      out += snake[i];
    }
  }
  return out;
}
}  // namespace

bool HasParam(const HttpRequest& req, const std::string& snake) {
  return req.HasQuery(snake) || req.HasQuery(CamelCase(snake));
}
std::string Param(const HttpRequest& req, const std::string& snake) {
  return req.HasQuery(snake) ? req.Query(snake) : req.Query(CamelCase(snake));
}

absl::StatusOr<int> IntParam(const HttpRequest& req, const char* name) {
  if (!HasParam(req, name)) return 0;
  const std::string v = Param(req, name);
  try {
    size_t used = 0;
    const int n = std::stoi(v, &used);
    if (used == v.size()) return n;
  } catch (const std::exception&) {
  }
  return absl::InvalidArgumentError(absl::StrCat(name, ": must be an integer, got \"", LogSafe(v, 64), "\""));
}

absl::StatusOr<double> NumberParam(const HttpRequest& req, const char* name) {
  if (!HasParam(req, name)) return 0.0;
  const std::string v = Param(req, name);
  double x = 0;
  if (absl::SimpleAtod(v, &x) && std::isfinite(x)) return x;
  return absl::InvalidArgumentError(absl::StrCat(name, ": must be a number, got \"", LogSafe(v, 64), "\""));
}

absl::Status CheckText(const HttpRequest& req, const std::vector<std::string>& param_names) {
  for (size_t i = 0; i < req.path_params.size(); ++i) {
    if (!IsValidUtf8(req.path_params[i])) {
      return absl::InvalidArgumentError(
          absl::StrCat(i < param_names.size() ? param_names[i] : "path", ": not valid UTF-8"));
    }
  }
  for (const auto& [name, value] : req.query) {
    if (!IsValidUtf8(name)) return absl::InvalidArgumentError("query: a parameter's name is not valid UTF-8");
    if (!IsValidUtf8(value)) return absl::InvalidArgumentError(absl::StrCat(LogSafe(name, 64), ": not valid UTF-8"));
  }
  if (!IsValidUtf8(req.body)) return absl::InvalidArgumentError("body: not valid UTF-8");
  return absl::OkStatus();
}

absl::StatusOr<v1::ListRequest> ListRequestOf(const HttpRequest& req) {
  v1::ListRequest list;
  absl::StatusOr<int> size = IntParam(req, "page_size");
  if (!size.ok()) return size.status();
  list.set_page_size(*size);
  list.set_page_token(Param(req, "page_token"));
  return list;
}

}  // namespace covplan::rest
