// The boundary between a handler and the code it calls: an exception (a programmer's error, a
// solver's failure, memory running out) becomes the call's status instead of ending the
// server, and is logged under the request's id. Every transport wraps its work in it.
//
//   absl::StatusOr<v1::Plan> plan = GuardedCall(rc, "CreatePlan", [&] { return backend.CreatePlan(rc, req); });
#ifndef COVPLAN_SERVER_GUARDED_CALL_H_
#define COVPLAN_SERVER_GUARDED_CALL_H_

#include <exception>
#include <new>
#include <string>

#include "absl/status/status.h"
#include "covplan/server/request_context.h"
#include "covplan/server/untrusted_text.h"
#include "spdlog/spdlog.h"

namespace covplan {

// f returns absl::Status or absl::StatusOr<T>.
template <typename F>
auto GuardedCall(const RequestContext& rc, const char* method, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const std::bad_alloc&) {
    spdlog::error("[{}] {}: out of memory", rc.request_id, method);
    return absl::ResourceExhaustedError("out of memory while serving the request; retry later or ask for less");
  } catch (const std::exception& e) {
    spdlog::error("[{}] {}: exception: {}", rc.request_id, method, LogSafe(e.what()));
    return absl::InternalError("internal error; the server logged it under this request id");
  } catch (...) {
    spdlog::error("[{}] {}: unknown exception", rc.request_id, method);
    return absl::InternalError("internal error; the server logged it under this request id");
  }
}

}  // namespace covplan

#endif  // COVPLAN_SERVER_GUARDED_CALL_H_
