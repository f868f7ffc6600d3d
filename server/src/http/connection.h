// One HTTP client connection of the server: reading a request within its timeouts, routing it,
// running its handler on the route's executor, writing the response, or streaming an event
// source's events with keep-alive comments. Private to the covplan_http_server target.
//
//   std::make_shared<Connection<beast::tcp_stream>>(*impl, std::move(socket))->Start(over_limit);
#ifndef COVPLAN_SERVER_HTTP_CONNECTION_H_
#define COVPLAN_SERVER_HTTP_CONNECTION_H_

#include <sys/socket.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>

#include "absl/strings/str_cat.h"
#include "covplan/server/http_server.h"
#include "http/server_impl.h"

namespace covplan::http_internal {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
namespace ssl = boost::asio::ssl;
using tcp = net::ip::tcp;

inline std::chrono::milliseconds Ms(double seconds) {
  return std::chrono::milliseconds(static_cast<int64_t>(seconds * 1e3));
}

// The header window of a connection accepted past the cap, seconds.
inline constexpr double kOverLimitHeaderS = 2;

// One client connection; Stream is beast::tcp_stream or beast::ssl_stream<beast::tcp_stream>.
// Everything here runs on the connection's strand.
template <class Stream>
class Connection : public std::enable_shared_from_this<Connection<Stream>> {
 public:
  static constexpr bool kTls = !std::is_same_v<Stream, beast::tcp_stream>;

  template <class... Args>
  explicit Connection(HttpServer::Impl& server, Args&&... args)
      : server_(server),
        stream_(std::forward<Args>(args)...),
        timer_(stream_.get_executor()),
        body_bytes_(server.options.body_budget.get()) {
    ++server_.connections;
  }
  ~Connection() {
    if (source_) source_->Cancel();
    --server_.connections;
  }

  void Start(bool over_limit) {
    beast::error_code ec;
    const tcp::endpoint peer = Lowest().socket().remote_endpoint(ec);
    if (!ec) peer_ = absl::StrCat(peer.address().to_string(), ":", peer.port());
    over_limit_ = over_limit;
    net::dispatch(stream_.get_executor(), [self = this->shared_from_this()] { self->Begin(); });
  }

 private:
  beast::tcp_stream& Lowest() { return beast::get_lowest_layer(stream_); }

  // A connection past the cap has a short window for its header (it only holds a descriptor to
  // answer a probe or say 503); others the configured one.
  double HeaderTimeout() const {
    return over_limit_ ? std::min(server_.options.header_timeout_s, kOverLimitHeaderS)
                       : server_.options.header_timeout_s;
  }

  void Begin() {
    if constexpr (kTls) {
      Lowest().expires_after(Ms(HeaderTimeout()));
      stream_.async_handshake(ssl::stream_base::server, [self = this->shared_from_this()](beast::error_code ec) {
        if (ec) return self->Close();
        self->ReadHeader();
      });
    } else {
      ReadHeader();
    }
  }

  void ReadHeader() {
    body_bytes_.Reset();
    if (server_.stopping) return Close();
    parser_.emplace();
    // The whole header, request line included, up to the header budget plus the target's; the
    // split between 414 and 431 is made once it is read.
    parser_->header_limit(static_cast<uint32_t>(server_.options.max_header_bytes + server_.options.max_target_bytes));
    // The body's limit is its route's, known once the header is read (OnHeader); none until then,
    // so that a declared length is judged by the route it is for. (Not boost::none: Boost 1.74's
    // parser compares a length with the optional, and every length is more than none.)
    parser_->body_limit(std::numeric_limits<std::uint64_t>::max());
    body_limit_ = server_.options.max_body_bytes;
    Lowest().expires_after(Ms(HeaderTimeout()));
    http::async_read_header(stream_, buffer_, *parser_,
                            [self = this->shared_from_this()](beast::error_code ec, size_t) { self->OnHeader(ec); });
  }

