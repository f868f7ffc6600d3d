#include "covplan/server/grpc_services.h"
#include "covplan/server/report_inbox.h"

#include <atomic>
#include <chrono>
#include <optional>
#include <utility>

#include <google/protobuf/empty.pb.h>

#include "absl/strings/str_cat.h"
#include "covplan/api/convert.h"
#include "covplan/api/input_coordinates.h"
#include "covplan/server/errors.h"
#include "covplan/server/grpc_status.h"
#include "covplan/server/guarded_call.h"
#include "covplan/server/latest_value_mailbox.h"
#include "covplan/server/untrusted_text.h"
#include "covplan/sync/happens_before.h"
#include "covplan/v1/covplan.grpc.pb.h"
#include "grpcpp/support/proto_buffer_reader.h"
#include "grpcpp/support/proto_buffer_writer.h"
#include "grpcpp/support/server_interceptor.h"
#include "spdlog/spdlog.h"

namespace covplan {

struct GrpcServices::Env {
  Backend& backend;
  SessionManager& sessions;
  ThreadPool& pool;
  Metrics& metrics;
  ApiKeys* keys;  // null: no keys, every caller is the default tenant's
};

namespace {

using Env = GrpcServices::Env;
using SteadyClock = std::chrono::steady_clock;

// The call's context: its request id, deadline, cancellation, and its caller (*auth is not OK
// when the caller may not call `method`; the call must then finish with it).
RequestContext ContextOf(Env& env, grpc::CallbackServerContext* ctx, const char* method, absl::Status* auth) {
  RequestContext rc;
  const auto& metadata = ctx->client_metadata();
  auto it = metadata.find("x-request-id");
  const std::string client_id = it == metadata.end() ? "" : std::string(it->second.data(), it->second.size());
  rc.client_request_id = IsValidRequestId(client_id);
  rc.request_id = rc.client_request_id ? client_id : NewRequestId();
  rc.deadline = ctx->deadline();
  rc.cancelled = [ctx] { return ctx->IsCancelled(); };
  ctx->AddInitialMetadata("x-request-id", rc.request_id);
  auto auth_it = metadata.find("authorization");
  const std::string authorization =
      auth_it == metadata.end() ? "" : std::string(auth_it->second.data(), auth_it->second.size());
  *auth = AuthorizeRequest(env.keys, authorization, method, &rc);
  if (!auth->ok()) {
    ++env.metrics.rejected;
    spdlog::info("[{}] grpc {} {}: {}", rc.request_id, method, StatusCodeName(auth->code()),
                 LogSafe(std::string(auth->message())));
  }
  return rc;
}

void Log(const RequestContext& rc, const char* method, const absl::Status& status, SteadyClock::time_point start) {
  const double ms = std::chrono::duration<double, std::milli>(SteadyClock::now() - start).count();
  if (status.ok()) {
    spdlog::debug("[{}] grpc {} OK {:.2f} ms", rc.request_id, method, ms);
  } else {
    spdlog::info("[{}] grpc {} {} {:.2f} ms: {}", rc.request_id, method, StatusCodeName(status.code()), ms,
                 LogSafe(std::string(status.message())));
  }
}

// Runs `work` (returning StatusOr<Response> or Status) on the pool and finishes the call.
template <typename Response, typename Work>
grpc::ServerUnaryReactor* Offload(Env& env, grpc::CallbackServerContext* ctx, const char* method, Response* response,
                                  Work work) {
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  absl::Status auth;
  RequestContext rc = ContextOf(env, ctx, method, &auth);
  const auto start = SteadyClock::now();
  auto finish = [&env, reactor, method, start](const RequestContext& rc, absl::Status status) {
    // Work that stopped because the deadline passed (a map build lock's wait, a plan) reports
    // CANCELLED; the true code is DEADLINE_EXCEEDED, whichever side's timer fired first.
    if (absl::IsCancelled(status) && rc.Expired()) {
      status = absl::DeadlineExceededError(absl::StrCat("the deadline passed: ", status.message()));
    }
    env.metrics.ObserveRequest("grpc", method, StatusCodeName(status.code()),
                               std::chrono::duration<double>(SteadyClock::now() - start).count());
    Log(rc, method, status, start);
    reactor->Finish(ToGrpcStatus(status));
  };
  if (!auth.ok()) {
    finish(rc, auth);
    return reactor;
  }
  const bool queued = env.pool.TrySubmit([rc, method, response, work = std::move(work), finish]() mutable {
    if (rc.Expired()) return finish(rc, absl::DeadlineExceededError("the deadline passed while the call was queued"));
    auto result = GuardedCall(rc, method, [&] { return work(rc); });
    if constexpr (std::is_same_v<decltype(result), absl::Status>) {
      (void)response;  // an Empty reply
      finish(rc, result);
    } else {
      if (result.ok()) *response = std::move(*result);
      finish(rc, result.status());
    }
  });
  if (!queued) {
    ++env.metrics.rejected;
    finish(rc, absl::ResourceExhaustedError("server busy: too many requests in flight; retry with backoff"));
  }
  return reactor;
}

// Wire forms of messages for the methods served raw (Drive, the uploads): covplan parses what
// arrives itself, so an undecodable message is INVALID_ARGUMENT naming it rather than a read
// that looks like the end of the stream.
template <typename Message>
bool ParseWire(grpc::ByteBuffer* wire, Message* message) {
  return grpc::SerializationTraits<Message>::Deserialize(wire, message).ok();
}
template <typename Message>
void ToWire(const Message& message, grpc::ByteBuffer* wire) {
  wire->Clear();  // the serialiser writes into an empty buffer only
  bool own = false;
  const grpc::Status s = grpc::SerializationTraits<Message>::Serialize(message, wire, &own);
  if (!s.ok()) throw std::runtime_error("a message did not serialise: " + s.error_message());
}

// One stream of frames: the session's loop offers frames to a latest-value mailbox and the
// reactor writes one at a time (a frame offered during a write waits; a newer one replaces it
// and counts as skipped), then finishes once after the last write. `Wire` is the stream's write
// type: v1::Frame, or grpc::ByteBuffer for a raw method.
template <typename Reactor, typename Wire>
class StreamSink final : public FrameSink {
 public:
  StreamSink(Reactor* reactor, Metrics& metrics) : reactor_(reactor), metrics_(metrics) {}

