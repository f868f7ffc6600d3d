#include "covplan/server/http_server.h"

#include <algorithm>
#include <atomic>
#include <optional>
#include <thread>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>

#include "absl/strings/str_cat.h"
#include "covplan/sync/mutex.h"

namespace covplan {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
namespace ssl = boost::asio::ssl;
using tcp = net::ip::tcp;

std::chrono::milliseconds Ms(double seconds) { return std::chrono::milliseconds(static_cast<int64_t>(seconds * 1e3)); }

std::vector<std::string> Segments(const std::string& path) {
  std::vector<std::string> out;
  size_t i = 1;
  while (i <= path.size()) {
    const size_t j = std::min(path.find('/', i), path.size());
    out.push_back(path.substr(i, j - i));
    i = j + 1;
  }
  return out;
}

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

bool PercentDecode(const std::string& in, bool plus_is_space, std::string* out) {
  out->clear();
  out->reserve(in.size());
  for (size_t i = 0; i < in.size(); ++i) {
    if (in[i] == '%') {
      if (i + 2 >= in.size()) return false;
      const int hi = HexValue(in[i + 1]);
      const int lo = HexValue(in[i + 2]);
      if (hi < 0 || lo < 0) return false;
      out->push_back(static_cast<char>(hi * 16 + lo));
      i += 2;
    } else if (plus_is_space && in[i] == '+') {
      out->push_back(' ');
    } else {
      out->push_back(in[i]);
    }
  }
  return true;
}

std::string HttpRequest::Query(const std::string& name) const {
  auto it = query.find(name);
  return it == query.end() ? std::string() : it->second;
}

std::string HttpRequest::Header(const std::string& lower_name) const {
  auto it = headers.find(lower_name);
  return it == headers.end() ? std::string() : it->second;
}

struct HttpServer::Impl {
  Impl(HttpServerOptions o, std::vector<HttpRoute> r, Submit l, Submit h, RenderError e)
      : options(std::move(o)), routes(std::move(r)), light(std::move(l)), heavy(std::move(h)), render(std::move(e)) {
    for (const HttpRoute& route : routes) patterns.push_back(Segments(route.pattern));
  }

  const HttpServerOptions options;
  const std::vector<HttpRoute> routes;
  std::vector<std::vector<std::string>> patterns;  // routes[i]'s segments
  const Submit light, heavy;
  const RenderError render;

  // Declared before the io_context: connections destroyed with its pending handlers count down.
  std::atomic<int> connections{0};
  Mutex mu;
  int running ABSL_GUARDED_BY(mu) = 0;  // handlers submitted and not yet finished
  std::atomic<bool> stopping{false};

  net::io_context ioc;
  std::optional<tcp::acceptor> acceptor;
  std::unique_ptr<ssl::context> tls;
  std::vector<std::thread> threads;

  // The route for (method, path), with its {} segments; or nullptr with `allow` listing the
  // methods the path has (empty: no such path).
  const HttpRoute* Match(const std::string& method, const std::string& path, std::vector<std::string>* params,
                         std::string* allow) const {
    const std::vector<std::string> segments = Segments(path);
    allow->clear();
    for (size_t i = 0; i < routes.size(); ++i) {
      const std::vector<std::string>& p = patterns[i];
      if (p.size() != segments.size()) continue;
      std::vector<std::string> captured;
      bool match = true;
      for (size_t k = 0; k < p.size() && match; ++k) {
        if (p[k] == "{}") {
          match = !segments[k].empty();
          captured.push_back(segments[k]);
        } else {
          match = p[k] == segments[k];
        }
      }
      if (!match) continue;
      if (routes[i].method == method) {
        *params = std::move(captured);
        return &routes[i];
      }
      if (allow->find(routes[i].method) == std::string::npos) {
        absl::StrAppend(allow, allow->empty() ? "" : ", ", routes[i].method);
      }
    }
    return nullptr;
  }

