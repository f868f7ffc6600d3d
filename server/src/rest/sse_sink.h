// A stream of frames to one SSE client: the latest-value mailbox that the session's loop fills
// and the HTTP event loop drains (waking it on every offer).
//
//   auto sink = std::make_shared<rest::SseSink>(metrics, cache, input_frame, on_cancel);
//   session->Subscribe(sink);   // and return it to HttpServer as the stream's source
#ifndef COVPLAN_SERVER_REST_SSE_SINK_H_
#define COVPLAN_SERVER_REST_SSE_SINK_H_

#include <functional>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "covplan/server/errors.h"
#include "covplan/server/frame_sink.h"
#include "covplan/server/http_server.h"
#include "covplan/server/latest_value_mailbox.h"
#include "covplan/server/metrics.h"
#include "covplan/sync/mutex.h"
#include "rest/frame_json_cache.h"

namespace covplan::rest {

class SseSink final : public FrameSink, public HttpEventSource {
 public:
  // input_frame: frames in the region's input CRS (?input_coordinates=true); null: local metres.
  // on_cancel runs once when the client has gone.
  SseSink(Metrics& metrics, FrameJsonCache& json, std::shared_ptr<const SiteFrame> input_frame,
          std::function<void()> on_cancel)
      : metrics_(metrics), json_(json), input_frame_(std::move(input_frame)), on_cancel_(std::move(on_cancel)) {}

  void Offer(std::shared_ptr<const v1::Frame> frame) override {
    if (box_.Put(std::move(frame))) ++metrics_.frames_skipped;
    Wake();
  }
  void Close(const absl::Status& status) override {
    if (box_.Close(status)) Wake();
  }

  void SetWake(std::function<void()> wake) override ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    wake_ = std::move(wake);
    if (box_.has_pending()) wake_();
  }
  // On the event loop: the newest frame (or the end) as an SSE event; the frame's JSON is shared
  // with every other stream that sends it.
  HttpEvent Next(bool* last) override {
    LatestValueMailbox<std::shared_ptr<const v1::Frame>>::Taken taken = box_.Take();
    if (taken.value) {
      HttpEvent event;
      event.shared = json_.Get(*taken.value, input_frame_.get());
      event.shared_from = 1;  // past its "{": the stream's seq goes first
      ++seq_;                 // only the event loop touches seq_
      ++metrics_.frames_sent;
      // The JSON mapping writes int64 as a string; the frame's other fields follow.
      event.text = absl::StrCat("id: ", seq_, "\nevent: frame\ndata: {\"seq\":\"", seq_, "\",");
      event.tail = "\n\n";
      return event;
    }
    if (taken.end) {
      *last = true;
      nlohmann::json end = {{"status", StatusCodeName(taken.end->code())},
                            {"message", std::string(taken.end->message())}};
      return HttpEvent::Text(absl::StrCat(
          "event: end\ndata: ", end.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace), "\n\n"));
    }
    return {};
  }
  void Cancel() override ABSL_LOCKS_EXCLUDED(mu_) {
    {
      MutexLock lock(&mu_);
      if (cancelled_) return;
      cancelled_ = true;
      wake_ = nullptr;
    }
    box_.Cancel();
    on_cancel_();
  }

 private:
  void Wake() ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    if (wake_) wake_();  // under the lock: none after Cancel returns
  }
  Metrics& metrics_;
  FrameJsonCache& json_;
  const std::shared_ptr<const SiteFrame> input_frame_;
  const std::function<void()> on_cancel_;
  LatestValueMailbox<std::shared_ptr<const v1::Frame>> box_;
  Mutex mu_;
  std::function<void()> wake_ ABSL_GUARDED_BY(mu_);
  bool cancelled_ ABSL_GUARDED_BY(mu_) = false;
  int64_t seq_ = 0;
};

}  // namespace covplan::rest

#endif  // COVPLAN_SERVER_REST_SSE_SINK_H_