  void Offer(std::shared_ptr<const v1::Frame> frame) override {
    if (box_.Put(std::move(frame))) ++metrics_.frames_skipped;
    Start(box_.Claim());
  }
  void Close(const absl::Status& status) override {
    box_.Close(status);
    Start(box_.Claim());
  }
  void OnWriteDone(bool ok) {
    if (ok) {
      ++metrics_.frames_sent;
      Start(box_.Release());
      return;
    }
    // The stream broke under the write: the call is cancelled; finish it (the mailbox takes no
    // more, so this is the only finish).
    box_.Cancel();
    HappensBefore(reactor_);
    reactor_->Finish(ToGrpcStatus(absl::CancelledError("stream broken")));
  }

  // The call is done (OnDone): frames offered from now on are dropped. Taking the mailbox's lock
  // here also orders every earlier reaction's use of it (OnCancel's Close, say, on another of
  // gRPC's threads) before the sink's destruction, on whichever thread lets it go last.
  void Detach() { box_.Cancel(); }
  // Runs `f` (a StartRead) unless the stream is ending, before any Finish this sink makes: a
  // read started after the finish could outlive gRPC's call.
  template <typename F>
  bool WhileOpen(F&& f) {
    return box_.RunWhileOpen(std::forward<F>(f));
  }

  // Frames in the region's input CRS from now on (input_coordinates).
  void SetInputFrame(std::shared_ptr<const SiteFrame> frame) ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    input_frame_ = std::move(frame);
  }
  // Drive streams: report results that go out with this stream's next frame.
  void AddResults(std::vector<v1::ReportResult> results) ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    for (v1::ReportResult& r : results) results_.push_back(std::move(r));
  }

 private:
  using Taken = LatestValueMailbox<std::shared_ptr<const v1::Frame>>::Taken;
  // Starts the write or the finish the mailbox handed out. The reactor outlives both: gRPC
  // calls OnDone only after Finish, and Finish is called once, after the last write.
  // The write's OnWriteDone and the finish's OnDone run on gRPC's threads after all this did
  // (HappensBefore just before each call).
  void Start(Taken taken) {
    if (taken.value) {
      Prepare(**taken.value);
      if constexpr (std::is_same_v<Wire, grpc::ByteBuffer>) {
        ToWire(frame_, &wire_);
        HappensBefore(reactor_);
        reactor_->StartWrite(&wire_);
      } else {
        HappensBefore(reactor_);
        reactor_->StartWrite(&frame_);
      }
    } else if (taken.end) {
      grpc::Status status = ToGrpcStatus(*taken.end);
      HappensBefore(reactor_);
      reactor_->Finish(std::move(status));
    }
  }
  // Only the one write in flight touches frame_, wire_ and seq_.
  void Prepare(const v1::Frame& frame) ABSL_LOCKS_EXCLUDED(mu_) {
    frame_.CopyFrom(frame);
    frame_.set_seq(++seq_);
    std::shared_ptr<const SiteFrame> input;
    {
      MutexLock lock(&mu_);
      for (v1::ReportResult& r : results_) *frame_.add_report_results() = std::move(r);
      results_.clear();
      input = input_frame_;
    }
    if (input) {
      if (absl::Status s = FrameToInput(*input, &frame_); !s.ok()) {
        spdlog::warn("frame {} not converted to input coordinates: {}", frame_.tick(), std::string(s.message()));
      }
    }
  }
  Reactor* const reactor_;
  Metrics& metrics_;
  LatestValueMailbox<std::shared_ptr<const v1::Frame>> box_;
  Mutex mu_;
  std::vector<v1::ReportResult> results_ ABSL_GUARDED_BY(mu_);
  std::shared_ptr<const SiteFrame> input_frame_ ABSL_GUARDED_BY(mu_);
  v1::Frame frame_;
  Wire wire_;
  int64_t seq_ = 0;
};

