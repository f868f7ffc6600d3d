// What keeps a browser page of another site away from a server without API keys, which would
// otherwise do whatever any request asks: a request whose Origin is another site's (a form or a
// fetch from a page elsewhere; browsers send Origin with every cross-site request) and, on a
// loopback address, one whose Host is not this server's (a page elsewhere that renamed itself to
// 127.0.0.1: DNS rebinding) are refused with 403 before their body is read, and so is a body that
// is not JSON (text/plain, form data and untyped bodies are what a page elsewhere can send
// without a CORS preflight, whatever its Origin). Requests without an
// Origin (curl, the CLI, fleets) and the server's own pages (/ui/, same origin) pass. With keys
// a page elsewhere cannot send the key, so nothing is checked.
//
//   for (HttpRoute& r : routes) r.admit = GuardBrowsers(env, std::move(r.admit));
#ifndef COVPLAN_SERVER_REST_BROWSER_GUARD_H_
#define COVPLAN_SERVER_REST_BROWSER_GUARD_H_

#include <functional>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "covplan/server/http_server.h"
#include "rest/rest_env.h"

namespace covplan::rest {

using AdmitStep = std::function<std::optional<HttpResponse>(HttpRequest& head)>;

// OK, or PERMISSION_DENIED naming the header and the problem. `listen_host` is the server's
// --host; the Host check applies when it is a loopback address.
absl::Status CheckBrowserRequest(const HttpRequest& head, const std::string& listen_host);

// `admit` (may be null) after CheckBrowserRequest on a server without keys; `admit` as it is
// with keys.
AdmitStep GuardBrowsers(Env& env, AdmitStep admit);

}  // namespace covplan::rest

#endif  // COVPLAN_SERVER_REST_BROWSER_GUARD_H_