  void OnHeader(beast::error_code ec) {
    if (ec) return ReadFailed(ec);
    const auto& header = parser_->get();
    keep_alive_ = header.keep_alive();
    // A body not read yet when the request is answered is drained, not parsed (Linger).
    unread_body_ = !parser_->is_done();
    if (header.target().size() > server_.options.max_target_bytes) {
      return Refuse(414, absl::StrCat("request target: longer than ", server_.options.max_target_bytes, " bytes"));
    }
    size_t header_bytes = 0;
    for (const auto& field : header) header_bytes += field.name_string().size() + field.value().size() + 4;
    if (header_bytes > server_.options.max_header_bytes) {
      return Refuse(431, absl::StrCat("request header: larger than ", server_.options.max_header_bytes, " bytes"));
    }
    request_ = std::make_shared<HttpRequest>();
    request_->peer = peer_;
    if (std::optional<std::string> bad = ReadHead(header, request_.get())) return Refuse(400, *bad);
    std::string allow;
    route_ = server_.routes.Match(request_->method, request_->path, &request_->path_params, &allow);
    // Past the connection cap only the probes (answered on the event loop, costing no queue) are
    // served, so /healthz answers while the cap holds; the connection closes after its answer.
    if (over_limit_) {
      keep_alive_ = false;
      if (!route_ || route_->executor != HttpRoute::Executor::kInline) {
        return Refuse(503, "server busy: too many connections; retry with backoff");
      }
    }
    if (!route_) {
      HttpResponse response =
          allow.empty() ? server_.render(404, absl::StrCat("no route for ", request_->method, " ", request_->path))
                        : server_.render(405, absl::StrCat("method ", request_->method, " not allowed for ",
                                                           request_->path, "; allowed: ", allow));
      if (!allow.empty()) response.headers.emplace_back("Allow", allow);
      return Answer(std::move(response));
    }
    // The caller is admitted (its key, role and rate) before a byte of the body is taken.
    if (route_->admit) {
      std::optional<HttpResponse> refused;
      try {
        refused = route_->admit(*request_);
      } catch (const std::exception& e) {
        refused = server_.render(500, "internal error");
      }
      if (refused) return Answer(std::move(*refused));
    }
    body_limit_ = route_->max_body_bytes > 0 ? std::min(route_->max_body_bytes, server_.options.max_body_bytes)
                                             : server_.options.max_body_bytes;
    if (const boost::optional<uint64_t> length = parser_->content_length(); length && *length > body_limit_) {
      return Refuse(413, absl::StrCat("body: larger than ", body_limit_, " bytes"));
    }
    // The body's bytes come out of the server's budget for bodies buffered at once, before any
    // is read: its declared length, or the route's limit for a chunked one.
    const boost::optional<uint64_t> length = parser_->content_length();
    const size_t expected = length ? static_cast<size_t>(*length) : (parser_->chunked() ? body_limit_ : 0);
    if (expected > 0 && !body_bytes_.Grow(expected)) {
      return Refuse(429, absl::StrCat("server busy: the request bodies being received hold the server's ",
                                      server_.options.body_budget->limit() >> 20, " MiB for them; retry with backoff"));
    }
    parser_->body_limit(body_limit_);  // no body byte is parsed yet
    if (beast::iequals(header[http::field::expect], "100-continue")) {
      auto cont = std::make_shared<http::response<http::empty_body>>(http::status::continue_, header.version());
      Lowest().expires_after(Ms(server_.options.write_timeout_s));
      http::async_write(stream_, *cont, [self = this->shared_from_this(), cont](beast::error_code ec, size_t) {
        if (ec) return self->Close();
        self->ReadBody();
      });
      return;
    }
    ReadBody();
  }

  // The request line's target (path and query, decoded) and the header's fields; the problem
  // when the target is malformed.
  static std::optional<std::string> ReadHead(const http::request_parser<http::string_body>::value_type& header,
                                             HttpRequest* request) {
    request->method = std::string(header.method_string());
    const std::string target(header.target());
    const size_t q = target.find('?');
    if (target.empty() || target[0] != '/') return "request target: must be an absolute path";
    if (!PercentDecode(target.substr(0, q), false, &request->path)) {
      return "request target: malformed percent escape in the path";
    }
    if (q != std::string::npos) {
      const std::string query = target.substr(q + 1);
      size_t i = 0;
      while (i <= query.size()) {
        const size_t j = std::min(query.find('&', i), query.size());
        const std::string pair = query.substr(i, j - i);
        i = j + 1;
        if (pair.empty()) continue;
        const size_t eq = pair.find('=');
        std::string name, value;
        if (!PercentDecode(pair.substr(0, eq), true, &name) ||
            !PercentDecode(eq == std::string::npos ? "" : pair.substr(eq + 1), true, &value)) {
          return "request target: malformed percent escape in the query";
        }
        request->query.emplace(std::move(name), std::move(value));
      }
    }
    for (const auto& field : header) {
      std::string name(field.name_string());
      for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      request->headers[name] = std::string(field.value());
    }
    return std::nullopt;
  }

