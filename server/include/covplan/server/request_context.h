// What every server operation knows about the request it serves, whichever transport carried it:
// an id for the logs and the reply, the tenant (empty until API keys arrive), the deadline and a
// way to ask whether the caller has gone.
//
//   RequestContext ctx("req-1");
//   if (ctx.Expired()) return absl::DeadlineExceededError("...");
#ifndef COVPLAN_SERVER_REQUEST_CONTEXT_H_
#define COVPLAN_SERVER_REQUEST_CONTEXT_H_

#include <chrono>
#include <functional>
#include <string>
#include <utility>

namespace covplan {

struct RequestContext {
  using Clock = std::chrono::system_clock;
  RequestContext() = default;
  explicit RequestContext(std::string id) : request_id(std::move(id)) {}

  std::string request_id;
  bool client_request_id = false;  // the client chose request_id (x-request-id), not the server
  std::string tenant;              // "" = the default tenant (a server without keys)
  std::string key_id;              // the caller's API key, as logs name it ("" without keys)
  Clock::time_point deadline = Clock::time_point::max();
  std::function<bool()> cancelled;  // null: never cancelled

  bool Expired() const { return Clock::now() >= deadline; }
  // Records live in their tenant's namespace: the store key of a record id is the id itself in
  // the default tenant and "<tenant>:<id>" in another, so one tenant's ids never reach another's
  // records (NOT_FOUND, as for an id nobody has).
  std::string Namespace() const { return tenant.empty() ? std::string() : tenant + ":"; }
  std::string Scoped(const std::string& id) const { return Namespace() + id; }
  // The id of a store key of this namespace (the key without its namespace).
  std::string Unscoped(const std::string& key) const { return key.substr(Namespace().size()); }
  // Whether the work should stop: the caller cancelled or the deadline passed.
  bool ShouldStop() const { return Expired() || (cancelled && cancelled()); }
};

// A fresh request id: "req-" and 16 hex digits, unique in the process.
std::string NewRequestId();

}  // namespace covplan

#endif  // COVPLAN_SERVER_REQUEST_CONTEXT_H_
