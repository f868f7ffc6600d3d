// RedisBus against a real redis-server: messages reach every subscriber of their channel and no
// other, in order; Redis says how many received one; an unsubscribed handler is not called; a
// frame waiting to be sent is replaced by a newer one; after Redis restarts, both connections
// and the subscriptions come back by themselves; a bad address or a Redis that is not there is
// a clear error.
#include "covplan/server/redis_bus.h"

#include <atomic>
#include <chrono>
#include <future>
#include <string>
#include <thread>
#include <vector>

#include <signal.h>

#include <gtest/gtest.h>

#include "covplan/sync/mutex.h"
#include "testing/child_process.h"
#include "testing/redis_server.h"

namespace covplan {
namespace {

using testing::SharedRedis;
using Clock = std::chrono::steady_clock;

// What one handler received, to wait on (AwaitSubscribed's probes left out).
class Inbox {
 public:
  RedisBus::Handler handler() {
    return [this](std::string_view payload) {
      if (payload == "probe") return;
      MutexLock lock(&mu_);
      got_.emplace_back(payload);
    };
  }
  // Waits up to 5 s for `n` messages; what arrived.
  std::vector<std::string> WaitFor(size_t n) {
    MutexLock lock(&mu_);
    mu_.AwaitFor([&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return got_.size() >= n; }, std::chrono::seconds(5));
    return got_;
  }

