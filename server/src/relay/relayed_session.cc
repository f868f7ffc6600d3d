#include "covplan/server/relayed_session.h"

#include <google/protobuf/util/json_util.h>

#include "absl/strings/str_cat.h"
#include "covplan/server/report_inbox.h"
#include "spdlog/spdlog.h"

namespace covplan {
namespace {

// The reply's own status, or the call's failure.
absl::Status Outcome(const absl::StatusOr<relay::ControlReply>& reply) {
  return reply.ok() ? StatusOf(reply->status()) : reply.status();
}

// The tenant of the request that first asked for the session, and nothing else of it: the
// session outlives that request, its deadline and its way of asking whether its caller went.
RequestContext TenantOf(const RequestContext& ctx) {
  RequestContext tenant(ctx.request_id);
  tenant.tenant = ctx.tenant;
  tenant.key_id = ctx.key_id;
  return tenant;
}

}  // namespace

RelayedSession::RelayedSession(SessionRelay& relay, const RequestContext& ctx, std::string key, std::string id)
    : relay_(relay), ctx_(TenantOf(ctx)), key_(std::move(key)), id_(std::move(id)) {}

RelayedSession::~RelayedSession() {
  std::unique_ptr<RedisBus::Subscription> frames;
  std::string token;
  {
    MutexLock lock(&mu_);
    frames = std::move(frames_);
    token = std::move(driver_token_);
  }
  frames.reset();  // outside the lock: its handler takes it
  if (!token.empty()) relay_.ForgetDriver(token);
}

std::shared_ptr<const SiteFrame> RelayedSession::site_frame() const {
  std::call_once(site_frame_once_, [this] {
    absl::StatusOr<StoredRecord> record = relay_.store().Get(RecordKind::kSession, key_);
    v1::Session stored;
    if (record.ok() && google::protobuf::util::JsonStringToMessage(record->body, &stored).ok()) {
      absl::StatusOr<std::shared_ptr<const SiteFrame>> frame =
          relay_.backend().RegionFrame(ctx_, stored.spec().region_id());
      if (frame.ok()) {
        site_frame_ = std::move(*frame);
        return;
      }
      spdlog::warn("session {}: no input frame for its relayed streams: {}", id_,
                   std::string(frame.status().message()));
    }
  });
  return site_frame_;
}

void RelayedSession::Subscribe(std::shared_ptr<FrameSink> sink) {
  std::shared_ptr<const v1::Frame> first;
  absl::Status ended;
  {
    MutexLock lock(&mu_);
    if (ended_) {
      ended = ended_with_.ok() ? absl::NotFoundError(absl::StrCat("session ", id_, " stopped")) : ended_with_;
    } else {
      if (!frames_) {
        // The handler holds a weak reference: the subscription ends with this object.
        std::weak_ptr<RelayedSession> self = weak_from_this();
        frames_ = relay_.bus().Subscribe(FramesChannel(key_), [self](std::string_view payload) {
          if (std::shared_ptr<RelayedSession> s = self.lock()) s->OnFrameEvent(payload);
        });
        last_frame_ = last_check_ = SessionRelay::Clock::now();
      }
      sinks_.push_back(sink);
      first = latest_;
    }
  }
  if (!ended.ok()) return sink->Close(ended);
  if (first) sink->Offer(first);
}

void RelayedSession::Unsubscribe(const FrameSink* sink) {
  std::string token;
  {
    MutexLock lock(&mu_);
    sinks_.erase(std::remove_if(sinks_.begin(), sinks_.end(), [&](const auto& s) { return s.get() == sink; }),
                 sinks_.end());
    if (driver_.lock().get() == sink || (driver_.expired() && !driver_token_.empty())) {
      token = std::move(driver_token_);
      driver_token_.clear();
      driver_.reset();
    }
  }
  if (token.empty()) return;
  relay_.ForgetDriver(token);
  relay::ControlRequest release;
  release.set_release_driving(token);
  relay_.Tell(key_, std::move(release));
}

void RelayedSession::TakeDriving(const std::shared_ptr<FrameSink>& sink) {
  const std::string token = relay_.NewToken();
  std::shared_ptr<FrameSink> previous;
  std::string previous_token;
  {
    MutexLock lock(&mu_);
    previous = driver_.lock();
    previous_token = std::exchange(driver_token_, token);
    driver_ = sink;
  }
  if (!previous_token.empty()) relay_.ForgetDriver(previous_token);
  if (previous && previous != sink) {
    previous->Close(absl::AbortedError(
        absl::StrCat("drive: a newer Drive stream took session ", id_, " over (one drives a session at a time)")));
  }
  std::weak_ptr<RelayedSession> self = weak_from_this();
  std::weak_ptr<FrameSink> stream = sink;
  relay_.WatchDriver(token, [self, stream, token](const absl::Status& why) {
    std::shared_ptr<FrameSink> s = stream.lock();
    if (std::shared_ptr<RelayedSession> session = self.lock()) {
      MutexLock lock(&session->mu_);
      if (session->driver_token_ == token) {
        session->driver_token_.clear();
        session->driver_.reset();
      }
    }
    if (s) s->Close(why);
  });
  relay::ControlRequest claim;
  claim.set_take_driving(token);
  relay_.Tell(key_, std::move(claim));
}

bool RelayedSession::Drives(const FrameSink* sink) const {
  MutexLock lock(&mu_);
  return driver_.lock().get() == sink;
}

void RelayedSession::Report(const v1::DriveRequest& request, int64_t message, ReportDone done) {
  // A message past any session's limit is not relayed (the owner checks its own).
  if (absl::Status count = CheckReportCount(request.reports_size(), -1); !count.ok()) {
    return done(RejectMessage(message, count));
  }
  std::string token;
  {
    MutexLock lock(&mu_);
    token = driver_token_;
  }
  relay::ControlRequest call;
  call.mutable_drive()->set_stream(token);
  call.mutable_drive()->set_message(message);
  *call.mutable_drive()->mutable_request() = request;
  auto copy = std::make_shared<v1::DriveRequest>(request);
  relay_.Call(key_, std::move(call), [copy, message, done = std::move(done)](absl::StatusOr<relay::ControlReply> r) {
    const absl::Status s = Outcome(r);
    if (!s.ok()) return done(RejectAll(*copy, message, std::string(s.message())));
    std::vector<v1::ReportResult> results(r->results().results().begin(), r->results().results().end());
    done(std::move(results));
  });
}

absl::StatusOr<v1::ReportResponse> RelayedSession::ReportOnce(v1::DriveRequest request) {
  if (absl::Status count = CheckReportCount(request.reports_size(), -1); !count.ok()) return count;
  relay::ControlRequest call;
  *call.mutable_report() = std::move(request);
  absl::StatusOr<relay::ControlReply> r = relay_.CallAndWait(key_, std::move(call));
  if (absl::Status s = Outcome(r); !s.ok()) return s;
  return std::move(*r->mutable_results());
}

absl::StatusOr<v1::Session> RelayedSession::Update(const v1::UpdateSessionRequest& request) {
  relay::ControlRequest call;
  *call.mutable_update() = request;
  absl::StatusOr<relay::ControlReply> r = relay_.CallAndWait(key_, std::move(call));
  if (absl::Status s = Outcome(r); !s.ok()) return s;
  return std::move(*r->mutable_session());
}

absl::StatusOr<v1::Session> RelayedSession::Get() const {
  relay::ControlRequest call;
  call.set_describe(true);
  absl::StatusOr<relay::ControlReply> r = relay_.CallAndWait(key_, std::move(call));
  if (absl::Status s = Outcome(r); !s.ok()) return s;
  return std::move(*r->mutable_session());
}

void RelayedSession::OnFrameEvent(std::string_view payload) {
  relay::FrameEvent event;
  if (!event.ParseFromArray(payload.data(), static_cast<int>(payload.size()))) {
    spdlog::warn("session {}: a relayed frame that does not parse ({} bytes) ignored", id_, payload.size());
    return;
  }
  if (event.has_ended()) return CloseAll(StatusOf(event.ended()));
  if (!event.has_frame()) return;
  auto frame = std::make_shared<v1::Frame>(std::move(*event.mutable_frame()));
  std::vector<std::shared_ptr<FrameSink>> sinks;
  {
    MutexLock lock(&mu_);
    if (ended_) return;
    last_frame_ = SessionRelay::Clock::now();
    if (latest_ && frame->tick() <= latest_->tick() && latest_->tick() - frame->tick() < kRestartTicks) {
      // A tick shown already: the new owner plans again from its last save.
      ++relay_.metrics().relay_frames_repeated;
      return;
    }
    ++relay_.metrics().relay_frames_in;
    latest_ = frame;
    sinks = sinks_;
  }
  for (const auto& s : sinks) s->Offer(frame);
}

void RelayedSession::CloseAll(const absl::Status& status) {
  std::vector<std::shared_ptr<FrameSink>> sinks;
  {
    MutexLock lock(&mu_);
    if (ended_) return;
    ended_ = true;
    ended_with_ = status;
    sinks.swap(sinks_);
  }
  for (const auto& s : sinks) s->Close(status);
}

void RelayedSession::CheckQuiet() {
  {
    MutexLock lock(&mu_);
    const SessionRelay::Clock::time_point now = SessionRelay::Clock::now();
    if (ended_ || sinks_.empty() || now - last_frame_ < SessionRelay::kQuietCheck ||
        now - last_check_ < SessionRelay::kQuietCheck) {
      return;
    }
    last_check_ = now;
  }
  absl::StatusOr<StoredRecord> record = relay_.store().Get(RecordKind::kSession, key_);
  if (absl::IsNotFound(record.status())) CloseAll(absl::NotFoundError(absl::StrCat("session ", id_, " was deleted")));
}

}  // namespace covplan
