// Where one producer leaves values for one consumer that may be slower: at most one value waits,
// and a newer one replaces it (the stale one is skipped, never queued), then an end status once
// after the last value. Every stream of the server goes through it: a gRPC stream of frames or
// of progress, an SSE response.
//
// Ways to consume. A pull consumer (an event loop that is woken and asks) calls Take(), a thread
// of its own Wait(). A
// push consumer (a gRPC reactor that can have one write in flight) calls Claim() after each
// Put() or Close() and Release() after each finished write: the mailbox remembers whether a
// write is in flight, so exactly one caller starts the next write or the finish.
//
//   LatestValueMailbox<Frame> box;
//   if (box.Put(frame)) ++skipped;            // producer
//   Taken t = box.Claim();                    // push consumer: start a write if idle
//   if (t.value) StartWrite(*t.value); else if (t.end) Finish(*t.end);
//   ... OnWriteDone: t = box.Release(); (the same)
#ifndef COVPLAN_SERVER_LATEST_VALUE_MAILBOX_H_
#define COVPLAN_SERVER_LATEST_VALUE_MAILBOX_H_

#include <optional>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "covplan/sync/mutex.h"

namespace covplan {

template <typename T>
class LatestValueMailbox {
 public:
  // What the consumer has to do now: write `value`, or finish with `end` (once), or nothing.
  struct Taken {
    std::optional<T> value;
    std::optional<absl::Status> end;
  };

  // Leaves `value` for the consumer. Returns true when it replaced one not yet taken (a skipped
  // value). Dropped after Close or Cancel.
  bool Put(T value) ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    if (closed_ || cancelled_) return false;
    const bool replaced = pending_.has_value();
    pending_ = std::move(value);
    return replaced;
  }
  // No more values: the consumer gets the one waiting, then `status`. Returns false when the
  // mailbox was already closed or cancelled (the first status stays).
  bool Close(const absl::Status& status) ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    if (closed_ || cancelled_) return false;
    closed_ = true;
    status_ = Own(status);
    return true;
  }
  // The consumer is gone: the waiting value is dropped, nothing more is taken.
  void Cancel() ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    cancelled_ = true;
    pending_.reset();
  }

  // Runs `f` under the mailbox's lock unless it is closed or cancelled, and says whether it ran:
  // what `f` does comes before any end is handed out. (A push consumer that must start a read
  // before it may finish: the finish follows an end taken, or a Cancel, after this.)
  template <typename F>
  bool RunWhileOpen(F&& f) ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    if (closed_ || cancelled_) return false;
    f();
    return true;
  }

  // Pull: the waiting value, else the end once after Close, else nothing.
  Taken Take() ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    return TakeLocked();
  }
  // Pull, blocking (a consumer thread of its own): as Take, but waits until there is a value, the
  // end or a Cancel. Empty once the end was taken or after Cancel: the consumer stops.
  Taken Wait() ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    mu_.Await([this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return cancelled_ || pending_.has_value() || closed_; });
    return TakeLocked();
  }
  // Push: as Take, but only while no write is in flight; a value taken marks one in flight.
  Taken Claim() ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    if (in_flight_) return {};
    Taken taken = TakeLocked();
    in_flight_ = taken.value.has_value();
    return taken;
  }
  // Push: the write in flight is done; returns what to do next (as Claim).
  Taken Release() ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    in_flight_ = false;
    Taken taken = TakeLocked();
    in_flight_ = taken.value.has_value();
    return taken;
  }

  bool has_pending() const ABSL_LOCKS_EXCLUDED(mu_) {
    MutexLock lock(&mu_);
    return pending_.has_value() || (closed_ && !end_taken_ && !cancelled_);
  }

 private:
  // A status of its own: a copied absl::Status shares its message through a reference count,
  // and the consumer that takes the end reads it on its own thread while the mailbox's copy dies
  // on whichever thread lets the mailbox go. Debian's Abseil (not built with TSan) changes that
  // count where ThreadSanitizer cannot see it, so a shared one reads as a race.
  static absl::Status Own(const absl::Status& status) { return absl::Status(status.code(), status.message()); }

  Taken TakeLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    Taken taken;
    if (cancelled_) return taken;
    if (pending_) {
      taken.value = std::move(pending_);
      pending_.reset();
    } else if (closed_ && !end_taken_) {
      end_taken_ = true;
      taken.end = Own(status_);
    }
    return taken;
  }

  mutable Mutex mu_;
  std::optional<T> pending_ ABSL_GUARDED_BY(mu_);
  absl::Status status_ ABSL_GUARDED_BY(mu_);
  bool closed_ ABSL_GUARDED_BY(mu_) = false;
  bool cancelled_ ABSL_GUARDED_BY(mu_) = false;
  bool end_taken_ ABSL_GUARDED_BY(mu_) = false;
  bool in_flight_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_LATEST_VALUE_MAILBOX_H_
