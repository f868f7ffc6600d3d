#include "covplan/server/session_relay.h"

#include <future>

#include "absl/strings/str_cat.h"
#include "covplan/server/relayed_session.h"
#include "spdlog/spdlog.h"

namespace covplan {

std::string FramesChannel(const std::string& key) { return "covplan:frames:" + key; }
std::string ControlChannel(const std::string& key) { return "covplan:control:" + key; }

absl::Status StatusOf(const relay::Status& s) {
  return absl::Status(static_cast<absl::StatusCode>(s.code()), s.message());
}
void SetStatus(const absl::Status& from, relay::Status* to) {
  to->set_code(static_cast<int>(from.code()));
  to->set_message(std::string(from.message()));
}

namespace {

// Publishes a session's frames for the replicas that relay them. A stop with OK (a deletion)
// ends their streams; a drain or a lost lease does not: another replica goes on with the session
// and its frames on the same channel.
class FramePublisher final : public FrameSink {
 public:
  FramePublisher(RedisBus& bus, const std::string& key, std::string owner)
      : bus_(bus), channel_(FramesChannel(key)), owner_(std::move(owner)) {}
  void Offer(std::shared_ptr<const v1::Frame> frame) override {
    relay::FrameEvent event;
    event.set_publisher(owner_);
    *event.mutable_frame() = *frame;
    bus_.Publish(channel_, event.SerializeAsString(), /*latest_only=*/true);
  }
  void Close(const absl::Status& status) override {
    if (!status.ok()) return;
    relay::FrameEvent event;
    event.set_publisher(owner_);
    SetStatus(status, event.mutable_ended());
    bus_.Publish(channel_, event.SerializeAsString());
  }

 private:
  RedisBus& bus_;
  const std::string channel_, owner_;
};

// A Drive stream on another replica, as the owner's session knows it: it receives no frames
// here (they go out on the channel), and when a newer stream takes the session over, the
// replica that holds it hears so.
class RemoteDriver final : public FrameSink {
 public:
  RemoteDriver(RedisBus& bus, std::string reply_to, std::string token)
      : bus_(bus), reply_to_(std::move(reply_to)), token_(std::move(token)) {}
  void Offer(std::shared_ptr<const v1::Frame>) override {}
  void Close(const absl::Status& status) override {
    if (released_.exchange(true)) return;
    relay::ControlReply reply;
    reply.set_driver_closed(token_);
    SetStatus(status, reply.mutable_status());
    bus_.Publish(reply_to_, reply.SerializeAsString());
  }
  void Release() { released_ = true; }