  // Runs `task` on an executor, counted so Stop can wait for it; false when refused.
  bool Run(const Submit& submit, std::function<void()> task) {
    {
      MutexLock lock(&mu);
      if (stopping) return false;
      ++running;
    }
    const bool queued = submit([this, task = std::move(task)]() mutable {
      task();
      // What the task holds (its connection, whose strand is the io_context's) goes before the
      // count that lets Stop, and then the destructor, take the io_context down: destroyed after
      // it, on this thread, the strand locked a mutex already destroyed (TSan, SecurityTest).
      task = nullptr;
      MutexLock lock(&mu);
      --running;
    });
    if (!queued) {
      MutexLock lock(&mu);
      --running;
    }
    return queued;
  }

  void Accept();
};

namespace {

// One client connection; Stream is beast::tcp_stream or beast::ssl_stream<beast::tcp_stream>.
// Everything here runs on the connection's strand.
template <class Stream>
class Connection : public std::enable_shared_from_this<Connection<Stream>> {
 public:
  static constexpr bool kTls = !std::is_same_v<Stream, beast::tcp_stream>;

  template <class... Args>
  Connection(HttpServer::Impl& server, Args&&... args)
      : server_(server), stream_(std::forward<Args>(args)...), timer_(stream_.get_executor()) {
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

  void Begin() {
    if constexpr (kTls) {
      Lowest().expires_after(Ms(server_.options.header_timeout_s));
      stream_.async_handshake(ssl::stream_base::server, [self = this->shared_from_this()](beast::error_code ec) {
        if (ec) return self->Close();
        self->ReadHeader();
      });
    } else {
      ReadHeader();
    }
  }

  void ReadHeader() {
    if (server_.stopping) return Close();
    parser_.emplace();
    // The whole header, request line included, up to the header budget plus the target's; the
    // split between 414 and 431 is made once it is read.
    parser_->header_limit(static_cast<uint32_t>(server_.options.max_header_bytes + server_.options.max_target_bytes));
    parser_->body_limit(server_.options.max_body_bytes);
    Lowest().expires_after(Ms(server_.options.header_timeout_s));
    http::async_read_header(stream_, buffer_, *parser_,
                            [self = this->shared_from_this()](beast::error_code ec, size_t) { self->OnHeader(ec); });
  }

  void OnHeader(beast::error_code ec) {
    if (ec) return ReadFailed(ec);
    const auto& header = parser_->get();
    if (over_limit_) return Refuse(503, "server busy: too many connections; retry with backoff");
    if (header.target().size() > server_.options.max_target_bytes) {
      return Refuse(414, absl::StrCat("request target: longer than ", server_.options.max_target_bytes, " bytes"));
    }
    size_t header_bytes = 0;
    for (const auto& field : header) header_bytes += field.name_string().size() + field.value().size() + 4;
    if (header_bytes > server_.options.max_header_bytes) {
      return Refuse(431, absl::StrCat("request header: larger than ", server_.options.max_header_bytes, " bytes"));
    }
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
      return Refuse(413, absl::StrCat("body: larger than ", server_.options.max_body_bytes, " bytes"));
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
    http::request<http::string_body> message = parser_->release();
    keep_alive_ = message.keep_alive();
    auto request = std::make_shared<HttpRequest>();
    request->method = std::string(message.method_string());
    request->peer = peer_;
    const std::string target(message.target());
    const size_t q = target.find('?');
    if (target.empty() || target[0] != '/') return Refuse(400, "request target: must be an absolute path");
    if (!PercentDecode(target.substr(0, q), false, &request->path)) {
      return Refuse(400, "request target: malformed percent escape in the path");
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
          return Refuse(400, "request target: malformed percent escape in the query");
        }
        request->query.emplace(std::move(name), std::move(value));
      }
    }
    for (const auto& field : message) {
      std::string name(field.name_string());
      for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      request->headers[name] = std::string(field.value());
    }
    request->body = std::move(message.body());

