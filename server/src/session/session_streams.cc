// A session's frame streams: subscribing and unsubscribing sinks, and which stream drives.
#include "covplan/server/session.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "session/session_parts.h"
#include "spdlog/spdlog.h"

namespace covplan {

void Session::Subscribe(std::shared_ptr<FrameSink> sink) {
  std::shared_ptr<const v1::Frame> first;
  absl::Status closed;
  {
    MutexLock lock(&frame_mu_);
    if (sinks_closed_) {
      closed = closed_with_.ok() ? absl::NotFoundError(absl::StrCat("session ", id_, " stopped")) : closed_with_;
    } else {
      sinks_.push_back(sink);
      first = latest_;
    }
  }
  if (!closed.ok()) return sink->Close(closed);  // stopped between the lookup and now
  if (first) sink->Offer(first);
}

void Session::Unsubscribe(const FrameSink* sink) {
  MutexLock lock(&frame_mu_);
  sinks_.erase(std::remove_if(sinks_.begin(), sinks_.end(), [&](const auto& s) { return s.get() == sink; }),
               sinks_.end());
}

void Session::TakeDriving(const std::shared_ptr<FrameSink>& sink) {
  std::shared_ptr<FrameSink> previous;
  {
    MutexLock lock(&frame_mu_);
    previous = driver_.lock();
    driver_ = sink;
  }
  if (previous && previous != sink) {
    spdlog::info("session {}: a newer Drive stream took over", id_);
    previous->Close(absl::AbortedError(
        absl::StrCat("drive: a newer Drive stream took session ", id_, " over (one drives a session at a time)")));
  }
}

bool Session::Drives(const FrameSink* sink) const {
  MutexLock lock(&frame_mu_);
  return driver_.lock().get() == sink;
}

}  // namespace covplan
