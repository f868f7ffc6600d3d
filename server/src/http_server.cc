#include "covplan/server/http_server.h"

#include <algorithm>
#include <atomic>
#include <optional>
#include <thread>

#include <sys/socket.h>
#include <unistd.h>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/ssl.hpp>

#include "absl/strings/str_cat.h"
#include "covplan/sync/mutex.h"
#include "http/connection.h"
#include "http/server_impl.h"

namespace covplan {

using http_internal::Connection;
namespace beast = boost::beast;
namespace net = boost::asio;
namespace ssl = boost::asio::ssl;
using tcp = net::ip::tcp;

void HttpServer::Impl::Accept() {
  acceptor->async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (ec) {
      if (ec == net::error::operation_aborted || !acceptor->is_open()) return;
      if (ec == net::error::no_descriptors || ec == beast::errc::too_many_files_open_in_system) {
        RefuseWithoutDescriptor();
      }
      return AcceptLater();
    }
    accept_backoff = std::chrono::milliseconds(0);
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

void HttpServer::Impl::AcceptLater() {
  accept_backoff = std::clamp(accept_backoff * 2, std::chrono::milliseconds(10), std::chrono::milliseconds(500));
  accept_timer->expires_after(accept_backoff);
  accept_timer->async_wait([this](beast::error_code ec) {
    if (!ec && acceptor->is_open()) Accept();
  });
}

void HttpServer::Impl::RefuseWithoutDescriptor() {
  spare.Release();
  // The listener is non-blocking (Start): with nobody waiting this returns at once.
  const int fd = ::accept4(acceptor->native_handle(), nullptr, nullptr, SOCK_CLOEXEC);
  if (fd >= 0) {
    if (!tls) {
      // One non-blocking send into the new socket's empty buffer: it fits, or the client loses it.
      ::send(fd, no_descriptor_answer.data(), no_descriptor_answer.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    }
    ::close(fd);
    ++descriptor_refusals;
  }
  spare.Take();
}

HttpServer::HttpServer(HttpServerOptions options, std::vector<HttpRoute> routes, Submit light, Submit heavy,
                       Submit open, RenderError render_error)
    : impl_(std::make_shared<Impl>(std::move(options), std::move(routes), std::move(light), std::move(heavy),
                                   std::move(open), std::move(render_error))) {}

HttpServer::~HttpServer() { Stop(); }

int HttpServer::connections() const { return impl_->connections.load(); }

int64_t HttpServer::descriptor_refusals() const { return impl_->descriptor_refusals.load(); }

absl::StatusOr<int> HttpServer::Start() {
  Impl& s = *impl_;
  const HttpServerOptions& o = s.options;
  if (!o.tls_cert_pem.empty() || !o.tls_key_pem.empty()) {
    if (o.tls_cert_pem.empty() || o.tls_key_pem.empty()) {
      return absl::InvalidArgumentError("--tls-cert and --tls-key: give both or neither");
    }
    s.tls = std::make_unique<ssl::context>(ssl::context::tls_server);
    s.tls->set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 | ssl::context::no_sslv3 |
                       ssl::context::no_tlsv1 | ssl::context::no_tlsv1_1 | ssl::context::single_dh_use);
    beast::error_code ec;
    s.tls->use_certificate_chain(net::buffer(o.tls_cert_pem), ec);
    if (ec) return absl::InvalidArgumentError(absl::StrCat("--tls-cert: cannot use the certificate: ", ec.message()));
    s.tls->use_private_key(net::buffer(o.tls_key_pem), ssl::context::pem, ec);
    if (ec) return absl::InvalidArgumentError(absl::StrCat("--tls-key: cannot use the key: ", ec.message()));
    if (!o.tls_client_ca_pem.empty()) {
      s.tls->add_certificate_authority(net::buffer(o.tls_client_ca_pem), ec);
      if (ec) return absl::InvalidArgumentError(absl::StrCat("--tls-client-ca: cannot use the CA: ", ec.message()));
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
  s.acceptor->native_non_blocking(true, ec);
  s.accept_timer.emplace(s.ioc);
  s.no_descriptor_answer = absl::StrCat(
      "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\n"
      "Content-Length: ",
      o.out_of_descriptors_body.size(), "\r\nRetry-After: 1\r\nConnection: close\r\n\r\n", o.out_of_descriptors_body);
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
      if (s.accept_timer) s.accept_timer->cancel();
    });
  }
  {
    MutexLock lock(&s.mu);
    auto idle = [&s]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(s.mu) { return s.running == 0; };
    s.mu.Await(idle);
    // The last handlers' answers are on their way out on the loop: let them be written, for at
    // most 2 s (a client that does not read must not hold the drain up).
    auto written = [&s]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(s.mu) { return s.answering <= 0; };
    s.mu.AwaitFor(written, std::chrono::seconds(2));
  }
  s.ioc.stop();
  for (std::thread& t : s.threads) t.join();
  s.threads.clear();
}

}  // namespace covplan
