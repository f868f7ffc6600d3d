#include "covplan/server/http_service.h"

#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <condition_variable>

#include <google/protobuf/util/json_util.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "covplan/server/convert.h"
#include "covplan/server/errors.h"
#include "covplan/server/input_coordinates.h"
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
bool HasParam(const httplib::Request& req, const std::string& snake) {
  return req.has_param(snake) || req.has_param(CamelCase(snake));
}
std::string Param(const httplib::Request& req, const std::string& snake) {
  return req.has_param(snake) ? req.get_param_value(snake) : req.get_param_value(CamelCase(snake));
}

absl::StatusOr<int> IntParam(const httplib::Request& req, const char* name) {
  if (!HasParam(req, name)) return 0;
  const std::string v = Param(req, name);
  try {
    size_t used = 0;
    const int n = std::stoi(v, &used);
    if (used == v.size()) return n;
  } catch (const std::exception&) {
  }
  return absl::InvalidArgumentError(absl::StrCat(name, ": must be an integer, got \"", v, "\""));
}

// A stream of frames to one SSE client: the latest-value mailbox, drained by the HTTP thread.
class SseSink final : public FrameSink {
 public:
  // input_frame: frames in the region's input CRS (?input_coordinates=true); null: local metres.
  SseSink(Metrics& metrics, std::shared_ptr<const SiteFrame> input_frame)
      : metrics_(metrics), input_frame_(std::move(input_frame)) {}
  void Offer(std::shared_ptr<const v1::Frame> frame) override {
    std::lock_guard<std::mutex> lock(mu_);
    if (closed_) return;
    if (pending_) ++metrics_.frames_skipped;
    pending_ = std::move(frame);
    cv_.notify_one();
  }
  void Close(const absl::Status& status) override {
    std::lock_guard<std::mutex> lock(mu_);
    if (closed_) return;
    closed_ = true;
    status_ = status;
    cv_.notify_one();
  }
  // Waits up to `wait` for the next event; "" on timeout. `more` turns false after the end event.
  std::string Next(std::chrono::milliseconds wait, bool& more) {
    std::unique_lock<std::mutex> lock(mu_);
    more = true;
    cv_.wait_for(lock, wait, [this] { return pending_ || closed_; });
    if (pending_) {
      v1::Frame frame = *pending_;
      pending_.reset();
      lock.unlock();
      frame.set_seq(++seq_);
      if (input_frame_) FrameToInput(*input_frame_, &frame).IgnoreError();
      ++metrics_.frames_sent;
      return absl::StrCat("id: ", seq_, "\nevent: frame\ndata: ", ToJson(frame), "\n\n");
    }
    if (closed_) {
      more = false;
      nlohmann::json end = {{"status", StatusCodeName(status_.code())}, {"message", std::string(status_.message())}};
      return absl::StrCat("event: end\ndata: ", end.dump(), "\n\n");
    }
    return "";
  }

 private:
  Metrics& metrics_;
  const std::shared_ptr<const SiteFrame> input_frame_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::shared_ptr<const v1::Frame> pending_;
  bool closed_ = false;
  absl::Status status_;
  int64_t seq_ = 0;
};

}  // namespace

struct HttpService::Impl {
  Impl(Backend& b, SessionManager& s, Metrics& m, const ServerConfig& c) : backend(b), sessions(s), metrics(m), config(c) {}
  Backend& backend;
  SessionManager& sessions;
  Metrics& metrics;
  const ServerConfig& config;
  httplib::Server server;
  std::thread thread;
  std::atomic<bool> draining{false};
  std::atomic<bool> ready{false};  // the example region and the stored sessions are loaded
  std::atomic<int> inflight{0};

  using Handler = std::function<absl::StatusOr<std::string>(const httplib::Request&, const RequestContext&)>;