 private:
  RedisBus& bus_;
  const std::string reply_to_, token_;
  std::atomic<bool> released_{false};
};

}  // namespace

struct SessionRelay::Served {
  std::shared_ptr<Session> session;
  std::shared_ptr<FramePublisher> publisher;
  std::unique_ptr<RedisBus::Subscription> control;
  std::map<std::string, std::shared_ptr<RemoteDriver>> drivers;  // by token; the control thread's
};

SessionRelay::SessionRelay(RedisBus& bus, Store& store, Backend& backend, Metrics& metrics, std::string owner)
    : bus_(bus),
      store_(store),
      backend_(backend),
      metrics_(metrics),
      owner_(std::move(owner)),
      reply_channel_("covplan:reply:" + owner_) {
  replies_ = bus_.Subscribe(reply_channel_, [this](std::string_view payload) { OnReply(payload); });
  control_thread_ = std::thread([this] { ControlLoop(); });
  timer_thread_ = std::thread([this] { TimerLoop(); });
}

SessionRelay::~SessionRelay() {
  {
    MutexLock lock(&control_mu_);
    stopping_ = true;
  }
  control_thread_.join();
  timer_thread_.join();
  replies_.reset();
  std::map<std::string, std::shared_ptr<Served>> served;
  std::map<uint64_t, Pending> pending;
  {
    MutexLock lock(&mu_);
    served.swap(served_);
    pending.swap(pending_);
  }
  for (auto& [key, s] : served) s->session->Unsubscribe(s->publisher.get());
  served.clear();  // their control subscriptions end here, outside the lock
  for (auto& [call, p] : pending) p.done(absl::UnavailableError("server is shutting down"));
}

void SessionRelay::Serve(const std::string& key, const std::shared_ptr<Session>& session) {
  auto served = std::make_shared<Served>();
  served->session = session;
  served->publisher = std::make_shared<FramePublisher>(bus_, key, owner_);
  served->control = bus_.Subscribe(ControlChannel(key), [this, key](std::string_view p) { OnControl(key, p); });
  std::shared_ptr<Served> before;
  {
    MutexLock lock(&mu_);
    before = std::exchange(served_[key], served);
  }
  if (before) before->session->Unsubscribe(before->publisher.get());
  session->Subscribe(served->publisher);
}

void SessionRelay::Unserve(const std::string& key) {
  std::shared_ptr<Served> served;
  {
    MutexLock lock(&mu_);
    auto it = served_.find(key);
    if (it == served_.end()) return;
    served = std::move(it->second);
    served_.erase(it);
  }
  served->session->Unsubscribe(served->publisher.get());
}

void SessionRelay::StopAnswering(const std::string& key) {
  std::unique_ptr<RedisBus::Subscription> control;
  {
    MutexLock lock(&mu_);
    auto it = served_.find(key);
    if (it == served_.end()) return;
    control = std::move(it->second->control);  // (only this and Unserve touch it, under the lock)
  }
  control.reset();  // outside the lock: its handler may be running
}

void SessionRelay::PublishEnded(const std::string& key, const absl::Status& status) {
  relay::FrameEvent event;
  event.set_publisher(owner_);
  SetStatus(status, event.mutable_ended());
  bus_.Publish(FramesChannel(key), event.SerializeAsString());
}

std::shared_ptr<LiveSession> SessionRelay::Relayed(const RequestContext& ctx, const std::string& key,
                                                   const std::string& id) {
  std::shared_ptr<RelayedSession> s;
  std::optional<absl::Status> closed;
  {
    MutexLock lock(&mu_);
    std::weak_ptr<RelayedSession>& slot = relayed_[key];
    s = slot.lock();
    if (!s) {
      s = std::make_shared<RelayedSession>(*this, ctx, key, id);
      slot = s;
    }
    closed = closed_;
  }
  if (closed) s->CloseAll(*closed);
  return s;
}

void SessionRelay::CloseRelayed(const absl::Status& reason) {
  std::vector<std::shared_ptr<RelayedSession>> open;
  {
    MutexLock lock(&mu_);
    closed_ = reason;
    for (const auto& [key, weak] : relayed_) {
      if (std::shared_ptr<RelayedSession> s = weak.lock()) open.push_back(std::move(s));
    }
  }
  for (const auto& s : open) s->CloseAll(reason);
}

std::string SessionRelay::NewToken() {
  MutexLock lock(&mu_);
  return absl::StrCat(owner_, "#", next_token_++);
}

void SessionRelay::Call(const std::string& key, relay::ControlRequest request, Done done) {
  uint64_t call;
  {
    MutexLock lock(&mu_);
    call = next_call_++;
    pending_[call] = {std::move(done), Clock::now() + kCallTimeout};
  }
  request.set_reply_to(reply_channel_);
  request.set_call(call);
  bus_.Publish(
      ControlChannel(key), request.SerializeAsString(), false, [this, call, key](absl::StatusOr<int64_t> receivers) {
        if (!receivers.ok()) return Fail(call, receivers.status());
        if (*receivers == 0) {
          Fail(call, absl::UnavailableError(absl::StrCat("no server runs session ", key.substr(key.rfind(':') + 1),
                                                         " right now (it is moving to another one); retry")));
        }
      });
}

absl::StatusOr<relay::ControlReply> SessionRelay::CallAndWait(const std::string& key, relay::ControlRequest request) {
  auto answer = std::make_shared<std::promise<absl::StatusOr<relay::ControlReply>>>();
  std::future<absl::StatusOr<relay::ControlReply>> result = answer->get_future();
  Call(key, std::move(request), [answer](absl::StatusOr<relay::ControlReply> r) { answer->set_value(std::move(r)); });
  return result.get();  // the timer answers every call by its deadline
}

void SessionRelay::Tell(const std::string& key, relay::ControlRequest request) {
  request.set_reply_to(reply_channel_);
  request.set_call(0);
  bus_.Publish(ControlChannel(key), request.SerializeAsString());
}

void SessionRelay::WatchDriver(const std::string& token, std::function<void(const absl::Status&)> closed) {
  MutexLock lock(&mu_);
  drivers_[token] = std::move(closed);
}

void SessionRelay::ForgetDriver(const std::string& token) {
  MutexLock lock(&mu_);
  drivers_.erase(token);
}

void SessionRelay::Fail(uint64_t call, const absl::Status& status) {
  Done done;
  {
    MutexLock lock(&mu_);
    auto it = pending_.find(call);
    if (it == pending_.end()) return;
    done = std::move(it->second.done);
    pending_.erase(it);
  }
  ++metrics_.relay_calls_failed;
  done(status);
}

void SessionRelay::OnReply(std::string_view payload) {
  relay::ControlReply reply;
  if (!reply.ParseFromArray(payload.data(), static_cast<int>(payload.size()))) {
    spdlog::warn("relay: a reply that does not parse ({} bytes) ignored", payload.size());
    return;
  }
  if (reply.has_driver_closed()) {
    std::function<void(const absl::Status&)> closed;
    {
      MutexLock lock(&mu_);
      auto it = drivers_.find(reply.driver_closed());
      if (it == drivers_.end()) return;
      closed = std::move(it->second);
      drivers_.erase(it);
    }
    closed(StatusOf(reply.status()));
    return;
  }
  Done done;
  {
    MutexLock lock(&mu_);
    auto it = pending_.find(reply.call());
    if (it == pending_.end()) return;  // answered after its deadline
    done = std::move(it->second.done);
    pending_.erase(it);
  }
  done(std::move(reply));
}

void SessionRelay::OnControl(const std::string& key, std::string_view payload) {
  relay::ControlRequest request;
  if (!request.ParseFromArray(payload.data(), static_cast<int>(payload.size()))) {
    spdlog::warn("relay: a call for {} that does not parse ({} bytes) ignored", key, payload.size());
    return;
  }
  MutexLock lock(&control_mu_);
  control_.emplace_back(key, std::move(request));
}

void SessionRelay::ControlLoop() {
  for (;;) {
    std::pair<std::string, relay::ControlRequest> next;
    {
      MutexLock lock(&control_mu_);
      control_mu_.Await([this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(control_mu_) { return stopping_ || !control_.empty(); });
      if (control_.empty()) return;
      next = std::move(control_.front());
      control_.pop_front();
    }
    try {
      Answer(next.first, next.second);
    } catch (const std::exception& e) {
      spdlog::error("relay: a call for {} failed: {}", next.first, e.what());
    }
  }
}

void SessionRelay::Answer(const std::string& key, const relay::ControlRequest& request) {
  std::shared_ptr<Served> served;
  {
    MutexLock lock(&mu_);
    auto it = served_.find(key);
    if (it != served_.end()) served = it->second;
  }
  relay::ControlReply reply;
  reply.set_call(request.call());
  absl::Status status;
  if (!served) {
    // Stopped here since it was asked (taken over, drained): the asker retries.
    status = absl::UnavailableError("the session moved to another server; retry");
  } else {
    Session& session = *served->session;
    switch (request.request_case()) {
      case relay::ControlRequest::kReport: {
        absl::StatusOr<v1::ReportResponse> r = session.ReportOnce(request.report());
        if (r.ok()) *reply.mutable_results() = std::move(*r);
        status = r.status();
        break;
      }
      case relay::ControlRequest::kDrive: {
        const relay::DriveMessage& m = request.drive();
        auto it = served->drivers.find(m.stream());
        std::shared_ptr<RemoteDriver> driver = it == served->drivers.end() ? nullptr : it->second;
        if (!driver && session.Drives(nullptr)) {
          // Claimed on the session's previous owner, which is gone: nobody drives here, so the
          // stream drives again.
          driver = std::make_shared<RemoteDriver>(bus_, request.reply_to(), m.stream());
          served->drivers[m.stream()] = driver;
          session.TakeDriving(driver);
        }
        if (driver && session.Drives(driver.get())) {
          for (v1::ReportResult& r : session.Report(m.request(), m.message()))
            *reply.mutable_results()->add_results() = std::move(r);
        } else {
          status = absl::AbortedError(absl::StrCat("drive: a newer Drive stream took session ", session.id(),
                                                   " over (one drives a session at a time)"));
        }
        break;
      }
      case relay::ControlRequest::kUpdate: {
        absl::StatusOr<v1::Session> s = session.Update(request.update());
        if (s.ok()) *reply.mutable_session() = std::move(*s);
        status = s.status();
        break;
      }
      case relay::ControlRequest::kDescribe:
        *reply.mutable_session() = session.Describe();
        break;
      case relay::ControlRequest::kTakeDriving: {
        auto driver = std::make_shared<RemoteDriver>(bus_, request.reply_to(), request.take_driving());
        served->drivers[request.take_driving()] = driver;
        session.TakeDriving(driver);
        break;
      }
      case relay::ControlRequest::kReleaseDriving: {
        auto it = served->drivers.find(request.release_driving());
        if (it != served->drivers.end()) {
          it->second->Release();
          served->drivers.erase(it);
        }
        break;
      }
      default:
        status = absl::InvalidArgumentError("relay: a call of no known kind");
    }
    // Streams taken over (the session closed their RemoteDriver) are forgotten.
    for (auto it = served->drivers.begin(); it != served->drivers.end();) {
      it = session.Drives(it->second.get()) ? std::next(it) : served->drivers.erase(it);
    }
  }
  if (request.call() == 0) return;
  SetStatus(status, reply.mutable_status());
  bus_.Publish(request.reply_to(), reply.SerializeAsString());
}

void SessionRelay::TimerLoop() {
  for (;;) {
    {
      MutexLock lock(&control_mu_);
      if (control_mu_.AwaitFor([this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(control_mu_) { return stopping_; },
                               std::chrono::milliseconds(50))) {
        return;
      }
    }
    std::vector<uint64_t> late;
    std::vector<std::shared_ptr<RelayedSession>> relayed;
    {
      MutexLock lock(&mu_);
      const Clock::time_point now = Clock::now();
      for (const auto& [call, p] : pending_) {
        if (p.deadline <= now) late.push_back(call);
      }
      for (auto it = relayed_.begin(); it != relayed_.end();) {
        std::shared_ptr<RelayedSession> s = it->second.lock();
        if (s) relayed.push_back(std::move(s));
        it = it->second.expired() ? relayed_.erase(it) : std::next(it);
      }
    }
    for (uint64_t call : late) {
      Fail(call, absl::UnavailableError(absl::StrCat("the server running the session did not answer within ",
                                                     kCallTimeout.count() / 1000, " s; retry")));
    }
    for (const auto& s : relayed) {
      try {
        s->CheckQuiet();
      } catch (const std::exception& e) {
        spdlog::error("relay: checking a quiet session failed: {}", e.what());
      }
    }
    relayed.clear();  // (may destroy the last of one here, outside the lock)
  }
}

}  // namespace covplan
