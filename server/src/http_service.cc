#include "covplan/server/http_service.h"

#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <set>

#include <google/protobuf/util/json_util.h>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "covplan/api/convert.h"
#include "covplan/api/input_coordinates.h"
#include "covplan/server/api_keys.h"
#include "covplan/server/errors.h"
#include "covplan/server/guarded_call.h"
#include "covplan/server/http_server.h"
#include "covplan/server/latest_value_mailbox.h"
#include "covplan/server/untrusted_text.h"
#include "covplan/server/web_assets.h"
#include "spdlog/spdlog.h"

namespace covplan {
namespace {

using SteadyClock = std::chrono::steady_clock;
namespace pbu = google::protobuf::util;

std::string ToJson(const google::protobuf::Message& message) { return MessageToJson(message); }

absl::Status ParseJson(const std::string& body, google::protobuf::Message* message) {
  if (body.empty()) return absl::OkStatus();
  auto status = pbu::JsonStringToMessage(body, message);
  if (!status.ok()) return absl::InvalidArgumentError(absl::StrCat("body: ", std::string(status.message())));
  return absl::OkStatus();
}

// The query parameter `snake` (page_size) or its lowerCamelCase spelling (pageSize), as the
// protobuf JSON mapping accepts both in bodies.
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

// Everything a client put in the request that the handlers read as text: UTF-8 or a 400 naming
// the part (`id`, a query parameter's name, `body`).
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

// Frames as JSON without their per-stream `seq`, made once per frame (and coordinate choice)
// however many streams send it: the event loop splices each stream's seq in.
class FrameJsonCache {
 public:
  std::shared_ptr<const std::string> Get(const std::shared_ptr<const v1::Frame>& frame, const SiteFrame* input) {
    {
      MutexLock lock(&mu_);
      for (const Entry& e : entries_) {
        if (e.input == input && e.frame.lock() == frame) return e.json;
      }
    }
    v1::Frame copy = *frame;
    copy.clear_seq();
    if (input) FrameToInput(*input, &copy).IgnoreError();
    std::string text = MessageToJson(copy);
    // seq is field 1, printed first (as "0": primitive fields are always printed); each stream
    // writes its own in its place.
    static constexpr std::string_view kSeq = "{\"seq\":\"0\",";
    if (text.compare(0, kSeq.size(), kSeq) == 0) text.erase(1, kSeq.size() - 1);
    auto json = std::make_shared<const std::string>(std::move(text));
    MutexLock lock(&mu_);
    entries_.push_back({frame, input, json});
    if (entries_.size() > 64) entries_.erase(entries_.begin());
    return json;
  }

 private:
  struct Entry {
    std::weak_ptr<const v1::Frame> frame;
    const SiteFrame* input;
    std::shared_ptr<const std::string> json;
  };
  Mutex mu_;
  std::vector<Entry> entries_ ABSL_GUARDED_BY(mu_);  // the newest last
};

// A stream of frames to one SSE client: the latest-value mailbox that the session's loop fills
// and the HTTP event loop drains (waking it on every offer).
class SseSink final : public FrameSink, public HttpEventSource {
 public:
  // input_frame: frames in the region's input CRS (?input_coordinates=true); null: local metres.
  // on_cancel runs once when the client has gone.
  SseSink(Metrics& metrics, FrameJsonCache& json, std::shared_ptr<const SiteFrame> input_frame,
          std::function<void()> on_cancel)
      : metrics_(metrics), json_(json), input_frame_(std::move(input_frame)), on_cancel_(std::move(on_cancel)) {}

  void Offer(std::shared_ptr<const v1::Frame> frame) override {
    if (box_.Put(std::move(frame))) ++metrics_.frames_skipped;
    Wake();
  }
  void Close(const absl::Status& status) override {
    if (box_.Close(status)) Wake();
  }