    std::string allow;
    const HttpRoute* route = server_.Match(request->method, request->path, &request->path_params, &allow);
    if (!route) {
      HttpResponse response =
          allow.empty() ? server_.render(404, absl::StrCat("no route for ", request->method, " ", request->path))
                        : server_.render(405, absl::StrCat("method ", request->method, " not allowed for ",
                                                           request->path, "; allowed: ", allow));
      if (!allow.empty()) response.headers.emplace_back("Allow", allow);
      return Write(std::move(response));
    }
    auto self = this->shared_from_this();
    auto post = [self](auto fn) { net::post(self->stream_.get_executor(), std::move(fn)); };
    bool queued = false;
    if (route->stream) {
      // Opening a stream is lookups under short locks, bounded by the stream limit, not by the
      // request queue: it runs here, so a burst of watchers reconnecting after a restart is
      // served rather than refused with 429.
      HttpResponse head;
      std::shared_ptr<HttpEventSource> source;
      try {
        source = route->stream(*request, &head);
      } catch (const std::exception& e) {
        source.reset();
        head = server_.render(500, "internal error while opening the event stream");
      }
      if (source) return StartEvents(std::move(source), std::move(head.headers));
      return Write(std::move(head));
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
      queued = server_.Run(submit, [self, route, request, post] {
        HttpResponse response;
        try {
          response = route->handle(*request);
        } catch (const std::exception& e) {
          response = self->server_.render(500, "internal error");
        }
        post([self, response = std::move(response)]() mutable { self->Write(std::move(response)); });
      });
    }
    if (!queued) {
      if (server_.stopping) return Refuse(503, "server is shutting down");
      Write(server_.render(429, "server busy: too many requests in flight; retry with backoff"));
    }
  }

  void Write(HttpResponse response) {
    auto res = std::make_shared<http::response<http::string_body>>(static_cast<http::status>(response.status), 11);
    res->set(http::field::content_type, response.content_type);
    for (const auto& [name, value] : response.headers) res->set(name, value);
    res->body() = std::move(response.body);
    res->keep_alive(keep_alive_ && !server_.stopping);
    res->prepare_payload();
    Lowest().expires_after(Ms(server_.options.write_timeout_s));
    http::async_write(stream_, *res, [self = this->shared_from_this(), res](beast::error_code ec, size_t) {
      if (ec || !res->keep_alive()) return self->Close();
      self->ReadHeader();
    });
  }

  // An event stream: the header, then one chunk per event as the source has them, a comment
  // line after keepalive_event_s without one, and a read that notices the client leaving.
  void StartEvents(std::shared_ptr<HttpEventSource> source, std::vector<std::pair<std::string, std::string>> headers) {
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
        self->WriteChunk(": keepalive\n\n", false);
      }
      self->ArmKeepalive();
    });
  }

  void Pump() {
    if (writing_ || closed_ || !source_) return;
    if (server_.stopping) return Close();
    bool last = false;
    std::string event = source_->Next(&last);
    if (event.empty() && !last) return;
    WriteChunk(std::move(event), last);
  }

  void WriteChunk(std::string text, bool last) {
    writing_ = true;
    chunk_ = std::move(text);
    Lowest().expires_after(Ms(server_.options.write_timeout_s));
    auto done = [self = this->shared_from_this(), last](beast::error_code ec, size_t) {
      self->writing_ = false;
      if (ec) return self->Close();
      self->Lowest().expires_never();
      self->last_write_ = std::chrono::steady_clock::now();
      if (last) return self->FinishEvents();
      self->Pump();
    };
    if (chunk_.empty()) {
      done(beast::error_code(), 0);
    } else {
      net::async_write(stream_, http::make_chunk(net::buffer(chunk_)), std::move(done));
    }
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
  std::string peer_;
  bool over_limit_ = false;
  bool keep_alive_ = true;
  bool closed_ = false;
  bool writing_ = false;
  std::shared_ptr<HttpEventSource> source_;
  std::string chunk_;
  char sink_byte_[64];
  std::chrono::steady_clock::time_point last_write_;
};

}  // namespace

void HttpServer::Impl::Accept() {
  acceptor->async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (ec) {
      if (ec == net::error::operation_aborted || !acceptor->is_open()) return;
      return Accept();  // e.g. out of descriptors: the connection is lost, the listener stays
    }
    const bool over_limit = connections.load() >= options.max_connections;
    if (tls) {
      std::make_shared<Connection<beast::ssl_stream<beast::tcp_stream>>>(*this, std::move(socket), *tls)
          ->Start(over_limit);
    } else {
      std::make_shared<Connection<beast::tcp_stream>>(*this, std::move(socket))->Start(over_limit);
    }
    Accept();
  });
}

