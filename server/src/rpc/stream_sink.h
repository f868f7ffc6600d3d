// The sink of one stream of a session's frames (Watch, Drive): a latest-value mailbox between
// the session's loop and the reactor's one write in flight. Both methods are served raw: a write
// is the frame's bytes, serialised once for every stream (FrameWireCache), then the stream's own.
//
//   auto sink = std::make_shared<rpc::StreamSink<MyReactor>>(reactor, metrics, wire_cache);
//   session->Subscribe(sink);   // ... reactor's OnWriteDone: sink->OnWriteDone(ok)
#ifndef COVPLAN_SERVER_RPC_STREAM_SINK_H_
#define COVPLAN_SERVER_RPC_STREAM_SINK_H_

#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <utility>
#include <vector>

#include <grpcpp/support/byte_buffer.h>
#include <grpcpp/support/slice.h>

#include "absl/status/status.h"
#include "covplan/api/input_coordinates.h"
#include "covplan/server/frame_sink.h"
#include "covplan/server/grpc_status.h"
#include "covplan/server/latest_value_mailbox.h"
#include "covplan/server/metrics.h"
#include "covplan/server/report_inbox.h"
#include "covplan/sync/happens_before.h"
#include "covplan/sync/mutex.h"
#include "covplan/v1/covplan.pb.h"
#include "rpc/frame_wire_cache.h"
#include "spdlog/spdlog.h"

namespace covplan::rpc {

// Report results one frame of a Drive stream carries: two messages of the largest size.
inline constexpr size_t kMaxResultsPerFrame = size_t{2} * kMaxReportsPerMessage;

// One stream of frames: the session's loop offers frames to a latest-value mailbox and the
// reactor writes one at a time (a frame offered during a write waits; a newer one replaces it
// and counts as skipped), then finishes once after the last write.
template <typename Reactor>
class StreamSink final : public FrameSink {
 public:
  StreamSink(Reactor* reactor, Metrics& metrics, FrameWireCache& wire_cache)
      : reactor_(reactor), metrics_(metrics), wire_cache_(wire_cache) {}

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
  // Drive streams: report results that go out with this stream's next frame, at most
  // kMaxResultsPerFrame of them (a fleet that sends faster than it reads cannot pile them up):
  // the oldest past it are dropped and the frame counts them.
  void AddResults(std::vector<v1::ReportResult> results) ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    for (v1::ReportResult& r : results) results_.push_back(std::move(r));
    if (results_.size() > kMaxResultsPerFrame) {
      const size_t excess = results_.size() - kMaxResultsPerFrame;
      results_.erase(results_.begin(), results_.begin() + static_cast<std::ptrdiff_t>(excess));
      dropped_ += static_cast<int64_t>(excess);
    }
  }

 private:
  using Taken = LatestValueMailbox<std::shared_ptr<const v1::Frame>>::Taken;
  // Starts the write or the finish the mailbox handed out. The reactor outlives both: gRPC
  // calls OnDone only after Finish, and Finish is called once, after the last write.
  // The write's OnWriteDone and the finish's OnDone run on gRPC's threads after all this did
  // (HappensBefore just before each call).
  void Start(Taken taken) {
    if (taken.value) {
      Encode(*taken.value);
      HappensBefore(reactor_);
      reactor_->StartWrite(&wire_);
    } else if (taken.end) {
      grpc::Status status = ToGrpcStatus(*taken.end);
      HappensBefore(reactor_);
      reactor_->Finish(std::move(status));
    }
  }
  // The frame's shared bytes, then this stream's own: its seq and the report results that go
  // with this frame. Only the one write in flight touches wire_ and seq_.
  void Encode(const std::shared_ptr<const v1::Frame>& frame) ABSL_LOCKS_EXCLUDED(mu_) {
    v1::Frame own;
    own.set_seq(++seq_);
    std::shared_ptr<const SiteFrame> input;
    {
      MutexLock lock(&mu_);
      for (v1::ReportResult& r : results_) *own.add_report_results() = std::move(r);
      results_.clear();
      own.set_report_results_dropped(dropped_);
      dropped_ = 0;
      input = input_frame_;
    }
    if (input && own.report_results_size() > 0) {
      if (absl::Status s = FrameToInput(*input, &own); !s.ok()) {
        spdlog::warn("report results of frame {} not converted to input coordinates: {}", frame->tick(),
                     std::string(s.message()));
      }
    }
    const grpc::Slice parts[2] = {wire_cache_.Get(frame, input.get()), grpc::Slice(own.SerializeAsString())};
    grpc::ByteBuffer wire(parts, 2);
    wire_.Swap(&wire);
  }
  Reactor* const reactor_;
  Metrics& metrics_;
  FrameWireCache& wire_cache_;
  LatestValueMailbox<std::shared_ptr<const v1::Frame>> box_;
  Mutex mu_;
  std::deque<v1::ReportResult> results_ ABSL_GUARDED_BY(mu_);
  int64_t dropped_ ABSL_GUARDED_BY(mu_) = 0;
  std::shared_ptr<const SiteFrame> input_frame_ ABSL_GUARDED_BY(mu_);
  grpc::ByteBuffer wire_;
  int64_t seq_ = 0;
};

}  // namespace covplan::rpc

#endif  // COVPLAN_SERVER_RPC_STREAM_SINK_H_