  void SetWake(std::function<void()> wake) override ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    wake_ = std::move(wake);
    if (box_.has_pending()) wake_();
  }
  // On the event loop: the newest frame (or the end) as SSE text.
  std::string Next(bool* last) override {
    LatestValueMailbox<std::shared_ptr<const v1::Frame>>::Taken taken = box_.Take();
    if (taken.value) {
      const std::shared_ptr<const std::string> json = json_.Get(*taken.value, input_frame_.get());
      ++seq_;  // only the event loop touches seq_
      ++metrics_.frames_sent;
      // The JSON mapping writes int64 as a string; the frame's other fields follow.
      return absl::StrCat("id: ", seq_, "\nevent: frame\ndata: {\"seq\":\"", seq_, "\",",
                          absl::string_view(*json).substr(1), "\n\n");
    }
    if (taken.end) {
      *last = true;
      nlohmann::json end = {{"status", StatusCodeName(taken.end->code())},
                            {"message", std::string(taken.end->message())}};
      return absl::StrCat("event: end\ndata: ", end.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace),
                          "\n\n");
    }
    return "";
  }
  void Cancel() override ABSL_LOCKS_EXCLUDED(mu_) {
    {
      MutexLock lock(&mu_);
      if (cancelled_) return;
      cancelled_ = true;
      wake_ = nullptr;
    }
    box_.Cancel();
    on_cancel_();
  }

 private:
  void Wake() ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    if (wake_) wake_();  // under the lock: none after Cancel returns
  }
  Metrics& metrics_;
  FrameJsonCache& json_;
  const std::shared_ptr<const SiteFrame> input_frame_;
  const std::function<void()> on_cancel_;
  LatestValueMailbox<std::shared_ptr<const v1::Frame>> box_;
  Mutex mu_;
  std::function<void()> wake_ ABSL_GUARDED_BY(mu_);
  bool cancelled_ ABSL_GUARDED_BY(mu_) = false;
  int64_t seq_ = 0;
};

HttpResponse JsonResponse(int status, std::string body) {
  HttpResponse r;
  r.status = status;
  r.body = std::move(body);
  return r;
}

}  // namespace

struct HttpService::Impl {
  Impl(Backend& b, SessionManager& s, Metrics& m, const ServerConfig& c, ThreadPool& w, ApiKeys* k)
      : backend(b),
        sessions(s),
        metrics(m),
        config(c),
        workers(w),
        keys(k),
        light(std::max(1, c.http_threads), std::max(c.http_threads, c.max_inflight)) {}
  Backend& backend;
  SessionManager& sessions;
  Metrics& metrics;
  const ServerConfig& config;
  ThreadPool& workers;  // heavy routes: map builds, plans, sessions' starts (shared with gRPC)
  ApiKeys* keys;        // null: no keys
  ThreadPool light;     // every other handler: store reads and writes
  std::unique_ptr<HttpServer> server;
  std::atomic<bool> draining{false};
  std::atomic<bool> ready{false};  // the example region and the stored sessions are loaded
  std::atomic<int> inflight{0};
  Mutex sinks_mu;
  std::set<std::shared_ptr<SseSink>> sinks ABSL_GUARDED_BY(sinks_mu);  // open event streams, closed on drain
  FrameJsonCache frame_json;

  using Handler = std::function<absl::StatusOr<std::string>(const HttpRequest&, const RequestContext&)>;

  // A JSON route: request id, UTF-8 checks, the in-flight limit, the error body, metrics and logs.
  // param_names name the pattern's {} segments in errors.
  HttpRoute Json(const char* http_method, const char* pattern, const char* method, Handler handler,
                 std::vector<std::string> param_names = {"id"},
                 HttpRoute::Executor executor = HttpRoute::Executor::kLight) {
    HttpRoute route;
    route.method = http_method;
    route.pattern = pattern;
    route.executor = executor;
    route.handle = [this, method, handler = std::move(handler), names = std::move(param_names)](HttpRequest& req) {
      const auto start = SteadyClock::now();
      RequestContext rc;
      const std::string client_id = req.Header("x-request-id");
      rc.client_request_id = IsValidRequestId(client_id);
      rc.request_id = rc.client_request_id ? client_id : NewRequestId();
      rc.cancelled = [this] { return draining.load(); };
      absl::StatusOr<std::string> body;
      if (inflight.fetch_add(1) >= config.max_inflight) {
        ++metrics.rejected;
        body = absl::ResourceExhaustedError("server busy: too many requests in flight; retry with backoff");
      } else if (absl::Status text = CheckText(req, names); !text.ok()) {
        body = text;
      } else if (absl::Status auth = AuthorizeRequest(keys, req.Header("authorization"), method, &rc); !auth.ok()) {
        ++metrics.rejected;
        body = auth;
      } else {
        body = GuardedCall(rc, method, [&] { return handler(req, rc); });
      }
      inflight.fetch_sub(1);
      const absl::Status status = body.status();
      HttpResponse res =
          JsonResponse(HttpStatusFor(status.code()), status.ok() ? *body : ErrorJson(status, rc.request_id));
      res.headers.emplace_back("X-Request-Id", rc.request_id);
      if (absl::IsUnauthenticated(status)) res.headers.emplace_back("WWW-Authenticate", "Bearer");
      const double seconds = std::chrono::duration<double>(SteadyClock::now() - start).count();
      metrics.ObserveRequest("http", method, StatusCodeName(status.code()), seconds);
      if (status.ok()) {
        spdlog::debug("[{}] http {} {} {} {:.2f} ms", rc.request_id, req.method, LogSafe(req.path), res.status,
                      seconds * 1e3);
      } else {
        spdlog::info("[{}] http {} {} {} {:.2f} ms: {}", rc.request_id, req.method, LogSafe(req.path), res.status,
                     seconds * 1e3, LogSafe(std::string(status.message())));
      }
      return res;
    };
    return route;
  }