HttpServer::HttpServer(HttpServerOptions options, std::vector<HttpRoute> routes, Submit light, Submit heavy,
                       RenderError render_error)
    : impl_(std::make_shared<Impl>(std::move(options), std::move(routes), std::move(light), std::move(heavy),
                                   std::move(render_error))) {}

HttpServer::~HttpServer() { Stop(); }

int HttpServer::connections() const { return impl_->connections.load(); }

absl::StatusOr<int> HttpServer::Start() {
  Impl& s = *impl_;
  const HttpServerOptions& o = s.options;
  if (!o.tls_cert_file.empty() || !o.tls_key_file.empty()) {
    if (o.tls_cert_file.empty() || o.tls_key_file.empty()) {
      return absl::InvalidArgumentError("--tls-cert and --tls-key: give both or neither");
    }
    s.tls = std::make_unique<ssl::context>(ssl::context::tls_server);
    s.tls->set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 | ssl::context::no_sslv3 |
                       ssl::context::no_tlsv1 | ssl::context::no_tlsv1_1 | ssl::context::single_dh_use);
    beast::error_code ec;
    s.tls->use_certificate_chain_file(o.tls_cert_file, ec);
    if (ec)
      return absl::InvalidArgumentError(absl::StrCat("--tls-cert: cannot use ", o.tls_cert_file, ": ", ec.message()));
    s.tls->use_private_key_file(o.tls_key_file, ssl::context::pem, ec);
    if (ec)
      return absl::InvalidArgumentError(absl::StrCat("--tls-key: cannot use ", o.tls_key_file, ": ", ec.message()));
    if (!o.tls_client_ca_file.empty()) {
      s.tls->load_verify_file(o.tls_client_ca_file, ec);
      if (ec) {
        return absl::InvalidArgumentError(
            absl::StrCat("--tls-client-ca: cannot use ", o.tls_client_ca_file, ": ", ec.message()));
      }
      s.tls->set_verify_mode(ssl::verify_peer | ssl::verify_fail_if_no_peer_cert);
    }
  }
  beast::error_code ec;
  const net::ip::address address = net::ip::make_address(o.host, ec);
  if (ec) return absl::InvalidArgumentError(absl::StrCat("--host: not an IP address: \"", o.host, "\""));
  s.acceptor.emplace(s.ioc);
  const tcp::endpoint endpoint(address, static_cast<unsigned short>(o.port));
  s.acceptor->open(endpoint.protocol(), ec);
  if (!ec) s.acceptor->set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) s.acceptor->bind(endpoint, ec);
  if (!ec) s.acceptor->listen(net::socket_base::max_listen_connections, ec);
  if (ec)
    return absl::UnavailableError(
        absl::StrCat("--http-port: cannot listen on ", o.host, ":", o.port, ": ", ec.message()));
  const int port = s.acceptor->local_endpoint().port();
  s.Accept();
  for (int i = 0; i < std::max(1, o.io_threads); ++i) {
    s.threads.emplace_back([&s] {
      for (;;) {
        try {
          s.ioc.run();
          return;
        } catch (const std::exception&) {
          // A handler threw (a programmer error): the loop goes on for the other connections.
        }
      }
    });
  }
  return port;
}

void HttpServer::Stop() {
  Impl& s = *impl_;
  {
    MutexLock lock(&s.mu);
    if (s.stopping && s.threads.empty()) return;
    s.stopping = true;
  }
  if (s.acceptor) {
    net::post(s.ioc, [&s] {
      beast::error_code ec;
      s.acceptor->close(ec);
    });
  }
  {
    MutexLock lock(&s.mu);
    auto idle = [&s]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(s.mu) { return s.running == 0; };
    s.mu.Await(idle);
  }
  s.ioc.stop();
  for (std::thread& t : s.threads) t.join();
  s.threads.clear();
}

}  // namespace covplan