// A stream's hold on its live session, taken on the pool (finding a session another replica runs
// reads the store) while gRPC may end the call on its own thread: the stream is subscribed only
// while the call lasts. It also answers the stream's RequestContext::cancelled, which must not
// touch the call's context once the call is done.
class SessionStreamHold {
 public:
  // Subscribes `sink` to `session` (`take_driving`: first takes the driving over), unless the call
  // is done already; one done while this runs is unsubscribed again here.
  void Attach(std::shared_ptr<LiveSession> session, const std::shared_ptr<FrameSink>& sink, bool take_driving)
      ABSL_LOCKS_EXCLUDED(mu_) {
    {
      MutexLock lock(&mu_);
      if (done_) return;
      session_ = session;
    }
    if (take_driving) session->TakeDriving(sink);
    session->Subscribe(sink);
    bool late;
    {
      MutexLock lock(&mu_);
      late = done_;
    }
    if (late) session->Unsubscribe(sink.get());
  }
  // The session attached, or null (not yet, or not found).
  std::shared_ptr<LiveSession> session() const ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    return session_;
  }
  // The call is done (OnDone): no more subscriptions, and the one made is undone.
  void Done(const FrameSink* sink) ABSL_LOCKS_EXCLUDED(mu_) {
    std::shared_ptr<LiveSession> session;
    {
      MutexLock lock(&mu_);
      done_ = true;
      session = std::move(session_);
    }
    if (session && sink) session->Unsubscribe(sink);
  }
  // Whether the caller went: the call is done, or `ctx` says it was cancelled (asked only while
  // the call lasts, under the lock Done takes).
  bool Cancelled(grpc::CallbackServerContext* ctx) const ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    return done_ || ctx->IsCancelled();
  }

 private:
  mutable Mutex mu_;
  bool done_ ABSL_GUARDED_BY(mu_) = false;
  std::shared_ptr<LiveSession> session_ ABSL_GUARDED_BY(mu_);
};

// What the Watch and Drive reactors share: the stream's sink, its hold on the session, its stream
// slot, and two references, the call's (OnDone) and the pool's while it opens the session; the
// last one let go deletes the reactor. `GrpcReactor` is gRPC's reactor type, `Wire` the
// stream's write type.
template <typename Reactor, typename GrpcReactor, typename Wire>
class SessionStreamReactor : public GrpcReactor {
 public:
  // Each reaction comes after what started it (HappensBefore(Key()) there), and OnDone after
  // every other reaction has returned, as gRPC promises; covplan/sync/happens_before.h says why.
  void OnWriteDone(bool ok) override {
    HappensAfter(Key());
    sink_->OnWriteDone(ok);
  }
  void OnCancel() override {
    if (sink_) sink_->Close(absl::CancelledError("cancelled by the client"));
    HappensBefore(Key());
  }
  void OnDone() override {
    HappensAfter(Key());
    if (sink_) sink_->Detach();
    hold_.Done(sink_.get());
    if (opened_) env_.sessions.CloseStream();
    Unref();
  }

 protected:
  explicit SessionStreamReactor(Env& env) : env_(env) {}
  // The reactor's address, as StreamSink knows it.
  const void* Key() const { return static_cast<const Reactor*>(this); }

  // Authorizes the caller and takes a stream slot; false: the call was finished with the reason.
  bool Begin(grpc::CallbackServerContext* ctx, const char* method) {
    absl::Status auth;
    rc_ = ContextOf(env_, ctx, method, &auth);
    if (!auth.ok()) {
      HappensBefore(Key());
      this->Finish(ToGrpcStatus(auth));
      return false;
    }
    if (!env_.sessions.TryOpenStream()) {
      HappensBefore(Key());
      this->Finish(ToGrpcStatus(absl::ResourceExhaustedError("streams: the server holds its limit of open streams")));
      return false;
    }
    opened_ = true;
    rc_.cancelled = [this, ctx] { return hold_.Cancelled(ctx); };
    sink_ = std::make_shared<StreamSink<Reactor, Wire>>(static_cast<Reactor*>(this), env_.metrics);
    return true;
  }

  // Runs `open` on the pool, which holds the reactor until it returns; a full pool ends the stream.
  // `open` finds the session (a store read when another replica runs it) and attaches hold_.
  void OpenOnPool(const char* method, std::function<absl::Status()> open) {
    refs_ = 2;
    if (!env_.pool.TrySubmit([this, method, open = std::move(open)] {
          const absl::Status opened = GuardedCall(rc_, method, open);
          if (!opened.ok()) sink_->Close(opened);
          Unref();
        })) {
      refs_ = 1;
      ++env_.metrics.rejected;
      sink_->Close(absl::ResourceExhaustedError("server busy: too many requests in flight; retry with backoff"));
    }
  }

