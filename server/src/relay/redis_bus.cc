#include "covplan/server/redis_bus.h"

#include <hiredis/hiredis.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <chrono>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "spdlog/spdlog.h"

namespace covplan {
namespace {

struct ContextDeleter {
  void operator()(redisContext* c) const { redisFree(c); }
};
using Context = std::unique_ptr<redisContext, ContextDeleter>;
struct ReplyDeleter {
  void operator()(void* r) const { freeReplyObject(r); }
};
using Reply = std::unique_ptr<redisReply, ReplyDeleter>;

constexpr auto kRetry = std::chrono::milliseconds(200);  // between attempts to reconnect

absl::StatusOr<Context> Open(const std::string& host, int port) {
  const timeval timeout{2, 0};
  Context c(redisConnectWithTimeout(host.c_str(), port, timeout));
  if (!c) return absl::UnavailableError(absl::StrCat("redis ", host, ":", port, ": out of memory"));
  if (c->err) return absl::UnavailableError(absl::StrCat("redis ", host, ":", port, ": ", c->errstr));
  redisEnableKeepAlive(c.get());
  // Replies within 2 s or the connection counts as broken (a Redis that hangs is a dead one).
  redisSetTimeout(c.get(), timeout);
  return c;
}

// Writes every command appended to `c`; false when the connection broke.
bool Flush(redisContext* c) {
  int done = 0;
  while (!done) {
    if (redisBufferWrite(c, &done) != REDIS_OK) return false;
  }
  return true;
}

void Append(redisContext* c, const std::vector<std::string_view>& args) {
  std::vector<const char*> argv;
  std::vector<size_t> lengths;
  for (std::string_view a : args) {
    argv.push_back(a.data());
    lengths.push_back(a.size());
  }
  redisAppendCommandArgv(c, static_cast<int>(argv.size()), argv.data(), lengths.data());
}

}  // namespace

absl::StatusOr<std::unique_ptr<RedisBus>> RedisBus::Connect(const std::string& address) {
  absl::string_view rest = address;
  absl::ConsumePrefix(&rest, "redis://");
  absl::ConsumeSuffix(&rest, "/");
  const size_t colon = rest.rfind(':');
  int port = 6379;
  std::string host(rest.substr(0, colon));
  if (colon != std::string_view::npos && !absl::SimpleAtoi(rest.substr(colon + 1), &port)) port = -1;
  if (host.empty() || port < 1 || port > 65535 || host.find_first_of("/@?") != std::string::npos) {
    return absl::InvalidArgumentError(absl::StrCat("--redis: '", address, "' is not host:port or redis://host:port"));
  }
  absl::StatusOr<Context> probe = Open(host, port);
  if (!probe.ok()) return probe.status();
  Reply pong(static_cast<redisReply*>(redisCommand(probe->get(), "PING")));
  if (!pong || pong->type == REDIS_REPLY_ERROR) {
    return absl::UnavailableError(
        absl::StrCat("redis ", address, ": no answer to PING", pong ? absl::StrCat(" (", pong->str, ")") : ""));
  }
  std::unique_ptr<RedisBus> bus(new RedisBus(address, host, port));
  return bus;
}

RedisBus::RedisBus(std::string address, std::string host, int port)
    : address_(std::move(address)), host_(std::move(host)), port_(port) {
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) throw std::runtime_error("eventfd failed");
  // spdlog's registry is made on first use: here, before both threads log (its lazy start is
  // in a library ThreadSanitizer does not see).
  (void)spdlog::default_logger_raw();
  publisher_ = std::thread([this] { PublishLoop(); });
  subscriber_ = std::thread([this] { SubscribeLoop(); });
}

RedisBus::~RedisBus() {
  {
    MutexLock lock(&out_mu_);
    stopping_ = true;
  }
  sub_stopping_ = true;
  Wake();
  publisher_.join();
  subscriber_.join();
  ::close(wake_fd_);
}

void RedisBus::Wake() {
  const uint64_t one = 1;
  [[maybe_unused]] ssize_t n = ::write(wake_fd_, &one, sizeof one);
}