  // Answers the request without reading (more of) its body: a body still to come is drained
  // after the answer and the connection closed, never parsed as the next request.
  void Answer(HttpResponse response) {
    if (unread_body_) keep_alive_ = false;
    Write(std::move(response));
  }

  void ReadBody() {
    Lowest().expires_after(Ms(server_.options.body_timeout_s));
    http::async_read(stream_, buffer_, *parser_,
                     [self = this->shared_from_this()](beast::error_code ec, size_t) { self->OnBody(ec); });
  }

  void ReadFailed(beast::error_code ec) {
    if (ec == http::error::end_of_stream || ec == net::error::eof || ec == beast::error::timeout ||
        ec == net::error::operation_aborted || ec == net::error::connection_reset) {
      return Close();  // a timed-out stream is closed already
    }
    if (ec == http::error::header_limit) {
      // 414 when the request line alone is past the budget, 431 for the header fields.
      const std::string head = beast::buffers_to_string(buffer_.data());
      const bool long_line = head.find("\r\n") == std::string::npos;
      return Refuse(long_line ? 414 : 431, long_line ? "request target: too long" : "request header: too large");
    }
    if (ec == http::error::body_limit) {
      unread_body_ = true;  // drained after the answer
      return Refuse(413, absl::StrCat("body: larger than ", body_limit_, " bytes"));
    }
    Refuse(400, absl::StrCat("malformed HTTP request: ", ec.message()));
  }

  // Answers an error the server itself found and closes the connection after it.
  void Refuse(int status, const std::string& message) {
    keep_alive_ = false;
    Write(server_.render(status, message));
  }

  void OnBody(beast::error_code ec) {
    if (ec) return ReadFailed(ec);
    unread_body_ = false;
    std::shared_ptr<HttpRequest> request = std::move(request_);
    const HttpRoute* route = route_;
    request->body = std::move(parser_->release().body());
    auto self = this->shared_from_this();
    auto post = [self](auto fn) { net::post(self->stream_.get_executor(), std::move(fn)); };
    bool queued = false;
    if (route->stream) {
      // Opening a stream may read the store (a session not running here), which can stall (a
      // database paused): it runs on its own executor, never on the event loop, whose queue is
      // bounded by the stream limit rather than the request queue, so a burst of watchers
      // reconnecting after a restart is served rather than refused with 429.
      queued = server_.Run(server_.open, [self, route, request, post] {
        auto head = std::make_shared<HttpResponse>();
        std::shared_ptr<HttpEventSource> source;
        try {
          source = route->stream(*request, head.get());
        } catch (const std::exception& e) {
          source.reset();
          *head = self->server_.render(500, "internal error while opening the event stream");
        }
        post([self, source = std::move(source), head]() mutable {
          if (source) return self->StartEvents(std::move(source), head->headers);
          self->Write(std::move(*head));
        });
      });
    } else if (route->executor == HttpRoute::Executor::kInline) {
      HttpResponse response;
      try {
        response = route->handle(*request);
      } catch (const std::exception& e) {
        response = server_.render(500, "internal error");
      }
      return Write(std::move(response));
    } else {
      const HttpServer::Submit& submit = route->executor == HttpRoute::Executor::kHeavy ? server_.heavy : server_.light;
      gone_ = std::make_shared<std::atomic<bool>>(false);
      request->client_gone = gone_;
      queued = server_.Run(submit, [self, route, request, post] {
        HttpResponse response;
        try {
          response = route->handle(*request);
        } catch (const std::exception& e) {
          response = self->server_.render(500, "internal error");
        }
        // Counted before the handler's own count goes: Stop waits for the answer's write too.
        self->server_.AnswerPosted();
        post([self, response = std::move(response)]() mutable {
          self->answer_counted_ = true;
          self->Write(std::move(response));
        });
      });
    }
    if (queued) {
      // A handler's client may leave while it runs; an event stream's is watched once it streams.
      if (!route->stream) WatchPeer();
      return;
    }
    if (server_.stopping) return Refuse(503, "server is shutting down");
    Write(server_.render(429, "server busy: too many requests in flight; retry with backoff"));
  }