  Env& env_;
  RequestContext rc_;
  SessionStreamHold hold_;
  std::shared_ptr<StreamSink<Reactor, Wire>> sink_;

 private:
  void Unref() {
    if (refs_.fetch_sub(1) == 1) delete static_cast<Reactor*>(this);
  }
  bool opened_ = false;
  std::atomic<int> refs_{1};
};

class WatchReactor final : public SessionStreamReactor<WatchReactor, grpc::ServerWriteReactor<v1::Frame>, v1::Frame> {
 public:
  WatchReactor(Env& env, grpc::CallbackServerContext* ctx, const v1::WatchSessionRequest& request)
      : SessionStreamReactor(env) {
    if (!Begin(ctx, "WatchSession")) return;
    OpenOnPool("WatchSession", [this, request]() -> absl::Status {
      absl::StatusOr<std::shared_ptr<LiveSession>> session = env_.sessions.Find(rc_, request.id());
      if (!session.ok()) return session.status();
      if (request.input_coordinates()) sink_->SetInputFrame((*session)->site_frame());
      spdlog::debug("[{}] watch {}", rc_.request_id, request.id());
      hold_.Attach(*session, sink_, /*take_driving=*/false);
      return absl::OkStatus();
    });
  }
};

// Served raw: each message is parsed here, so garbage ends the stream with INVALID_ARGUMENT
// naming the message (gRPC's own parsing would make it look like the fleet's end of stream).
// The first message names the session: the pool finds it (see SessionStreamHold), then takes that
// message's reports and asks for the next.
class DriveReactor final
    : public SessionStreamReactor<DriveReactor, grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>,
                                  grpc::ByteBuffer> {
 public:
  DriveReactor(Env& env, grpc::CallbackServerContext* ctx) : SessionStreamReactor(env) {
    if (!Begin(ctx, "Drive")) return;
    HappensBefore(Key());
    StartRead(&wire_);
  }
  void OnReadDone(bool ok) override {
    HappensAfter(Key());
    if (!ok) {  // the fleet closed its side (or the call broke): end the stream
      sink_->Close(absl::OkStatus());
      return;
    }
    request_.Clear();
    if (!ParseWire(&wire_, &request_)) {
      ++env_.metrics.rejected;
      sink_->Close(absl::InvalidArgumentError(
          absl::StrCat("message ", messages_ + 1, ": not a covplan.v1.DriveRequest (the bytes do not decode)")));
      return;
    }
    if (session_) return Take();
    if (request_.session_id().empty()) {
      return sink_->Close(absl::InvalidArgumentError("session_id: missing on the first message"));
    }
    // No read is in flight until the pool's Take starts one. session_ is written there before
    // that read, and never again; OnDone asks hold_, which the pool may be filling meanwhile.
    OpenOnPool("Drive", [this]() -> absl::Status {
      absl::StatusOr<std::shared_ptr<LiveSession>> session = env_.sessions.Find(rc_, request_.session_id());
      if (!session.ok()) return session.status();
      if (request_.input_coordinates()) {
        input_frame_ = (*session)->site_frame();
        sink_->SetInputFrame(input_frame_);
      }
      session_ = *session;
      hold_.Attach(session_, sink_, /*take_driving=*/true);
      Take();
      return absl::OkStatus();
    });
  }

 private:
  // Takes request_ (a message of the session's stream), then reads the next.
  void Take() {
    // A stream taken over by a newer one was closed with ABORTED: read no more.
    if (!session_->Drives(sink_.get())) return;
    ++messages_;
    if (!request_.session_id().empty() && request_.session_id() != session_->id()) {
      // A stream-level slip costs this message's reports, not the stream.
      sink_->AddResults(
          RejectAll(request_, messages_,
                    absl::StrCat("session_id: this stream drives ", session_->id(), ", not ", request_.session_id())));
    } else if (request_.reports_size() > 0) {
      if (input_frame_) ReportsFromInput(*input_frame_, &request_);
      // Added to the stream's next frame: at once here, once the owner answered when relayed.
      session_->Report(request_, messages_,
                       [sink = sink_](std::vector<v1::ReportResult> results) { sink->AddResults(std::move(results)); });
    }
    // On the pool (the first message) the call may be finishing meanwhile: read only while the
    // sink has not finished it.
    sink_->WhileOpen([this] {
      HappensBefore(Key());
      StartRead(&wire_);
    });
  }

  int64_t messages_ = 0;
  std::shared_ptr<const SiteFrame> input_frame_;  // the fleet speaks the region's input CRS
  grpc::ByteBuffer wire_;
  v1::DriveRequest request_;
  std::shared_ptr<LiveSession> session_;  // the session driven, once the pool found it
};

// A long call that streams its progress, then its result in a last message: the work runs on
// the pool with a one-deep mailbox for progress (the newest wins), and may outlive the call.
// Progress is a message with stage and fraction; `work` returns the last message.
template <typename Progress>
class ProgressReactor final : public grpc::ServerWriteReactor<Progress> {
 public:
  using Report = std::function<void(std::string_view stage, double fraction)>;
  using Work = std::function<absl::StatusOr<Progress>(const RequestContext&, const Report&)>;