  // A route answered on the event loop itself; must not block.
  static HttpRoute Inline(const char* http_method, const char* pattern, std::function<HttpResponse(HttpRequest&)> fn) {
    HttpRoute route;
    route.method = http_method;
    route.pattern = pattern;
    route.executor = HttpRoute::Executor::kInline;
    route.handle = std::move(fn);
    return route;
  }

  template <typename T>
  static absl::StatusOr<std::string> Reply(const absl::StatusOr<T>& result) {
    if (!result.ok()) return result.status();
    return ToJson(*result);
  }
  static absl::StatusOr<std::string> Reply(const absl::Status& status) {
    if (!status.ok()) return status;
    return std::string("{}");
  }

  absl::StatusOr<v1::ListRequest> ListOf(const HttpRequest& req) {
    v1::ListRequest list;
    absl::StatusOr<int> size = IntParam(req, "page_size");
    if (!size.ok()) return size.status();
    list.set_page_size(*size);
    list.set_page_token(Param(req, "page_token"));
    return list;
  }

  // GET /v1/regions/{id}/map and .../mesh: the region and ?target_vertices=.
  static absl::StatusOr<v1::GetMapRequest> MapRequestOf(const HttpRequest& req) {
    v1::GetMapRequest request;
    request.set_region_id(req.path_params[0]);
    absl::StatusOr<int> vertices = IntParam(req, "target_vertices");
    if (!vertices.ok()) return vertices.status();
    request.set_target_vertices(*vertices);
    return request;
  }

  HttpResponse RenderError(int http_status, const std::string& message) {
    const std::string id = NewRequestId();
    metrics.ObserveRequest("http", "Unrouted", StatusCodeName(StatusCodeForHttp(http_status)), 0);
    spdlog::info("[{}] http {}: {}", id, http_status, LogSafe(message));
    HttpResponse res =
        JsonResponse(http_status, ErrorJson(absl::Status(StatusCodeForHttp(http_status), message), id, http_status));
    res.headers.emplace_back("X-Request-Id", id);
    return res;
  }

  std::vector<HttpRoute> Routes();
  std::shared_ptr<HttpEventSource> Events(HttpRequest& req, HttpResponse* head);
};

