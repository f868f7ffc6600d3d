// What every REST route reaches: the backend, the sessions, the metrics, the configuration, the
// API keys, the service's state (draining, ready, requests in flight) and its open event streams.
// Private to the REST face (server/src/rest); HttpService owns one.
//
//   routes->push_back(rest::JsonRoute(env, "GET", "/v1/regions/{}", "GetRegion", handler));
#ifndef COVPLAN_SERVER_REST_REST_ENV_H_
#define COVPLAN_SERVER_REST_REST_ENV_H_

#include <atomic>
#include <memory>
#include <set>

#include "covplan/server/api_keys.h"
#include "covplan/server/backend.h"
#include "covplan/server/config.h"
#include "covplan/server/metrics.h"
#include "covplan/server/session_manager.h"
#include "covplan/sync/mutex.h"
#include "rest/frame_json_cache.h"
#include "rest/sse_sink.h"

namespace covplan::rest {

struct Env {
  Env(Backend& b, SessionManager& s, Metrics& m, const ServerConfig& c, ApiKeys* k)
      : backend(b), sessions(s), metrics(m), config(c), keys(k), frame_json(m.frame_encodings) {}
  Backend& backend;
  SessionManager& sessions;
  Metrics& metrics;
  const ServerConfig& config;
  ApiKeys* keys;  // null: no keys
  std::atomic<bool> draining{false};
  std::atomic<bool> ready{false};  // the example region and the stored sessions are loaded
  std::atomic<int> inflight{0};
  Mutex sinks_mu;
  std::set<std::shared_ptr<SseSink>> sinks ABSL_GUARDED_BY(sinks_mu);  // open event streams, closed on drain
  FrameJsonCache frame_json;
};

}  // namespace covplan::rest

#endif  // COVPLAN_SERVER_REST_REST_ENV_H_
