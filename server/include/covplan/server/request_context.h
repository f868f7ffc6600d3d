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
  std::string tenant;                            // "" = the default tenant
  Clock::time_point deadline = Clock::time_point::max();
  std::function<bool()> cancelled;               // null: never cancelled

  bool Expired() const { return Clock::now() >= deadline; }
  // Whether the work should stop: the caller cancelled or the deadline passed.
  bool ShouldStop() const { return Expired() || (cancelled && cancelled()); }
};

// A fresh request id: "req-" and 16 hex digits, unique in the process.
std::string NewRequestId();

}  // namespace covplan

#endif  // COVPLAN_SERVER_REQUEST_CONTEXT_H_