std::vector<HttpRoute> HttpService::Impl::Routes() {
  using Req = HttpRequest;
  using Ctx = RequestContext;
  constexpr auto kHeavy = HttpRoute::Executor::kHeavy;
  std::vector<HttpRoute> r;
  r.push_back(Json(
      "POST", "/v1/regions", "CreateRegion",
      [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
        // The body is GeoJSON, or a CreateRegionRequest ({"geojson": ...} or {"rings": ...}).
        v1::CreateRegionRequest request;
        nlohmann::json j = nlohmann::json::parse(req.body, nullptr, false);
        if (j.is_object() && (j.contains("geojson") || j.contains("rings"))) {
          if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
        } else {
          request.set_geojson(req.body);
        }
        if (Param(req, "build_map") == "true") request.set_build_map(true);
        // The frame may come as query parameters with a bare GeoJSON body:
        // ?crs=EPSG:4326&origin=lon,lat&rotation_deg=..
        if (HasParam(req, "crs")) request.mutable_frame()->set_crs(Param(req, "crs"));
        if (HasParam(req, "rotation_deg")) {
          char* end = nullptr;
          const std::string v = Param(req, "rotation_deg");
          const double rot = std::strtod(v.c_str(), &end);
          if (v.empty() || *end)
            return absl::InvalidArgumentError(absl::StrCat("rotation_deg: not a number: \"", LogSafe(v, 64), "\""));
          request.mutable_frame()->set_rotation_deg(rot);
        }
        if (HasParam(req, "origin")) {
          const std::string v = Param(req, "origin");
          double x = 0, y = 0;
          char tail = 0;
          if (std::sscanf(v.c_str(), "%lf,%lf%c", &x, &y, &tail) != 2) {
            return absl::InvalidArgumentError(absl::StrCat("origin: must be X,Y, got \"", LogSafe(v, 64), "\""));
          }
          request.mutable_frame()->mutable_origin()->set_x(x);
          request.mutable_frame()->mutable_origin()->set_y(y);
        }
        return Reply(backend.CreateRegion(rc, request));
      },
      {}, kHeavy));
  r.push_back(
      Json("GET", "/v1/regions", "ListRegions", [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
        absl::StatusOr<v1::ListRequest> list = ListOf(req);
        if (!list.ok()) return list.status();
        return Reply(backend.ListRegions(rc, *list));
      }));
  r.push_back(Json("GET", "/v1/regions/{}", "GetRegion",
                   [this](const Req& req, const Ctx& rc) { return Reply(backend.GetRegion(rc, req.path_params[0])); }));
  r.push_back(Json("DELETE", "/v1/regions/{}", "DeleteRegion",
                   [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                     const std::string force = Param(req, "force");
                     if (!force.empty() && force != "true" && force != "false") {
                       return absl::InvalidArgumentError(
                           absl::StrCat("force: must be true or false, got \"", LogSafe(force, 64), "\""));
                     }
                     return Reply(sessions.DeleteRegion(rc, req.path_params[0], force == "true"));
                   }));
  r.push_back(Json(
      "GET", "/v1/regions/{}/map", "GetMap",
      [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
        absl::StatusOr<v1::GetMapRequest> request = MapRequestOf(req);
        if (!request.ok()) return request.status();
        return Reply(backend.GetMap(rc, *request));
      },
      {"region_id"}, kHeavy));
  r.push_back(Json(
      "GET", "/v1/regions/{}/mesh", "GetMapMesh",
      [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
        absl::StatusOr<v1::GetMapRequest> request = MapRequestOf(req);
        if (!request.ok()) return request.status();
        return Reply(backend.GetMapMesh(rc, *request));
      },
      {"region_id"}, kHeavy));
  r.push_back(Json(
      "POST", "/v1/regions/{}/points", "MapPoints",
      [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
        v1::MapPointsRequest request;
        if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
        request.set_region_id(req.path_params[0]);
        return Reply(backend.MapPoints(rc, request));
      },
      {"region_id"}, kHeavy));
  r.push_back(Json(
      "POST", "/v1/densities", "CreateDensity",
      [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
        // The body is a CreateDensityRequest, a DensitySpec, or a density file ("type": ...).
        nlohmann::json j = nlohmann::json::parse(req.body, nullptr, false);
        if (!j.is_object() || !j.contains("density")) return Reply(backend.CreateDensityFromFile(rc, req.body));
        v1::CreateDensityRequest request;
        if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
        return Reply(backend.CreateDensity(rc, request));
      },
      {}, kHeavy));
  r.push_back(Json("GET", "/v1/densities", "ListDensities",
                   [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                     absl::StatusOr<v1::ListRequest> list = ListOf(req);
                     if (!list.ok()) return list.status();
                     return Reply(backend.ListDensities(rc, *list));
                   }));
  r.push_back(Json("GET", "/v1/densities/{}", "GetDensity", [this](const Req& req, const Ctx& rc) {
    return Reply(backend.GetDensity(rc, req.path_params[0]));
  }));
  r.push_back(Json("DELETE", "/v1/densities/{}", "DeleteDensity", [this](const Req& req, const Ctx& rc) {
    return Reply(backend.DeleteDensity(rc, req.path_params[0]));
  }));
  r.push_back(Json(
      "POST", "/v1/plans", "CreatePlan",
      [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
        v1::CreatePlanRequest request;
        if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
        return Reply(backend.CreatePlan(rc, request));
      },
      {}, kHeavy));
  r.push_back(Json(
      "POST", "/v1/sessions", "CreateSession",
      [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
        v1::CreateSessionRequest request;
        if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
        return Reply(sessions.Create(rc, request));
      },
      {}, kHeavy));
  r.push_back(
      Json("GET", "/v1/sessions", "ListSessions", [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
        absl::StatusOr<v1::ListRequest> list = ListOf(req);
        if (!list.ok()) return list.status();
        return Reply(sessions.List(rc, *list));
      }));
  r.push_back(Json("GET", "/v1/sessions/{}", "GetSession",
                   [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                     absl::StatusOr<std::shared_ptr<LiveSession>> s = sessions.Find(rc, req.path_params[0]);
                     if (!s.ok()) return s.status();
                     return Reply((*s)->Get());
                   }));
  r.push_back(Json(
      "PATCH", "/v1/sessions/{}", "UpdateSession",
      [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
        v1::UpdateSessionRequest request;
        if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
        request.set_id(req.path_params[0]);
        return Reply(sessions.Update(rc, request));
      },
      {"id"}, kHeavy));
  r.push_back(Json("DELETE", "/v1/sessions/{}", "DeleteSession",
                   [this](const Req& req, const Ctx& rc) { return Reply(sessions.Delete(rc, req.path_params[0])); }));
  r.push_back(Json("POST", "/v1/sessions/{}/reports", "Report",
                   [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
                     v1::DriveRequest request;
                     if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
                     absl::StatusOr<std::shared_ptr<LiveSession>> s = sessions.Find(rc, req.path_params[0]);
                     if (!s.ok()) return s.status();
                     return Reply((*s)->ReportOnce(request));
                   }));
  HttpRoute events;
  events.method = "GET";
  events.pattern = "/v1/sessions/{}/events";
  events.stream = [this](HttpRequest& req, HttpResponse* head) { return Events(req, head); };
  r.push_back(std::move(events));
  // Liveness: the process serves. Readiness (/readyz): the startup work behind the open ports is
  // done (the example region mapped, the stored sessions resumed) and the server is not draining.
  // Both answer on the event loop, so a pool full of slow work does not fail the probes.
  r.push_back(Inline("GET", "/healthz", [this](HttpRequest&) {
    const bool serving = !draining.load();
    return JsonResponse(serving ? 200 : 503,
                        absl::StrCat(R"({"status":")", serving ? "SERVING" : "NOT_SERVING", R"(","ready":)",
                                     serving && ready.load() ? "true" : "false", "}"));
  }));
  // On a shared store, readiness also needs the database (the last lease renewal reached it): a
  // replica that cannot store anything takes no traffic, while the others serve.
  r.push_back(Inline("GET", "/readyz", [this](HttpRequest&) {
    const char* status = draining.load()               ? "NOT_SERVING"
                         : !ready.load()               ? "STARTING"
                         : !sessions.store_reachable() ? "STORE_UNAVAILABLE"
                                                       : "SERVING";
    return JsonResponse(std::string(status) == "SERVING" ? 200 : 503, absl::StrCat(R"({"status":")", status, R"("})"));
  }));
  HttpRoute metrics_route;
  metrics_route.method = "GET";
  metrics_route.pattern = "/metrics";
  metrics_route.handle = [this](HttpRequest&) {
    HttpResponse res;
    res.content_type = "text/plain; version=0.0.4";
    res.body = metrics.Render();
    return res;
  };
  r.push_back(std::move(metrics_route));
  // The web view (web/, built in). Its files hold no data, so they need no key: the page sends the
  // key its operator gives it with each API call, like any other client.
  for (const WebAsset& asset : WebAssets()) {
    HttpResponse file;
    file.content_type = std::string(asset.content_type);
    file.body = std::string(asset.body);
    // Nothing but this server: the page works with no other network, and injected markup could
    // not load or send anything elsewhere.
    file.headers = {{"Content-Security-Policy",
                     "default-src 'self'; img-src 'self' data: blob:; style-src 'self'; frame-ancestors 'none'"},
                    {"X-Content-Type-Options", "nosniff"},
                    {"Cache-Control", "no-cache"}};
    const auto serve = [file](HttpRequest&) { return file; };
    r.push_back(Inline("GET", ("/ui/" + std::string(asset.name)).c_str(), serve));
    if (asset.name == "index.html") r.push_back(Inline("GET", "/ui/", serve));
  }
  for (const char* bare : {"/", "/ui"}) {
    r.push_back(Inline("GET", bare, [](HttpRequest&) {
      HttpResponse moved;
      moved.status = 302;
      moved.content_type = "text/plain";
      moved.headers.emplace_back("Location", "/ui/");
      return moved;
    }));
  }
  return r;
}