void RedisBus::Publish(std::string channel, std::string payload, bool latest_only, Sent sent) {
  Sent refused;
  {
    MutexLock lock(&out_mu_);
    if (latest_only) {
      for (Outgoing& o : queue_) {
        if (o.latest_only && o.channel == channel) {  // a newer frame replaces the one waiting
          o.payload = std::move(payload);
          return;
        }
      }
    }
    if (queue_.size() >= kMaxQueued || stopping_) {
      ++dropped_;
      refused = std::move(sent);
    } else {
      queue_.push_back({std::move(channel), std::move(payload), latest_only, std::move(sent)});
      return;
    }
  }
  if (refused) refused(absl::UnavailableError("redis: the publish queue is full"));
}

size_t RedisBus::queued() const {
  MutexLock lock(&out_mu_);
  return queue_.size();
}

void RedisBus::PublishLoop() {
  Context c;
  for (;;) {
    std::deque<Outgoing> batch;
    {
      MutexLock lock(&out_mu_);
      out_mu_.Await([this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(out_mu_) { return stopping_ || !queue_.empty(); });
      if (stopping_ && queue_.empty()) return;
      batch.swap(queue_);
    }
    if (!c) {
      absl::StatusOr<Context> opened = Open(host_, port_);
      if (opened.ok()) {
        c = std::move(*opened);
        if (!publisher_up_.exchange(true)) spdlog::info("redis {}: publishing", address_);
      } else {
        if (publisher_up_.exchange(false))
          spdlog::warn("{}; publishing again once it is back", std::string(opened.status().message()));
      }
    }
    absl::Status failed;
    if (c) {
      // Pipelined: every command of the batch written, then every answer read.
      for (const Outgoing& o : batch) Append(c.get(), {"PUBLISH", o.channel, o.payload});
      if (!Flush(c.get())) failed = absl::UnavailableError(absl::StrCat("redis ", address_, ": ", c->errstr));
      size_t answered = 0;
      for (; failed.ok() && answered < batch.size(); ++answered) {
        void* raw = nullptr;
        if (redisGetReply(c.get(), &raw) != REDIS_OK) {
          failed = absl::UnavailableError(absl::StrCat("redis ", address_, ": ", c->errstr));
          break;
        }
        Reply reply(static_cast<redisReply*>(raw));
        Outgoing& o = batch[answered];
        if (!o.sent) continue;
        if (reply->type == REDIS_REPLY_INTEGER) {
          o.sent(static_cast<int64_t>(reply->integer));
        } else {
          o.sent(absl::UnavailableError(
              absl::StrCat("redis: PUBLISH answered ", reply->type == REDIS_REPLY_ERROR ? reply->str : "no number")));
        }
      }
      batch.erase(batch.begin(), batch.begin() + static_cast<std::ptrdiff_t>(answered));
      if (!failed.ok()) {
        publisher_up_ = false;
        spdlog::warn("{}; reconnecting", std::string(failed.message()));
        c.reset();
      }
    } else {
      failed = absl::UnavailableError(absl::StrCat("redis ", address_, ": not connected"));
    }
    if (!failed.ok()) {
      dropped_ += static_cast<int64_t>(batch.size());
      for (Outgoing& o : batch) {
        if (o.sent) o.sent(failed);
      }
      MutexLock lock(&out_mu_);
      out_mu_.AwaitFor([this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(out_mu_) { return stopping_; }, kRetry);
    }
  }
}

std::unique_ptr<RedisBus::Subscription> RedisBus::Subscribe(const std::string& channel, Handler handler) {
  uint64_t id;
  {
    MutexLock lock(&sub_mu_);
    id = next_id_++;
    auto& list = handlers_[channel];
    if (list.empty()) ops_.push_back({true, channel});
    auto entry = std::make_shared<Entry>();
    entry->handler = std::move(handler);
    list[id] = std::move(entry);
  }
  Wake();
  return std::unique_ptr<Subscription>(new Subscription(this, channel, id));
}

RedisBus::Subscription::~Subscription() { bus_->Unsubscribe(channel_, id_); }

void RedisBus::Unsubscribe(const std::string& channel, uint64_t id) {
  {
    MutexLock lock(&sub_mu_);
    auto it = handlers_.find(channel);
    if (it == handlers_.end()) return;
    auto entry = it->second.find(id);
    if (entry == it->second.end()) return;
    entry->second->live = false;
    it->second.erase(entry);
    if (it->second.empty()) {
      handlers_.erase(it);
      ops_.push_back({false, channel});
    }
  }
  Wake();
  // Waits out a handler running now, unless this is that handler.
  if (std::this_thread::get_id() != subscriber_.get_id()) MutexLock wait(&dispatch_mu_);
}

void RedisBus::SubscribeLoop() {
  Context c;
  while (!sub_stopping_.load()) {
    if (!c) {
      absl::StatusOr<Context> opened = Open(host_, port_);
      if (!opened.ok()) {
        if (subscriber_up_.exchange(false))
          spdlog::warn("{}; subscribing again once it is back", std::string(opened.status().message()));
        pollfd wake{wake_fd_, POLLIN, 0};
        ::poll(&wake, 1, static_cast<int>(kRetry.count()));
        uint64_t n;
        while (::read(wake_fd_, &n, sizeof n) > 0) {
        }
        continue;
      }
      c = std::move(*opened);
      // Every channel held now, afresh: the ops queued so far are part of it.
      std::vector<std::string> channels;
      {
        MutexLock lock(&sub_mu_);
        ops_.clear();
        for (const auto& [channel, list] : handlers_) channels.push_back(channel);
      }
      for (const std::string& ch : channels) Append(c.get(), {"SUBSCRIBE", ch});
      if (!Flush(c.get())) {
        c.reset();
        continue;
      }
      if (!subscriber_up_.exchange(true)) spdlog::info("redis {}: subscribed ({} channels)", address_, channels.size());
    }
    std::vector<Op> ops;
    {
      MutexLock lock(&sub_mu_);
      ops.swap(ops_);
    }
    for (const Op& op : ops) Append(c.get(), {op.subscribe ? "SUBSCRIBE" : "UNSUBSCRIBE", op.channel});
    if (!ops.empty() && !Flush(c.get())) {
      spdlog::warn("redis {}: {}; reconnecting", address_, c->errstr);
      subscriber_up_ = false;
      c.reset();
      continue;
    }
    pollfd fds[2] = {{c->fd, POLLIN, 0}, {wake_fd_, POLLIN, 0}};
    if (::poll(fds, 2, 1000) < 0) continue;
    if (fds[1].revents & POLLIN) {
      uint64_t n;
      while (::read(wake_fd_, &n, sizeof n) > 0) {
      }
    }
    if (!(fds[0].revents & (POLLIN | POLLHUP | POLLERR))) continue;
    bool broken = redisBufferRead(c.get()) != REDIS_OK;
    for (;;) {
      void* raw = nullptr;
      if (broken || redisGetReplyFromReader(c.get(), &raw) != REDIS_OK) {
        broken = true;
        break;
      }
      if (!raw) break;
      Reply reply(static_cast<redisReply*>(raw));
      if (reply->type != REDIS_REPLY_ARRAY || reply->elements != 3 || reply->element[0]->type != REDIS_REPLY_STRING ||
          std::string_view(reply->element[0]->str) != "message") {
        continue;  // (un)subscribe confirmations
      }
      const std::string channel(reply->element[1]->str, reply->element[1]->len);
      const std::string_view payload(reply->element[2]->str, reply->element[2]->len);
      std::vector<std::shared_ptr<Entry>> handlers;
      MutexLock dispatching(&dispatch_mu_);
      {
        MutexLock lock(&sub_mu_);
        auto it = handlers_.find(channel);
        if (it == handlers_.end()) continue;
        for (const auto& [id, h] : it->second) handlers.push_back(h);
      }
      for (const auto& h : handlers) {
        if (!h->live.load()) continue;  // unsubscribed by a handler before it
        try {
          h->handler(payload);
        } catch (const std::exception& e) {
          spdlog::error("redis channel {}: a handler failed: {}", channel, e.what());
        }
      }
    }
    if (broken) {
      spdlog::warn("redis {}: {}; reconnecting", address_, c->errstr[0] ? c->errstr : "connection closed");
      subscriber_up_ = false;
      c.reset();
    }
  }
}

}  // namespace covplan