  // While the request's handler runs on a pool: a client that closes its side (a read of no
  // bytes, or a reset) is gone, and the handler's work stops (HttpRequest::client_gone). Bytes
  // that arrive end the watch without a verdict: a pipelined request, or a TLS record, is not a
  // departure.
  void WatchPeer() {
    watching_ = true;
    const uint64_t watch = ++watch_;
    Lowest().socket().async_wait(
        tcp::socket::wait_read, [self = this->shared_from_this(), watch](beast::error_code ec) {
          // The answer is being written (the wait was cancelled), or this is an earlier request's
          // cancelled wait completing after the next request's began.
          if (!self->watching_ || watch != self->watch_) return;
          if (ec) {
            self->watching_ = false;
            if (ec != net::error::operation_aborted && self->gone_) self->gone_->store(true);
            return;
          }
          char byte = 0;
          const ssize_t n = ::recv(self->Lowest().socket().native_handle(), &byte, 1, MSG_PEEK | MSG_DONTWAIT);
          if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return self->WatchPeer();
          self->watching_ = false;
          if (n <= 0 && self->gone_) self->gone_->store(true);
        });
  }

  void Write(HttpResponse response) {
    if (watching_) {
      watching_ = false;
      beast::error_code ec;
      Lowest().socket().cancel(ec);
    }
    gone_.reset();
    body_bytes_.Reset();  // the handler is done with the body
    auto res = std::make_shared<http::response<http::string_body>>(static_cast<http::status>(response.status), 11);
    res->set(http::field::content_type, response.content_type);
    for (const auto& [name, value] : response.headers) res->set(name, value);
    res->body() = std::move(response.body);
    res->keep_alive(keep_alive_ && !server_.stopping);
    res->prepare_payload();
    Lowest().expires_after(Ms(server_.options.write_timeout_s));
    http::async_write(stream_, *res, [self = this->shared_from_this(), res](beast::error_code ec, size_t) {
      if (self->answer_counted_) {
        self->answer_counted_ = false;
        self->server_.AnswerWritten();
      }
      if (ec) return self->Close();
      if (!res->keep_alive()) return self->unread_body_ ? self->Linger() : self->Close();
      self->ReadHeader();
    });
  }

  // After answering a request whose body was not read: the sending side is shut, and what the
  // client still sends is read and dropped, for at most kLingerSeconds and kLingerBytes, so that
  // closing with unread bytes (a TCP reset) does not destroy the answer before a client that
  // sends its whole body first reads it.
  static constexpr double kLingerSeconds = 1;
  static constexpr size_t kLingerBytes = size_t{64} << 20;
  static constexpr size_t kDrainBytes = 16 << 10;
  void Linger() {
    beast::error_code ec;
    Lowest().socket().shutdown(tcp::socket::shutdown_send, ec);
    if (ec) return Close();
    drain_ = std::make_unique<char[]>(kDrainBytes);
    drained_ = 0;
    Lowest().expires_after(Ms(kLingerSeconds));
    Drain();
  }
  void Drain() {
    Lowest().async_read_some(net::buffer(drain_.get(), kDrainBytes),
                             [self = this->shared_from_this()](beast::error_code ec, size_t n) {
                               self->drained_ += n;
                               if (ec || self->drained_ > kLingerBytes) return self->Close();
                               self->Drain();
                             });
  }

  // An event stream: the header, then one chunk per event as the source has them, a comment
  // line after keepalive_event_s without one, and a read that notices the client leaving.
  void StartEvents(std::shared_ptr<HttpEventSource> source,
                   const std::vector<std::pair<std::string, std::string>>& headers) {
    source_ = std::move(source);
    auto weak = this->weak_from_this();
    auto executor = stream_.get_executor();
    source_->SetWake([weak, executor] {
      net::post(executor, [weak] {
        if (auto self = weak.lock()) self->Pump();
      });
    });
    auto res = std::make_shared<http::response<http::empty_body>>(http::status::ok, 11);
    res->set(http::field::content_type, "text/event-stream");
    res->set(http::field::cache_control, "no-cache");
    for (const auto& [name, value] : headers) res->set(name, value);
    res->chunked(true);
    auto serializer = std::make_shared<http::response_serializer<http::empty_body>>(*res);
    writing_ = true;
    Lowest().expires_after(Ms(server_.options.write_timeout_s));
    http::async_write_header(stream_, *serializer,
                             [self = this->shared_from_this(), res, serializer](beast::error_code ec, size_t) {
                               self->writing_ = false;
                               if (ec) return self->Close();
                               self->Lowest().expires_never();
                               self->last_write_ = std::chrono::steady_clock::now();
                               self->WatchClient();
                               self->ArmKeepalive();
                               self->Pump();
                             });
  }