  // Wraps a JSON handler: request id, the in-flight limit, the error body, metrics and logs.
  httplib::Server::Handler Json(const char* method, Handler handler, bool limited = true) {
    return [this, method, handler = std::move(handler), limited](const httplib::Request& req, httplib::Response& res) {
      const auto start = SteadyClock::now();
      RequestContext rc;
      rc.client_request_id = req.has_header("X-Request-Id") && !req.get_header_value("X-Request-Id").empty() &&
                             req.get_header_value("X-Request-Id").size() <= 64;
      rc.request_id = rc.client_request_id ? req.get_header_value("X-Request-Id") : NewRequestId();
      res.set_header("X-Request-Id", rc.request_id);
      absl::StatusOr<std::string> body;
      if (limited && inflight.fetch_add(1) >= config.max_inflight) {
        ++metrics.rejected;
        body = absl::ResourceExhaustedError("server busy: too many requests in flight; retry with backoff");
      } else {
        body = handler(req, rc);
      }
      if (limited) inflight.fetch_sub(1);
      const absl::Status status = body.status();
      res.status = HttpStatusFor(status.code());
      res.set_content(status.ok() ? *body : ErrorJson(status, rc.request_id), "application/json");
      const double seconds = std::chrono::duration<double>(SteadyClock::now() - start).count();
      metrics.ObserveRequest("http", method, StatusCodeName(status.code()), seconds);
      if (status.ok()) {
        spdlog::debug("[{}] http {} {} {} {:.2f} ms", rc.request_id, req.method, req.path, res.status, seconds * 1e3);
      } else {
        spdlog::info("[{}] http {} {} {} {:.2f} ms: {}", rc.request_id, req.method, req.path, res.status,
                     seconds * 1e3, std::string(status.message()));
      }
    };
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

  absl::StatusOr<v1::ListRequest> ListOf(const httplib::Request& req) {
    v1::ListRequest list;
    absl::StatusOr<int> size = IntParam(req, "page_size");
    if (!size.ok()) return size.status();
    list.set_page_size(*size);
    list.set_page_token(Param(req, "page_token"));
    return list;
  }

  void Routes();
  void Events(const httplib::Request& req, httplib::Response& res);
};

void HttpService::Impl::Routes() {
  using Req = httplib::Request;
  using Ctx = RequestContext;
  server.Post("/v1/regions", Json("CreateRegion", [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
    // The body is GeoJSON, or a CreateRegionRequest ({"geojson": ...} or {"rings": ...}).
    v1::CreateRegionRequest request;
    nlohmann::json j = nlohmann::json::parse(req.body, nullptr, false);
    if (j.is_object() && (j.contains("geojson") || j.contains("rings"))) {
      if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
    } else {
      request.set_geojson(req.body);
    }
    if (Param(req, "build_map") == "true") request.set_build_map(true);
    // The frame may come as query parameters with a bare GeoJSON body: ?crs=EPSG:4326&origin=lon,lat&rotation_deg=..
    if (HasParam(req, "crs")) request.mutable_frame()->set_crs(Param(req, "crs"));
    if (HasParam(req, "rotation_deg")) {
      char* end = nullptr;
      const std::string v = Param(req, "rotation_deg");
      const double r = std::strtod(v.c_str(), &end);
      if (v.empty() || *end) return absl::InvalidArgumentError(absl::StrCat("rotation_deg: not a number: \"", v, "\""));
      request.mutable_frame()->set_rotation_deg(r);
    }
    if (HasParam(req, "origin")) {
      const std::string v = Param(req, "origin");
      double x = 0, y = 0;
      char tail = 0;
      if (std::sscanf(v.c_str(), "%lf,%lf%c", &x, &y, &tail) != 2) {
        return absl::InvalidArgumentError(absl::StrCat("origin: must be X,Y, got \"", v, "\""));
      }
      request.mutable_frame()->mutable_origin()->set_x(x);
      request.mutable_frame()->mutable_origin()->set_y(y);
    }
    return Reply(backend.CreateRegion(rc, request));
  }));
  server.Get("/v1/regions", Json("ListRegions", [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
    absl::StatusOr<v1::ListRequest> list = ListOf(req);
    if (!list.ok()) return list.status();
    return Reply(backend.ListRegions(rc, *list));
  }));
  server.Get(R"(/v1/regions/([^/]+))", Json("GetRegion", [this](const Req& req, const Ctx& rc) {
    return Reply(backend.GetRegion(rc, req.matches[1]));
  }));
  server.Delete(R"(/v1/regions/([^/]+))", Json("DeleteRegion", [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
    const std::string force = Param(req, "force");
    if (!force.empty() && force != "true" && force != "false") {
      return absl::InvalidArgumentError(absl::StrCat("force: must be true or false, got \"", force, "\""));
    }
    return Reply(sessions.DeleteRegion(rc, req.matches[1], force == "true"));
  }));
  server.Get(R"(/v1/regions/([^/]+)/map)", Json("GetMap", [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
    v1::GetMapRequest request;
    request.set_region_id(req.matches[1]);
    absl::StatusOr<int> vertices = IntParam(req, "target_vertices");
    if (!vertices.ok()) return vertices.status();
    request.set_target_vertices(*vertices);
    return Reply(backend.GetMap(rc, request));
  }));
  server.Post(R"(/v1/regions/([^/]+)/points)", Json("MapPoints", [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
    v1::MapPointsRequest request;
    if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
    request.set_region_id(req.matches[1]);
    return Reply(backend.MapPoints(rc, request));
  }));
  server.Post("/v1/densities", Json("CreateDensity", [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
    // The body is a CreateDensityRequest, a DensitySpec, or a density file ("type": ...).
    nlohmann::json j = nlohmann::json::parse(req.body, nullptr, false);
    if (!j.is_object() || !j.contains("density")) return Reply(backend.CreateDensityFromFile(rc, req.body));
    v1::CreateDensityRequest request;
    if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
    return Reply(backend.CreateDensity(rc, request));
  }));
  server.Get("/v1/densities", Json("ListDensities", [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
    absl::StatusOr<v1::ListRequest> list = ListOf(req);
    if (!list.ok()) return list.status();
    return Reply(backend.ListDensities(rc, *list));
  }));
  server.Get(R"(/v1/densities/([^/]+))", Json("GetDensity", [this](const Req& req, const Ctx& rc) {
    return Reply(backend.GetDensity(rc, req.matches[1]));
  }));
  server.Delete(R"(/v1/densities/([^/]+))", Json("DeleteDensity", [this](const Req& req, const Ctx& rc) {
    return Reply(backend.DeleteDensity(rc, req.matches[1]));
  }));
  server.Post("/v1/plans", Json("CreatePlan", [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
    v1::CreatePlanRequest request;
    if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
    return Reply(backend.CreatePlan(rc, request));
  }));
  server.Post("/v1/sessions", Json("CreateSession", [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
    v1::CreateSessionRequest request;
    if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
    return Reply(sessions.Create(rc, request));
  }));
  server.Get("/v1/sessions", Json("ListSessions", [this](const Req& req, const Ctx&) -> absl::StatusOr<std::string> {
    absl::StatusOr<v1::ListRequest> list = ListOf(req);
    if (!list.ok()) return list.status();
    return Reply(sessions.List(*list));
  }));
  server.Get(R"(/v1/sessions/([^/]+))", Json("GetSession", [this](const Req& req, const Ctx&) -> absl::StatusOr<std::string> {
    absl::StatusOr<std::shared_ptr<Session>> s = sessions.Find(req.matches[1]);
    if (!s.ok()) return s.status();
    return ToJson((*s)->Describe());
  }));
  server.Patch(R"(/v1/sessions/([^/]+))", Json("UpdateSession", [this](const Req& req, const Ctx& rc) -> absl::StatusOr<std::string> {
    v1::UpdateSessionRequest request;
    if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
    request.set_id(req.matches[1]);
    return Reply(sessions.Update(rc, request));
  }));
  server.Delete(R"(/v1/sessions/([^/]+))", Json("DeleteSession", [this](const Req& req, const Ctx&) {
    return Reply(sessions.Delete(req.matches[1]));
  }));
  server.Post(R"(/v1/sessions/([^/]+)/reports)", Json("Report", [this](const Req& req, const Ctx&) -> absl::StatusOr<std::string> {
    v1::DriveRequest request;
    if (absl::Status s = ParseJson(req.body, &request); !s.ok()) return s;
    absl::StatusOr<std::shared_ptr<Session>> s = sessions.Find(req.matches[1]);
    if (!s.ok()) return s.status();
    return ToJson((*s)->ReportOnce(request));
  }));
  server.Get(R"(/v1/sessions/([^/]+)/events)", [this](const Req& req, httplib::Response& res) { Events(req, res); });
  // Liveness: the process serves. Readiness (/readyz): the startup work behind the open ports is
  // done (the example region mapped, the stored sessions resumed) and the server is not draining.
  server.Get("/healthz", [this](const Req&, httplib::Response& res) {
    const bool serving = !draining.load();
    res.status = serving ? 200 : 503;
    res.set_content(absl::StrCat(R"({"status":")", serving ? "SERVING" : "NOT_SERVING", R"(","ready":)",
                                 serving && ready.load() ? "true" : "false", "}"),
                    "application/json");
  });
  server.Get("/readyz", [this](const Req&, httplib::Response& res) {
    const char* status = draining.load() ? "NOT_SERVING" : ready.load() ? "SERVING" : "STARTING";
    res.status = std::string(status) == "SERVING" ? 200 : 503;
    res.set_content(absl::StrCat(R"({"status":")", status, R"("})"), "application/json");
  });
  server.Get("/metrics", [this](const Req&, httplib::Response& res) {
    res.set_content(metrics.Render(), "text/plain; version=0.0.4");
  });
  server.set_error_handler([](const Req& req, httplib::Response& res) {
    if (!res.body.empty()) return;
    const absl::Status status = res.status == 404
                                    ? absl::NotFoundError(absl::StrCat("no route for ", req.method, " ", req.path))
                                    : absl::Status(absl::StatusCode::kInvalidArgument,
                                                   absl::StrCat("HTTP ", res.status, " for ", req.method, " ", req.path));
    res.set_content(ErrorJson(status, NewRequestId()), "application/json");
  });
  server.set_exception_handler([](const Req&, httplib::Response& res, std::exception_ptr) {
    res.status = 500;
    res.set_content(ErrorJson(absl::InternalError("unexpected error"), NewRequestId()), "application/json");
  });
}

void HttpService::Impl::Events(const httplib::Request& req, httplib::Response& res) {
  const std::string request_id = NewRequestId();
  res.set_header("X-Request-Id", request_id);
  absl::StatusOr<std::shared_ptr<Session>> session = sessions.Find(req.matches[1]);
  absl::Status refused = session.status();
  if (refused.ok() && !sessions.TryOpenStream()) {
    refused = absl::ResourceExhaustedError("streams: the server holds its limit of open streams");
  }
  metrics.ObserveRequest("http", "SessionEvents", StatusCodeName(refused.code()), 0);
  if (!refused.ok()) {
    res.status = HttpStatusFor(refused.code());
    res.set_content(ErrorJson(refused, request_id), "application/json");
    return;
  }
  auto sink = std::make_shared<SseSink>(
      metrics, Param(req, "input_coordinates") == "true" ? (*session)->site_frame() : nullptr);
  (*session)->Subscribe(sink);
  res.set_header("Cache-Control", "no-cache");
  auto last_write = std::make_shared<SteadyClock::time_point>(SteadyClock::now());
  res.set_chunked_content_provider(
      "text/event-stream",
      [this, sink, last_write](size_t, httplib::DataSink& out) {
        if (draining.load()) sink->Close(absl::UnavailableError("server is shutting down"));
        bool more = true;
        std::string event = sink->Next(std::chrono::milliseconds(250), more);
        if (event.empty() && SteadyClock::now() - *last_write > std::chrono::seconds(15)) event = ": keepalive\n\n";
        if (!event.empty()) {
          if (!out.write(event.data(), event.size())) return false;
          *last_write = SteadyClock::now();
        }
        if (!more) out.done();
        return true;
      },
      [this, sink, session = *session](bool) {
        session->Unsubscribe(sink.get());
        sessions.CloseStream();
      });
}

HttpService::HttpService(Backend& backend, SessionManager& sessions, Metrics& metrics, const ServerConfig& config)
    : impl_(std::make_unique<Impl>(backend, sessions, metrics, config)) {
  impl_->Routes();
  const int threads = config.http_threads;
  impl_->server.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  impl_->server.set_payload_max_length(static_cast<size_t>(config.max_message_mb) << 20);
  impl_->server.set_read_timeout(30);
  impl_->server.set_write_timeout(30);
}

HttpService::~HttpService() { Stop(); }

absl::StatusOr<int> HttpService::Start() {
  const ServerConfig& c = impl_->config;
  const int port = c.http_port == 0 ? impl_->server.bind_to_any_port(c.host)
                                    : (impl_->server.bind_to_port(c.host, c.http_port) ? c.http_port : -1);
  if (port <= 0) return absl::UnavailableError(absl::StrCat("--http-port: cannot listen on ", c.host, ":", c.http_port));
  impl_->thread = std::thread([this] { impl_->server.listen_after_bind(); });
  // stop() before the accept loop runs would be lost and leave the loop running: wait for it.
  for (int k = 0; k < 5000 && !impl_->server.is_running(); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return port;
}

void HttpService::SetDraining() { impl_->draining = true; }
void HttpService::SetReady() { impl_->ready = true; }

void HttpService::Stop() {
  impl_->draining = true;
  impl_->server.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

}  // namespace covplan
