// The HTTP server's state (HttpServer::Impl): its options, routes and executors, the io_context
// and its threads, the acceptor (with its back-off and spare descriptor), the TLS context, and
// the count of handlers running that Stop waits for. Shared by the server (http_server.cc) and its connections
// (http/connection.h).
//
//   impl->Run(impl->light, [conn] { conn->Handle(); });   // false: refused (stopping or full)
#ifndef COVPLAN_SERVER_HTTP_SERVER_IMPL_H_
#define COVPLAN_SERVER_HTTP_SERVER_IMPL_H_

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/asio/steady_timer.hpp>

#include "covplan/server/http_server.h"
#include "covplan/sync/mutex.h"
#include "http/route_table.h"
#include "http/spare_descriptor.h"

namespace covplan {

struct HttpServer::Impl {
  Impl(HttpServerOptions o, std::vector<HttpRoute> r, Submit l, Submit h, Submit s, RenderError e)
      : options(std::move(o)),
        routes(std::move(r)),
        light(std::move(l)),
        heavy(std::move(h)),
        open(std::move(s)),
        render(std::move(e)) {}

  const HttpServerOptions options;
  const http_internal::RouteTable routes;
  const Submit light, heavy, open;  // open: event streams' opening
  const RenderError render;

  // Declared before the io_context: connections destroyed with its pending handlers count down.
  std::atomic<int> connections{0};
  Mutex mu;
  int running ABSL_GUARDED_BY(mu) = 0;  // handlers submitted and not yet finished
  // Answers of finished handlers not yet written: Stop waits for them too (bounded), or a drain
  // that stops the loop right after the last handler drops the answer it just made (seen under
  // ASan: a plan's 503 "server is shutting down" logged, never sent).
  int answering ABSL_GUARDED_BY(mu) = 0;
  std::atomic<bool> stopping{false};

  boost::asio::io_context ioc;
  std::optional<boost::asio::ip::tcp::acceptor> acceptor;
  // Accepting again after a failed accept (out of descriptors, say) waits this long, doubling to
  // half a second: a listener that stays readable must not spin a core. Touched by the accept
  // chain only (one accept or wait outstanding at a time).
  std::optional<boost::asio::steady_timer> accept_timer;
  std::chrono::milliseconds accept_backoff{0};
  // A descriptor held in reserve (/dev/null): out of descriptors, it is closed to accept the
  // waiting connection, answer it 503 and close it, then taken again.
  http_internal::SpareDescriptor spare;
  std::string no_descriptor_answer;  // the 503's bytes, from options (plaintext ports; TLS ones just close)
  std::atomic<int64_t> descriptor_refusals{0};
  std::unique_ptr<boost::asio::ssl::context> tls;
  std::vector<std::thread> threads;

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

  void AnswerPosted() ABSL_LOCKS_EXCLUDED(mu) {
    MutexLock lock(&mu);
    ++answering;
  }
  void AnswerWritten() ABSL_LOCKS_EXCLUDED(mu) {
    MutexLock lock(&mu);
    --answering;
  }

  void Accept();
  void AcceptLater();
  void RefuseWithoutDescriptor();
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_HTTP_SERVER_IMPL_H_
