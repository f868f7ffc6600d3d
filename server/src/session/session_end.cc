// How a session ends, whichever way: stopped (deleted, drained, its lease lost), handed over,
// or failed; its streams closed with the status that says why.
#include "covplan/server/session.h"

#include "absl/strings/str_cat.h"
#include "session/session_parts.h"
#include "spdlog/spdlog.h"

namespace covplan {

void Session::HandOver() {
  SaveNow();
  MutexLock lock(&save_mu_);
  handed_over_ = true;
}

void Session::Stop(const absl::Status& reason, bool save_final) {
  {
    MutexLock lock(&run_mu_);
    if (stopped_) return;
    stopped_ = stopping_ = true;  // wakes the loop's Await
  }
  if (loop_.joinable()) loop_.join();
  targets_.Stop();
  if (save_final) {
    // No frame will follow: a restart goes on right after the last one.
    MutexLock lock(&state_mu_);
    saves_.Put(RecordLocked(/*final=*/true));
  }
  saves_.Close(absl::OkStatus());  // the record waiting, if any, is saved before the saver ends
  if (saver_.joinable()) saver_.join();
  {
    MutexLock lock(&save_mu_);
    save_closed_ = true;  // the manager may delete the record now: no save may bring it back
  }
  CloseSinks(reason);
}

void Session::CloseSinks(const absl::Status& reason) {
  std::vector<std::shared_ptr<FrameSink>> sinks;
  std::shared_ptr<v1::Frame> last;
  absl::Status with;
  {
    MutexLock lock(&frame_mu_);
    sinks.swap(sinks_);
    // A failed session's streams were closed with its failure: later ones get it too.
    if (!sinks_closed_) closed_with_ = reason;
    sinks_closed_ = true;
    with = closed_with_;
    if (latest_) last = std::make_shared<v1::Frame>(*latest_);
  }
  // Marked before the first offer: the sinks read the frame on their own threads.
  if (last) last->set_stopped(true);
  for (const auto& sink : sinks) {
    if (with.ok() && last) sink->Offer(last);
    sink->Close(with);
  }
}

void Session::Fail(const absl::Status& why) {
  std::optional<Record> record;
  {
    MutexLock lock(&state_mu_);
    failure_ = why;
    failed_ = true;
    try {
      record = RecordLocked();  // the failure with the last good state
    } catch (const std::exception& e) {
      spdlog::error("session {}: its failure could not be recorded: {}", id_, e.what());
    }
  }
  if (record) saves_.Put(std::move(*record));  // the saver writes it before it ends
  CloseSinks(why);
}

absl::Status Session::failure() const {
  MutexLock lock(&state_mu_);
  return failure_;
}

absl::Status Session::RefuseIfFailed() const {
  if (failure_.ok()) return absl::OkStatus();
  return absl::FailedPreconditionError(
      absl::StrCat("session ", id_, " has failed (", failure_.message(), "); delete it and start another"));
}

}  // namespace covplan
