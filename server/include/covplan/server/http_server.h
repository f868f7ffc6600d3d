// An event-driven HTTP/1.1 server (Boost.Beast on asio, behind this header): a few event-loop
// threads hold every connection, so an open Server-Sent Events stream or a slow client costs a
// socket and a buffer, not a thread. Requests are read under deadlines that do not restart per
// byte (the header within header_timeout_s of the connection's last response, the body within
// body_timeout_s), bounded in size (431 for headers, 414 for the target, 413 for the body, by the
// route's limit), and routed by method and path as soon as the header is read (404 for an unknown
// path, 405 with `Allow` for a known one with another method), so that a route's admission (its
// caller's key) is decided before any body byte is buffered. Handlers never run on the event
// loop (only probes, kInline, do): each is handed to the executor its route names, which may
// refuse (then the client gets the route's busy answer); while it runs, a client that closes the
// connection is noticed (HttpRequest::client_gone). Optional TLS from PEM files, with optional client certificates.
//
//   HttpServer server(options, routes, render_error);
//   absl::StatusOr<int> port = server.Start();
//   server.Stop();   // closes the listener and every connection, waits for running handlers
#ifndef COVPLAN_SERVER_HTTP_SERVER_H_
#define COVPLAN_SERVER_HTTP_SERVER_H_

#include <any>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "covplan/sync/byte_budget.h"

namespace covplan {

struct HttpRequest {
  std::string method;                             // "GET"
  std::string path;                               // percent-decoded, without the query
  std::vector<std::string> path_params;           // the route's {} segments, decoded
  std::multimap<std::string, std::string> query;  // decoded names and values
  std::map<std::string, std::string> headers;     // names lower-cased
  std::string body;
  std::string peer;  // "address:port"
  // What the route's admit step found (the caller, say), for its handler; empty without one.
  std::any admitted;
  // Turns true once the client has closed the connection while the handler runs on a pool (its
  // work should stop: nobody will read the answer). Null for handlers on the event loop.
  std::shared_ptr<const std::atomic<bool>> client_gone;

  bool HasQuery(const std::string& name) const { return query.count(name) > 0; }
  std::string Query(const std::string& name) const;
  std::string Header(const std::string& lower_name) const;
};

struct HttpResponse {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
};

// One event of an event stream, as the bytes `text`, then `shared` from `shared_from` on (bytes
// other streams write too, kept alive and never copied per stream; may be null), then `tail`.
struct HttpEvent {
  std::string text;
  std::shared_ptr<const std::string> shared;
  size_t shared_from = 0;
  std::string tail;
  bool empty() const { return text.empty() && !shared && tail.empty(); }
  // An event of its own bytes only.
  static HttpEvent Text(std::string bytes) {
    HttpEvent e;
    e.text = std::move(bytes);
    return e;
  }
};

// A response of events (text/event-stream): written chunk by chunk as the source has them.
class HttpEventSource {
 public:
  virtual ~HttpEventSource() = default;
  // Called once before the first Next; `wake` may be called from any thread, any number of
  // times, whenever Next may have something new. It must not be called after Cancel returns.
  virtual void SetWake(std::function<void()> wake) = 0;
  // Never blocks: the next event, or an empty one when there is none yet. *last turns true with
  // the final event (the stream ends after it).
  virtual HttpEvent Next(bool* last) = 0;
  // The client went away or the server stops: no more Next; release what the source holds.
  virtual void Cancel() = 0;
};

struct HttpRoute {
  // kInline: on the event loop itself, for handlers that never block (probes);
  // kLight / kHeavy: the executors given to the server.
  enum class Executor { kInline, kLight, kHeavy };
  std::string method;   // "GET", "POST", ...
  std::string pattern;  // "/v1/regions/{}/map": {} matches one non-empty segment
  Executor executor = Executor::kLight;
  // A plain response; runs on the route's executor.
  std::function<HttpResponse(HttpRequest&)> handle;
  // Or an event stream: a source (head's headers go on the stream's header), or null with *head
  // set to the error response. Runs on the server's `open` executor (it may read the store).
  std::function<std::shared_ptr<HttpEventSource>(HttpRequest&, HttpResponse* head)> stream;
  // Optional: runs on the event loop once the request's header is read, before a byte of its body
  // is taken (the caller's key and rate, say); a response refuses the request, whose body is then
  // never read (the connection closes after the answer). Must not block. What it leaves in
  // head.admitted reaches the handler.
  std::function<std::optional<HttpResponse>(HttpRequest& head)> admit;
  // The body's limit on this route, bytes (0: the server's max_body_bytes, which it never exceeds).
  size_t max_body_bytes = 0;
};

struct HttpServerOptions {
  std::string host = "127.0.0.1";
  int port = 0;                   // 0 picks a free port
  int io_threads = 2;             // event-loop threads
  int max_connections = 20000;    // beyond: probes answered, anything else 503, then closed
  double header_timeout_s = 15;   // from accept or the previous response to the header's end
  double body_timeout_s = 60;     // from the header's end to the body's end
  double write_timeout_s = 60;    // one response, or one event's chunk
  double keepalive_event_s = 15;  // an SSE comment line after this long without events
  size_t max_header_bytes = 16 << 10;
  size_t max_target_bytes = 8 << 10;
  size_t max_body_bytes = 16 << 20;
  // Bytes of request bodies all connections may hold at once (null: no bound); a request past it
  // is answered 429 before its body is read.
  std::shared_ptr<ByteBudget> body_budget;
  // The JSON body of the 503 a connection gets when no descriptor is left for it: made before,
  // since nothing that needs a descriptor (or much else) can run at that moment.
  std::string out_of_descriptors_body = R"({"error":{"code":503,"status":"UNAVAILABLE"}})";
  // TLS: both set turns it on (PEM texts, checked by the caller: LoadTlsFiles); client_ca_pem
  // set asks for and verifies client certificates signed by it.
  std::string tls_cert_pem;
  std::string tls_key_pem;
  std::string tls_client_ca_pem;
};

class HttpServer {
 public:
  // Runs `task` on an executor; false when it is full (the request is answered as busy).
  using Submit = std::function<bool(std::function<void()> task)>;
  // The body of an error the server itself answers (no route, too large, bad request, busy).
  // http_status is the status line's code; message names the problem.
  using RenderError = std::function<HttpResponse(int http_status, const std::string& message)>;

  // `light` and `heavy` run the routes' handlers as they name; `open` opens event streams.
  HttpServer(HttpServerOptions options, std::vector<HttpRoute> routes, Submit light, Submit heavy, Submit open,
             RenderError render_error);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds and starts the event loop; the bound port. UNAVAILABLE when it cannot listen,
  // INVALID_ARGUMENT for unreadable TLS files (naming the option).
  absl::StatusOr<int> Start();
  // Stops accepting, closes every connection, and waits for the handlers still running.
  void Stop();
  // Connections open now.
  int connections() const;
  // Connections answered 503 and closed because the process had no descriptor left for them.
  int64_t descriptor_refusals() const;

  struct Impl;  // the event loop and its connections (http_server.cc)

 private:
  std::shared_ptr<Impl> impl_;
};

// Percent-decodes `in`; false on a malformed escape. plus_is_space: '+' decodes to ' ' (queries).
bool PercentDecode(const std::string& in, bool plus_is_space, std::string* out);

}  // namespace covplan

#endif  // COVPLAN_SERVER_HTTP_SERVER_H_