  ProgressReactor(Env& env, grpc::CallbackServerContext* ctx, const char* method, Work work)
      : env_(env), ctx_(ctx), method_(method) {
    absl::Status auth;
    rc_ = ContextOf(env_, ctx, method, &auth);
    if (!auth.ok()) {
      refs_ = 1;  // no Run to wait for
      this->Finish(ToGrpcStatus(auth));
      return;
    }
    // The build may outlive the call (OnDone); ask the context only while it exists.
    rc_.cancelled = [this] {
      MutexLock lock(&mu_);
      return call_done_ || ctx_->IsCancelled();
    };
    if (!env_.pool.TrySubmit([this, work = std::move(work)] { Run(work); })) {
      ++env_.metrics.rejected;
      refs_ = 1;  // no Run to wait for
      this->Finish(ToGrpcStatus(absl::ResourceExhaustedError("server busy: too many requests in flight")));
    }
  }
  void OnWriteDone(bool ok) override {
    if (ok) return Start(box_.Release());
    box_.Cancel();  // the call broke: finish it now; Run's last messages are dropped
    this->Finish(grpc::Status(grpc::StatusCode::CANCELLED, "stream broken"));
  }
  void OnDone() override {
    {
      MutexLock lock(&mu_);
      call_done_ = true;
    }
    box_.Cancel();
    Unref();
  }

 private:
  // Runs on the pool: progress goes out through the latest-value mailbox (the newest wins; the
  // last message, then the status, always go out while the call lasts).
  void Run(const Work& work) {
    absl::StatusOr<Progress> last = GuardedCall(rc_, method_, [&] {
      return work(rc_, [this](std::string_view stage, double f) {
        Progress p;
        p.set_stage(std::string(stage));
        p.set_fraction(f);
        box_.Put(std::move(p));
        Start(box_.Claim());
      });
    });
    if (last.ok()) box_.Put(std::move(*last));
    box_.Close(last.status());
    Start(box_.Claim());
    Unref();
  }
  void Start(typename LatestValueMailbox<Progress>::Taken taken) {
    if (taken.value) {
      out_ = std::move(*taken.value);  // only the one write in flight touches out_
      this->StartWrite(&out_);
    } else if (taken.end) {
      this->Finish(ToGrpcStatus(*taken.end));
    }
  }
  void Unref() {
    if (refs_.fetch_sub(1) == 1) delete this;
  }
  Env& env_;
  RequestContext rc_;
  Mutex mu_;
  grpc::CallbackServerContext* ctx_;
  const char* method_;
  std::atomic<int> refs_{2};  // the call (OnDone) and Run
  bool call_done_ ABSL_GUARDED_BY(mu_) = false;
  LatestValueMailbox<Progress> box_;
  Progress out_;
};

// A file streamed in parts, then handled whole on the pool: the parts are gathered up to the
// request size limit (RESOURCE_EXHAUSTED beyond it). Served raw: a part that does not decode is
// INVALID_ARGUMENT naming it, never the end of a shorter file.
template <typename Response>
class UploadReactor final : public grpc::ServerReadReactor<grpc::ByteBuffer> {
 public:
  using Work = std::function<absl::StatusOr<Response>(const RequestContext&, const std::string& body, bool build_map)>;
  UploadReactor(Env& env, grpc::CallbackServerContext* ctx, grpc::ByteBuffer* response, const char* method, Work work)
      : env_(env), ctx_(ctx), response_(response), method_(method), work_(std::move(work)), start_(SteadyClock::now()) {
    absl::Status auth;
    rc_ = ContextOf(env_, ctx, method, &auth);
    if (!auth.ok()) {
      Done(auth);
      return;
    }
    StartRead(&wire_);
  }
  void OnReadDone(bool ok) override {
    if (ok) {
      chunk_.Clear();
      if (!ParseWire(&wire_, &chunk_)) {
        ++env_.metrics.rejected;
        return Done(absl::InvalidArgumentError(
            absl::StrCat("part ", parts_ + 1, ": not a covplan.v1.UploadChunk (the bytes do not decode)")));
      }
      if (parts_++ == 0) build_map_ = chunk_.build_map();
      const size_t limit = static_cast<size_t>(env_.backend.config().max_message_mb) << 20;
      if (body_.size() + chunk_.data().size() > limit) {
        return Done(absl::ResourceExhaustedError(
            absl::StrCat("data: the upload exceeds ", env_.backend.config().max_message_mb, " MiB")));
      }
      body_ += chunk_.data();
      StartRead(&wire_);
      return;
    }
    if (ctx_->IsCancelled()) return Done(absl::CancelledError("upload cancelled"));
    const bool queued = env_.pool.TrySubmit([this] {
      absl::StatusOr<Response> result = GuardedCall(rc_, method_, [&] { return work_(rc_, body_, build_map_); });
      if (result.ok()) ToWire(*result, response_);
      Done(result.status());
    });
    if (!queued) {
      ++env_.metrics.rejected;
      Done(absl::ResourceExhaustedError("server busy: too many requests in flight; retry with backoff"));
    }
  }
  void OnDone() override { delete this; }