  void WatchClient() {
    stream_.async_read_some(net::buffer(sink_byte_), [self = this->shared_from_this()](beast::error_code ec, size_t) {
      if (ec) return self->Close();
      self->WatchClient();  // whatever a client sends on an event stream is ignored
    });
  }

  void ArmKeepalive() {
    timer_.expires_after(Ms(server_.options.keepalive_event_s / 3));
    timer_.async_wait([self = this->shared_from_this()](beast::error_code ec) {
      if (ec || self->closed_) return;
      if (!self->writing_ &&
          std::chrono::steady_clock::now() - self->last_write_ >= Ms(self->server_.options.keepalive_event_s)) {
        self->WriteChunk(HttpEvent::Text(": keepalive\n\n"), false);
      }
      self->ArmKeepalive();
    });
  }

  void Pump() {
    if (writing_ || closed_ || !source_) return;
    if (server_.stopping) return Close();
    bool last = false;
    HttpEvent event = source_->Next(&last);
    if (event.empty() && !last) return;
    WriteChunk(std::move(event), last);
  }

  void WriteChunk(HttpEvent event, bool last) {
    writing_ = true;
    event_ = std::move(event);
    Lowest().expires_after(Ms(server_.options.write_timeout_s));
    auto done = [self = this->shared_from_this(), last](beast::error_code ec, size_t) {
      self->writing_ = false;
      self->event_.shared.reset();  // let the frame's bytes go with the frame
      if (ec) return self->Close();
      self->Lowest().expires_never();
      self->last_write_ = std::chrono::steady_clock::now();
      if (last) return self->FinishEvents();
      self->Pump();
    };
    // One chunk of three buffers, the shared one not copied: one write, whatever the frame's size.
    const std::string_view shared =
        event_.shared ? std::string_view(*event_.shared).substr(std::min(event_.shared_from, event_.shared->size()))
                      : std::string_view();
    // An empty chunk would end the body: write none.
    if (event_.text.size() + shared.size() + event_.tail.size() == 0) return done(beast::error_code(), 0);
    const std::array<net::const_buffer, 3> parts = {net::buffer(event_.text), net::buffer(shared.data(), shared.size()),
                                                    net::buffer(event_.tail)};
    net::async_write(stream_, http::make_chunk(parts), std::move(done));
  }

  void FinishEvents() {
    writing_ = true;
    Lowest().expires_after(Ms(server_.options.write_timeout_s));
    net::async_write(stream_, http::make_chunk_last(),
                     [self = this->shared_from_this()](beast::error_code, size_t) { self->Close(); });
  }

  void Close() {
    if (closed_) return;
    closed_ = true;
    if (source_) {
      source_->Cancel();
      source_.reset();
    }
    timer_.cancel();
    beast::error_code ec;
    Lowest().socket().shutdown(tcp::socket::shutdown_both, ec);
    Lowest().close();
  }

  HttpServer::Impl& server_;
  Stream stream_;
  net::steady_timer timer_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<HttpRequest> request_;  // the request being read: its head, then its body
  const HttpRoute* route_ = nullptr;      // its route, once its head is read
  size_t body_limit_ = 0;                 // bytes, its route's
  bool unread_body_ = false;              // its body is still to come
  std::string peer_;
  ByteReservation body_bytes_;  // the request's body's share of options.body_budget, until answered
  bool over_limit_ = false;
  bool keep_alive_ = true;
  bool closed_ = false;
  bool writing_ = false;
  bool watching_ = false;                    // WatchPeer's wait is outstanding
  bool answer_counted_ = false;              // the write under way is a handler's answer (answering)
  uint64_t watch_ = 0;                       // which WatchPeer's wait is the current one
  std::shared_ptr<std::atomic<bool>> gone_;  // the running handler's HttpRequest::client_gone
  std::shared_ptr<HttpEventSource> source_;
  HttpEvent event_;  // the event being written
  char sink_byte_[64];
  // From Linger to the connection's end (a read may still be in flight into it after Close).
  std::unique_ptr<char[]> drain_;
  size_t drained_ = 0;
  std::chrono::steady_clock::time_point last_write_;
};

}  // namespace covplan::http_internal

#endif  // COVPLAN_SERVER_HTTP_CONNECTION_H_