std::shared_ptr<HttpEventSource> HttpService::Impl::Events(HttpRequest& req, HttpResponse* head) {
  const std::string request_id = NewRequestId();
  RequestContext rc(request_id);
  absl::Status refused = CheckText(req, {"id"});
  if (refused.ok()) refused = AuthorizeRequest(keys, req.Header("authorization"), "SessionEvents", &rc);
  absl::StatusOr<std::shared_ptr<LiveSession>> session = absl::UnknownError("");
  if (refused.ok()) {
    session = sessions.Find(rc, req.path_params[0]);
    refused = session.status();
  }
  if (refused.ok() && draining.load()) refused = absl::UnavailableError("server is shutting down");
  if (refused.ok() && !sessions.TryOpenStream()) {
    refused = absl::ResourceExhaustedError("streams: the server holds its limit of open streams");
  }
  metrics.ObserveRequest("http", "SessionEvents", StatusCodeName(refused.code()), 0);
  if (!refused.ok()) {
    *head = JsonResponse(HttpStatusFor(refused.code()), ErrorJson(refused, request_id));
    head->headers.emplace_back("X-Request-Id", request_id);
    return nullptr;
  }
  head->headers.emplace_back("X-Request-Id", request_id);
  auto holder = std::make_shared<std::weak_ptr<SseSink>>();
  auto sink = std::make_shared<SseSink>(metrics, frame_json,
                                        Param(req, "input_coordinates") == "true" ? (*session)->site_frame() : nullptr,
                                        [this, holder, session = *session] {
                                          std::shared_ptr<SseSink> self = holder->lock();
                                          if (self) session->Unsubscribe(self.get());
                                          sessions.CloseStream();
                                          MutexLock lock(&sinks_mu);
                                          if (self) sinks.erase(self);
                                        });
  *holder = sink;
  {
    MutexLock lock(&sinks_mu);
    sinks.insert(sink);
  }
  (*session)->Subscribe(sink);
  return sink;
}

