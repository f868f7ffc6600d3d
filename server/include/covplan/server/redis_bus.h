// Publish/subscribe between the replicas of one store, over Redis (Debian's redis-server, spoken
// to with hiredis, which stays behind the .cc). Publishing never blocks the caller: messages wait
// in a queue that one thread writes, pipelined; a `latest_only` message (a frame) replaces one of
// its channel still waiting, so a slow Redis skips stale frames instead of queueing them. One
// more thread holds the subscriptions on a connection of its own and calls their handlers. Both
// connections come back by themselves after Redis restarts (the subscriptions with them); what
// was published meanwhile is lost, as Redis pub/sub itself promises nothing more.
//
//   absl::StatusOr<std::unique_ptr<RedisBus>> bus = RedisBus::Connect("127.0.0.1:6379");
//   auto sub = (*bus)->Subscribe("covplan:frames:k", [](std::string_view payload) { ... });
//   (*bus)->Publish("covplan:frames:k", bytes, /*latest_only=*/true);
#ifndef COVPLAN_SERVER_REDIS_BUS_H_
#define COVPLAN_SERVER_REDIS_BUS_H_

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "covplan/sync/mutex.h"

namespace covplan {

class RedisBus {
 public:
  // The number of subscribers Redis delivered the message to, or why it was not sent.
  using Sent = std::function<void(absl::StatusOr<int64_t> receivers)>;
  // Called on the subscriber thread for each message of the channel; must not block.
  using Handler = std::function<void(std::string_view payload)>;

  // address  "host:port" or "redis://host:port"; INVALID_ARGUMENT naming --redis when it does
  //          not parse, UNAVAILABLE when Redis does not answer a PING within 2 s.
  static absl::StatusOr<std::unique_ptr<RedisBus>> Connect(const std::string& address);
  ~RedisBus();
  RedisBus(const RedisBus&) = delete;
  RedisBus& operator=(const RedisBus&) = delete;

  // Queues `payload` for `channel`. `sent` (optional) is called on the publisher thread once
  // Redis answered, or with UNAVAILABLE when the connection failed or the queue is full.
  void Publish(std::string channel, std::string payload, bool latest_only = false, Sent sent = {});

  // Holds one handler's subscription; destroying it unsubscribes, and once the destructor
  // returns the handler is not running and will not be called again (unless it is the handler
  // itself that destroys it).
  class Subscription {
   public:
    ~Subscription();
    Subscription(const Subscription&) = delete;
    Subscription& operator=(const Subscription&) = delete;

   private:
    friend class RedisBus;
    Subscription(RedisBus* bus, std::string channel, uint64_t id) : bus_(bus), channel_(std::move(channel)), id_(id) {}
    RedisBus* const bus_;
    const std::string channel_;
    const uint64_t id_;
  };
  std::unique_ptr<Subscription> Subscribe(const std::string& channel, Handler handler);

  // Whether both connections are up (the last attempt of each succeeded).
  bool connected() const { return publisher_up_.load() && subscriber_up_.load(); }
  const std::string& address() const { return address_; }
  // Messages dropped: the queue was full, or the connection failed under them.
  int64_t dropped() const { return dropped_.load(); }
  // Messages waiting for the publisher thread (not yet written to Redis).
  size_t queued() const ABSL_LOCKS_EXCLUDED(out_mu_);
  static constexpr size_t kMaxQueued = 8192;

 private:
  struct Outgoing {
    std::string channel;
    std::string payload;
    bool latest_only = false;
    Sent sent;
  };
  struct Op {  // a change of subscriptions for the subscriber connection
    bool subscribe;
    std::string channel;
  };
  RedisBus(std::string address, std::string host, int port);
  void PublishLoop();
  void SubscribeLoop();
  void Unsubscribe(const std::string& channel, uint64_t id);
  void Wake();

  const std::string address_, host_;
  const int port_;
  std::atomic<bool> publisher_up_{false}, subscriber_up_{false};
  std::atomic<int64_t> dropped_{0};

  mutable Mutex out_mu_;
  std::deque<Outgoing> queue_ ABSL_GUARDED_BY(out_mu_);
  bool stopping_ ABSL_GUARDED_BY(out_mu_) = false;

  Mutex sub_mu_;
  struct Entry {
    Handler handler;
    std::atomic<bool> live{true};  // false once unsubscribed: a dispatch under way skips it
  };
  std::map<std::string, std::map<uint64_t, std::shared_ptr<Entry>>> handlers_ ABSL_GUARDED_BY(sub_mu_);
  std::vector<Op> ops_ ABSL_GUARDED_BY(sub_mu_);
  uint64_t next_id_ ABSL_GUARDED_BY(sub_mu_) = 1;
  // Held while handlers run, so an unsubscriber can wait for the one running.
  Mutex dispatch_mu_;
  std::atomic<bool> sub_stopping_{false};
  int wake_fd_ = -1;  // an eventfd: the subscriber thread waits on it beside its connection
  std::thread publisher_, subscriber_;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_REDIS_BUS_H_
