#include "rest/browser_guard.h"

#include <arpa/inet.h>
#include <netinet/in.h>

#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "covplan/server/untrusted_text.h"
#include "rest/json_route.h"

namespace covplan::rest {
namespace {

// "host" of "host:port", "[v6]:port", "host" (lower case).
std::string HostName(std::string authority) {
  authority = absl::AsciiStrToLower(authority);
  if (!authority.empty() && authority[0] == '[') {
    const size_t close = authority.find(']');
    return close == std::string::npos ? authority : authority.substr(0, close + 1);
  }
  const size_t colon = authority.rfind(':');
  return colon == std::string::npos ? authority : authority.substr(0, colon);
}

// localhost, [::1], or an IPv4 address of 127/8 (a name such as "127.0.0.1.evil.example" is not).
bool IsLoopbackName(const std::string& name) {
  if (name == "localhost" || name == "[::1]") return true;
  in_addr address{};
  return ::inet_pton(AF_INET, name.c_str(), &address) == 1 && (ntohl(address.s_addr) >> 24) == 127;
}

}  // namespace

absl::Status CheckBrowserRequest(const HttpRequest& head, const std::string& listen_host) {
  const std::string host = head.Header("host");
  if (IsLoopbackName(HostName(listen_host)) || listen_host == "::1") {
    const std::string name = HostName(host);
    if (!IsLoopbackName(name) && name != HostName(listen_host)) {
      return absl::PermissionDeniedError(
          absl::StrCat("host: \"", LogSafe(host, 64),
                       "\" is not this server's name; a server without API keys on a loopback address answers "
                       "requests to localhost or 127.0.0.1 only"));
    }
  }
  if (head.headers.count("origin")) {
    const std::string origin = head.Header("origin");
    const size_t scheme = origin.find("://");
    const std::string authority = scheme == std::string::npos ? "" : absl::AsciiStrToLower(origin.substr(scheme + 3));
    if (authority.empty() || authority != absl::AsciiStrToLower(host)) {
      return absl::PermissionDeniedError(
          absl::StrCat("origin: \"", LogSafe(origin, 64),
                       "\" is another site; a server without API keys answers its own pages only"));
    }
  }
  // A page elsewhere may send a body without asking first (no CORS preflight) only as text/plain,
  // form data or without a type: a JSON body is taken only as JSON.
  const bool body = (head.headers.count("content-length") && head.Header("content-length") != "0") ||
                    head.headers.count("transfer-encoding");
  if (body) {
    const std::string type = head.Header("content-type");
    std::string media = absl::AsciiStrToLower(type.substr(0, type.find(';')));
    absl::StripAsciiWhitespace(&media);
    if (media != "application/json" && !absl::EndsWith(media, "+json")) {
      return absl::PermissionDeniedError(absl::StrCat(
          "content-type: \"", LogSafe(type, 64),
          "\" is not application/json; a server without API keys takes JSON bodies only, since a page of another site "
          "can send text/plain, form data or an untyped body without asking (curl: -H 'Content-Type: "
          "application/json')"));
    }
  }
  return absl::OkStatus();
}

AdmitStep GuardBrowsers(Env& env, AdmitStep admit) {
  if (env.keys) return admit;
  return [&env, admit = std::move(admit)](HttpRequest& head) -> std::optional<HttpResponse> {
    if (absl::Status s = CheckBrowserRequest(head, env.config.host); !s.ok()) {
      ++env.metrics.rejected;
      return RenderError(env, 403, std::string(s.message()));
    }
    if (admit) return admit(head);
    return std::nullopt;
  };
}

}  // namespace covplan::rest