HttpService::HttpService(Backend& backend, SessionManager& sessions, Metrics& metrics, const ServerConfig& config,
                         ThreadPool& workers, ApiKeys* keys)
    : impl_(std::make_unique<Impl>(backend, sessions, metrics, config, workers, keys)) {
  HttpServerOptions o;
  o.host = config.host;
  o.port = config.http_port;
  o.io_threads = config.http_io_threads;
  o.max_connections = config.max_http_connections;
  o.header_timeout_s = config.http_header_timeout_s;
  o.body_timeout_s = config.http_body_timeout_s;
  o.max_body_bytes = static_cast<size_t>(config.max_message_mb) << 20;
  o.tls_cert_file = config.tls_cert;
  o.tls_key_file = config.tls_key;
  o.tls_client_ca_file = config.tls_client_ca;
  Impl* impl = impl_.get();
  impl_->server = std::make_unique<HttpServer>(
      o, impl_->Routes(), [impl](std::function<void()> task) { return impl->light.TrySubmit(std::move(task)); },
      [impl](std::function<void()> task) { return impl->workers.TrySubmit(std::move(task)); },
      [impl](int status, const std::string& message) { return impl->RenderError(status, message); });
}

HttpService::~HttpService() { Stop(); }

absl::StatusOr<int> HttpService::Start() { return impl_->server->Start(); }

void HttpService::SetDraining() {
  // Open event streams go on: each ends with its session's stop, which on a shared store comes
  // once another server runs the session (SessionManager::HandOver), so a watcher sees no gap.
  impl_->draining = true;
}

void HttpService::CloseStreams() {
  std::set<std::shared_ptr<SseSink>> open;
  {
    MutexLock lock(&impl_->sinks_mu);
    open = impl_->sinks;
  }
  for (const auto& sink : open) sink->Close(absl::UnavailableError("server is shutting down"));
}

int HttpService::connections() const { return impl_->server ? impl_->server->connections() : 0; }

void HttpService::SetReady() { impl_->ready = true; }

void HttpService::Stop() {
  if (!impl_->server) return;
  SetDraining();
  CloseStreams();
  impl_->server->Stop();
}

}  // namespace covplan