 private:
  Mutex mu_;
  std::vector<std::string> got_ ABSL_GUARDED_BY(mu_);
};

// Publishes and waits for Redis's answer: the number of receivers.
absl::StatusOr<int64_t> PublishAndWait(RedisBus& bus, const std::string& channel, const std::string& payload) {
  // A promise the callback owns a share of: the publisher thread may still be in it when this
  // returns (a Mutex on this stack would be destroyed under its Unlock).
  auto answer = std::make_shared<std::promise<absl::StatusOr<int64_t>>>();
  std::future<absl::StatusOr<int64_t>> got = answer->get_future();
  bus.Publish(channel, payload, false, [answer](absl::StatusOr<int64_t> r) { answer->set_value(std::move(r)); });
  if (got.wait_for(std::chrono::seconds(5)) != std::future_status::ready) {
    return absl::DeadlineExceededError("no answer in 5 s");
  }
  return got.get();
}

// Publishes on `channel` until a subscriber receives (a SUBSCRIBE is asynchronous).
void AwaitSubscribed(RedisBus& bus, const std::string& channel, int receivers = 1) {
  const auto deadline = Clock::now() + std::chrono::seconds(5);
  while (Clock::now() < deadline) {
    absl::StatusOr<int64_t> n = PublishAndWait(bus, channel, "probe");
    if (n.ok() && *n >= receivers) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  FAIL() << "nobody subscribed to " << channel << " within 5 s";
}

TEST(RedisBusTest, DeliversInOrderToEverySubscriberOfTheChannelOnly) {
  absl::StatusOr<std::unique_ptr<RedisBus>> bus = RedisBus::Connect(SharedRedis().address());
  ASSERT_TRUE(bus.ok()) << bus.status();
  Inbox a, b, other;
  auto sa = (*bus)->Subscribe("t1:chan", a.handler());
  auto sb = (*bus)->Subscribe("t1:chan", b.handler());
  auto so = (*bus)->Subscribe("t1:other", other.handler());
  AwaitSubscribed(**bus, "t1:chan");
  AwaitSubscribed(**bus, "t1:other");
  absl::StatusOr<int64_t> none = PublishAndWait(**bus, "t1:nobody", "x");
  ASSERT_TRUE(none.ok()) << none.status();
  EXPECT_EQ(*none, 0);  // what a call to a session nobody runs sees
  for (int i = 0; i < 200; ++i) (*bus)->Publish("t1:chan", "m" + std::to_string(i));
  std::string binary("\0\r\n\xff", 4);
  (*bus)->Publish("t1:chan", binary);
  const std::vector<std::string> got_a = a.WaitFor(201);
  const std::vector<std::string> got_b = b.WaitFor(201);
  ASSERT_EQ(got_a.size(), 201u);
  EXPECT_EQ(got_b, got_a);
  for (int i = 0; i < 200; ++i) EXPECT_EQ(got_a[i], "m" + std::to_string(i));
  EXPECT_EQ(got_a.back(), binary);
  EXPECT_TRUE(other.WaitFor(0).empty());

  // Unsubscribed: b hears nothing more, a still does.
  sb.reset();
  // One thread dispatches in order: once a has the message after "after", "after" was handed to
  // every subscriber it had.
  (*bus)->Publish("t1:chan", "after");
  (*bus)->Publish("t1:chan", "after, too");
  EXPECT_EQ(a.WaitFor(203).back(), "after, too");
  EXPECT_EQ(b.WaitFor(0).size(), 201u);
}

TEST(RedisBusTest, ANewerFrameReplacesOneWaitingToBeSent) {
  absl::StatusOr<std::unique_ptr<testing::RedisServer>> redis = testing::RedisServer::Start();
  ASSERT_TRUE(redis.ok()) << redis.status();
  absl::StatusOr<std::unique_ptr<RedisBus>> bus = RedisBus::Connect((*redis)->address());
  ASSERT_TRUE(bus.ok()) << bus.status();
  Inbox inbox;
  auto sub = (*bus)->Subscribe("t2:frames", inbox.handler());
  AwaitSubscribed(**bus, "t2:frames");
  // Redis paused (a slow Redis): the first frame is on the wire, waiting for its answer; the
  // next 999 wait in the queue, each replacing the one before, and one goes out once it answers.
  // Every wait is on the event itself: the publisher taking the first frame off the queue, and a
  // last message, never replaced, that arrives after whatever was sent before it.
  ASSERT_EQ(::kill((*redis)->pid(), SIGSTOP), 0);
  (*bus)->Publish("t2:frames", "f0", /*latest_only=*/true);
  const auto until = Clock::now() + std::chrono::seconds(10);
  while ((*bus)->queued() > 0 && Clock::now() < until) std::this_thread::yield();
  ASSERT_EQ((*bus)->queued(), 0u) << "the publisher never took the first frame";
  for (int i = 1; i < 1000; ++i) (*bus)->Publish("t2:frames", "f" + std::to_string(i), /*latest_only=*/true);
  (*bus)->Publish("t2:other", "not a frame");  // a message that is not latest_only is never replaced
  EXPECT_EQ((*bus)->queued(), 2u);             // f999 (having replaced f1 to f998) and the other message
  ASSERT_EQ(::kill((*redis)->pid(), SIGCONT), 0);
  (*bus)->Publish("t2:frames", "end");  // after everything above on the one connection
  const std::vector<std::string> all = inbox.WaitFor(3);
  EXPECT_EQ(all, (std::vector<std::string>{"f0", "f999", "end"}));
}

TEST(RedisBusTest, ComesBackWithItsSubscriptionsAfterRedisRestarts) {
  absl::StatusOr<std::unique_ptr<testing::RedisServer>> redis = testing::RedisServer::Start();
  ASSERT_TRUE(redis.ok()) << redis.status();
  absl::StatusOr<std::unique_ptr<RedisBus>> bus = RedisBus::Connect((*redis)->address());
  ASSERT_TRUE(bus.ok()) << bus.status();
  Inbox inbox;
  auto sub = (*bus)->Subscribe("t3:chan", inbox.handler());
  AwaitSubscribed(**bus, "t3:chan");
  EXPECT_TRUE((*bus)->connected());

  ASSERT_TRUE((*redis)->Stop().ok());
  absl::StatusOr<int64_t> lost = PublishAndWait(**bus, "t3:chan", "lost");
  EXPECT_EQ(lost.status().code(), absl::StatusCode::kUnavailable) << lost.status();
  const auto wait_down = Clock::now() + std::chrono::seconds(5);
  while ((*bus)->connected() && Clock::now() < wait_down) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_FALSE((*bus)->connected());

  ASSERT_TRUE((*redis)->Restart().ok());
  const Clock::time_point back = Clock::now();
  AwaitSubscribed(**bus, "t3:chan");  // the subscription is there again, on the new server
  std::printf("[ figures  ] redis restarted: subscribed again after %.2f s\n",
              std::chrono::duration<double>(Clock::now() - back).count());
  const size_t before = inbox.WaitFor(0).size();
  (*bus)->Publish("t3:chan", "again");
  EXPECT_EQ(inbox.WaitFor(before + 1).back(), "again");
  EXPECT_TRUE((*bus)->connected());
}

TEST(RedisBusTest, ABadAddressOrNoRedisIsAClearError) {
  for (const char* bad : {"", "redis://", "host:port", "127.0.0.1:0", "127.0.0.1:70000", "user@host:1"}) {
    absl::StatusOr<std::unique_ptr<RedisBus>> bus = RedisBus::Connect(bad);
    EXPECT_EQ(bus.status().code(), absl::StatusCode::kInvalidArgument) << bad << ": " << bus.status();
    EXPECT_NE(bus.status().message().find("--redis"), std::string::npos) << bus.status();
  }
  const int port = testing::FreeLoopbackPort();  // nobody listens there
  absl::StatusOr<std::unique_ptr<RedisBus>> absent = RedisBus::Connect("redis://127.0.0.1:" + std::to_string(port));
  EXPECT_EQ(absent.status().code(), absl::StatusCode::kUnavailable) << absent.status();
}

}  // namespace
}  // namespace covplan