 private:
  void Done(const absl::Status& status) {
    env_.metrics.ObserveRequest("grpc", method_, StatusCodeName(status.code()),
                                std::chrono::duration<double>(SteadyClock::now() - start_).count());
    Log(rc_, method_, status, start_);
    Finish(ToGrpcStatus(status));
  }
  Env& env_;
  grpc::CallbackServerContext* ctx_;
  grpc::ByteBuffer* response_;
  const char* method_;
  Work work_;
  RequestContext rc_;
  SteadyClock::time_point start_;
  grpc::ByteBuffer wire_;
  v1::UploadChunk chunk_;
  std::string body_;
  int parts_ = 0;
  bool build_map_ = false;
};

// The generated CallbackService with the upload served raw (see UploadReactor).
using RegionsBase = v1::Regions::WithCallbackMethod_CreateRegion<v1::Regions::WithRawCallbackMethod_UploadRegion<
    v1::Regions::WithCallbackMethod_GetRegion<v1::Regions::WithCallbackMethod_ListRegions<
        v1::Regions::WithCallbackMethod_DeleteRegion<v1::Regions::WithCallbackMethod_GetMap<
            v1::Regions::WithCallbackMethod_WatchMapBuild<v1::Regions::WithCallbackMethod_MapPoints<
                v1::Regions::WithCallbackMethod_GetMapMesh<v1::Regions::Service>>>>>>>>>;
using DensitiesBase =
    v1::Densities::WithCallbackMethod_CreateDensity<v1::Densities::WithRawCallbackMethod_UploadDensity<
        v1::Densities::WithCallbackMethod_GetDensity<v1::Densities::WithCallbackMethod_ListDensities<
            v1::Densities::WithCallbackMethod_DeleteDensity<v1::Densities::Service>>>>>;
// Drive served raw (see DriveReactor).
using SessionsBase = v1::Sessions::WithCallbackMethod_CreateSession<
    v1::Sessions::WithCallbackMethod_GetSession<v1::Sessions::WithCallbackMethod_ListSessions<
        v1::Sessions::WithCallbackMethod_UpdateSession<v1::Sessions::WithCallbackMethod_DeleteSession<
            v1::Sessions::WithCallbackMethod_WatchSession<v1::Sessions::WithRawCallbackMethod_Drive<
                v1::Sessions::WithCallbackMethod_Report<v1::Sessions::Service>>>>>>>>;

class RegionsService final : public RegionsBase {
 public:
  explicit RegionsService(Env& env) : env_(env) {}
  grpc::ServerUnaryReactor* CreateRegion(grpc::CallbackServerContext* ctx, const v1::CreateRegionRequest* req,
                                         v1::Region* resp) override {
    return Offload(env_, ctx, "CreateRegion", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.CreateRegion(rc, *req); });
  }
  grpc::ServerReadReactor<grpc::ByteBuffer>* UploadRegion(grpc::CallbackServerContext* ctx,
                                                          grpc::ByteBuffer* resp) override {
    return new UploadReactor<v1::Region>(env_, ctx, resp, "UploadRegion",
                                         [this](const RequestContext& rc, const std::string& body, bool build_map) {
                                           v1::CreateRegionRequest request;
                                           request.set_geojson(body);
                                           request.set_build_map(build_map);
                                           return env_.backend.CreateRegion(rc, request);
                                         });
  }
  grpc::ServerUnaryReactor* GetRegion(grpc::CallbackServerContext* ctx, const v1::GetRegionRequest* req,
                                      v1::Region* resp) override {
    return Offload(env_, ctx, "GetRegion", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.GetRegion(rc, req->id()); });
  }
  grpc::ServerUnaryReactor* ListRegions(grpc::CallbackServerContext* ctx, const v1::ListRequest* req,
                                        v1::ListRegionsResponse* resp) override {
    return Offload(env_, ctx, "ListRegions", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.ListRegions(rc, *req); });
  }
  grpc::ServerUnaryReactor* DeleteRegion(grpc::CallbackServerContext* ctx, const v1::DeleteRequest* req,
                                         google::protobuf::Empty* resp) override {
    return Offload(env_, ctx, "DeleteRegion", resp, [this, req](const RequestContext& rc) {
      return env_.sessions.DeleteRegion(rc, req->id(), req->force());
    });
  }
  grpc::ServerUnaryReactor* GetMap(grpc::CallbackServerContext* ctx, const v1::GetMapRequest* req,
                                   v1::MapSummary* resp) override {
    return Offload(env_, ctx, "GetMap", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.GetMap(rc, *req); });
  }
  grpc::ServerWriteReactor<v1::MapBuildProgress>* WatchMapBuild(grpc::CallbackServerContext* ctx,
                                                                const v1::GetMapRequest* req) override {
    return new ProgressReactor<v1::MapBuildProgress>(
        env_, ctx, "BuildMap",
        [this, request = *req](const RequestContext& rc, const auto& report) -> absl::StatusOr<v1::MapBuildProgress> {
          absl::StatusOr<v1::MapSummary> summary = env_.backend.GetMap(rc, request, report);
          if (!summary.ok()) return summary.status();
          v1::MapBuildProgress last;
          last.set_stage("done");
          last.set_fraction(1);
          *last.mutable_summary() = std::move(*summary);
          return last;
        });
  }
  grpc::ServerUnaryReactor* GetMapMesh(grpc::CallbackServerContext* ctx, const v1::GetMapRequest* req,
                                       v1::MapMesh* resp) override {
    return Offload(env_, ctx, "GetMapMesh", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.GetMapMesh(rc, *req); });
  }
  grpc::ServerUnaryReactor* MapPoints(grpc::CallbackServerContext* ctx, const v1::MapPointsRequest* req,
                                      v1::MapPointsResponse* resp) override {
    return Offload(env_, ctx, "MapPoints", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.MapPoints(rc, *req); });
  }

 private:
  Env& env_;
};

class DensitiesService final : public DensitiesBase {
 public:
  explicit DensitiesService(Env& env) : env_(env) {}
  grpc::ServerUnaryReactor* CreateDensity(grpc::CallbackServerContext* ctx, const v1::CreateDensityRequest* req,
                                          v1::Density* resp) override {
    return Offload(env_, ctx, "CreateDensity", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.CreateDensity(rc, *req); });
  }
  grpc::ServerReadReactor<grpc::ByteBuffer>* UploadDensity(grpc::CallbackServerContext* ctx,
                                                           grpc::ByteBuffer* resp) override {
    return new UploadReactor<v1::Density>(env_, ctx, resp, "UploadDensity",
                                          [this](const RequestContext& rc, const std::string& body, bool) {
                                            return env_.backend.CreateDensityFromFile(rc, body);
                                          });
  }
  grpc::ServerUnaryReactor* GetDensity(grpc::CallbackServerContext* ctx, const v1::GetDensityRequest* req,
                                       v1::Density* resp) override {
    return Offload(env_, ctx, "GetDensity", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.GetDensity(rc, req->id()); });
  }
  grpc::ServerUnaryReactor* ListDensities(grpc::CallbackServerContext* ctx, const v1::ListRequest* req,
                                          v1::ListDensitiesResponse* resp) override {
    return Offload(env_, ctx, "ListDensities", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.ListDensities(rc, *req); });
  }
  grpc::ServerUnaryReactor* DeleteDensity(grpc::CallbackServerContext* ctx, const v1::DeleteRequest* req,
                                          google::protobuf::Empty* resp) override {
    return Offload(env_, ctx, "DeleteDensity", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.DeleteDensity(rc, req->id()); });
  }

 private:
  Env& env_;
};

class PlansService final : public v1::Plans::CallbackService {
 public:
  explicit PlansService(Env& env) : env_(env) {}
  grpc::ServerUnaryReactor* CreatePlan(grpc::CallbackServerContext* ctx, const v1::CreatePlanRequest* req,
                                       v1::Plan* resp) override {
    return Offload(env_, ctx, "CreatePlan", resp,
                   [this, req](const RequestContext& rc) { return env_.backend.CreatePlan(rc, *req); });
  }
  grpc::ServerWriteReactor<v1::PlanProgress>* StreamPlan(grpc::CallbackServerContext* ctx,
                                                         const v1::CreatePlanRequest* req) override {
    return new ProgressReactor<v1::PlanProgress>(
        env_, ctx, "StreamPlan",
        [this, request = *req](const RequestContext& rc, const auto& report) -> absl::StatusOr<v1::PlanProgress> {
          absl::StatusOr<v1::Plan> plan = env_.backend.CreatePlan(rc, request, report);
          if (!plan.ok()) return plan.status();
          v1::PlanProgress last;
          last.set_stage("done");
          last.set_fraction(1);
          *last.mutable_plan() = std::move(*plan);
          return last;
        });
  }

 private:
  Env& env_;
};

class SessionsService final : public SessionsBase {
 public:
  explicit SessionsService(Env& env) : env_(env) {}
  grpc::ServerUnaryReactor* CreateSession(grpc::CallbackServerContext* ctx, const v1::CreateSessionRequest* req,
                                          v1::Session* resp) override {
    return Offload(env_, ctx, "CreateSession", resp,
                   [this, req](const RequestContext& rc) { return env_.sessions.Create(rc, *req); });
  }
  grpc::ServerUnaryReactor* GetSession(grpc::CallbackServerContext* ctx, const v1::GetSessionRequest* req,
                                       v1::Session* resp) override {
    return Offload(env_, ctx, "GetSession", resp, [this, req](const RequestContext& rc) -> absl::StatusOr<v1::Session> {
      absl::StatusOr<std::shared_ptr<LiveSession>> s = env_.sessions.Find(rc, req->id());
      if (!s.ok()) return s.status();
      return (*s)->Get();
    });
  }
  grpc::ServerUnaryReactor* ListSessions(grpc::CallbackServerContext* ctx, const v1::ListRequest* req,
                                         v1::ListSessionsResponse* resp) override {
    return Offload(env_, ctx, "ListSessions", resp,
                   [this, req](const RequestContext& rc) { return env_.sessions.List(rc, *req); });
  }
  grpc::ServerUnaryReactor* UpdateSession(grpc::CallbackServerContext* ctx, const v1::UpdateSessionRequest* req,
                                          v1::Session* resp) override {
    return Offload(env_, ctx, "UpdateSession", resp,
                   [this, req](const RequestContext& rc) { return env_.sessions.Update(rc, *req); });
  }
  grpc::ServerUnaryReactor* DeleteSession(grpc::CallbackServerContext* ctx, const v1::DeleteRequest* req,
                                          google::protobuf::Empty* resp) override {
    return Offload(env_, ctx, "DeleteSession", resp,
                   [this, req](const RequestContext& rc) { return env_.sessions.Delete(rc, req->id()); });
  }
  grpc::ServerWriteReactor<v1::Frame>* WatchSession(grpc::CallbackServerContext* ctx,
                                                    const v1::WatchSessionRequest* req) override {
    return new WatchReactor(env_, ctx, *req);
  }
  grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* Drive(grpc::CallbackServerContext* ctx) override {
    return new DriveReactor(env_, ctx);
  }
  grpc::ServerUnaryReactor* Report(grpc::CallbackServerContext* ctx, const v1::DriveRequest* req,
                                   v1::ReportResponse* resp) override {
    return Offload(env_, ctx, "Report", resp,
                   [this, req](const RequestContext& rc) -> absl::StatusOr<v1::ReportResponse> {
                     if (req->session_id().empty()) return absl::InvalidArgumentError("session_id: missing");
                     absl::StatusOr<std::shared_ptr<LiveSession>> s = env_.sessions.Find(rc, req->session_id());
                     if (!s.ok()) return s.status();
                     return (*s)->ReportOnce(*req);
                   });
  }

 private:
  Env& env_;
};

// gRPC's callback handlers refuse a unary or server-streaming request whose bytes do not decode
// before any covplan code runs, with a bare UNIMPLEMENTED; the request is the caller's mistake,
// so the status becomes INVALID_ARGUMENT naming the message. (The streams that read several
// messages, Drive and the uploads, are served raw and parse their messages themselves.)
class UndecodableRequestInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit UndecodableRequestInterceptor(grpc::experimental::ServerRpcInfo* info) : method_(info->method()) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    using Hook = grpc::experimental::InterceptionHookPoints;
    if (methods->QueryInterceptionHookPoint(Hook::POST_RECV_MESSAGE) && methods->GetRecvMessage() == nullptr) {
      undecodable_ = true;
    }
    if (undecodable_ && methods->QueryInterceptionHookPoint(Hook::PRE_SEND_STATUS)) {
      const grpc::Status status = methods->GetSendStatus();
      if (status.error_code() == grpc::StatusCode::UNIMPLEMENTED && status.error_message().empty()) {
        methods->ModifySendStatus(
            grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                         absl::StrCat("request: the bytes do not decode as the request message of ", method_)));
      }
    }
    methods->Proceed();
  }

 private:
  const std::string method_;
  bool undecodable_ = false;
};

class UndecodableRequestInterceptorFactory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  grpc::experimental::Interceptor* CreateServerInterceptor(grpc::experimental::ServerRpcInfo* info) override {
    using Type = grpc::experimental::ServerRpcInfo::Type;
    if (info->type() != Type::UNARY && info->type() != Type::SERVER_STREAMING) return nullptr;
    return new UndecodableRequestInterceptor(info);
  }
};

}  // namespace

struct GrpcServices::Impl {
  explicit Impl(Env& env) : regions(env), densities(env), plans(env), sessions(env) {}
  RegionsService regions;
  DensitiesService densities;
  PlansService plans;
  SessionsService sessions;
};

GrpcServices::GrpcServices(Backend& backend, SessionManager& sessions, ThreadPool& pool, Metrics& metrics,
                           ApiKeys* keys)
    : env_(new Env{backend, sessions, pool, metrics, keys}), impl_(std::make_unique<Impl>(*env_)) {}
GrpcServices::~GrpcServices() = default;

void GrpcServices::Register(grpc::ServerBuilder& builder) {
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  interceptors.push_back(std::make_unique<UndecodableRequestInterceptorFactory>());
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  builder.RegisterService(&impl_->regions);
  builder.RegisterService(&impl_->densities);
  builder.RegisterService(&impl_->plans);
  builder.RegisterService(&impl_->sessions);
}

}  // namespace covplan
