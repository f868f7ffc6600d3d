// The project's mutex: std::mutex with clang's thread-safety annotations, and condition waits
// that need no notify. It exists because Debian's Abseil is not built with ThreadSanitizer:
// absl::Mutex synchronises through atomics and futexes TSan cannot see, so every access it guards
// would be reported as a race, while std::mutex goes through pthread, which TSan intercepts. The
// annotations (ABSL_GUARDED_BY on members, ABSL_EXCLUSIVE_LOCKS_REQUIRED on functions) are
// checked by clang's -Wthread-safety, as errors in the clang builds.
//
//   Mutex mu_;
//   int queued_ ABSL_GUARDED_BY(mu_) = 0;
//   MutexLock lock(&mu_);
//   mu_.Await([this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return queued_ > 0; });
#ifndef COVPLAN_SYNC_MUTEX_H_
#define COVPLAN_SYNC_MUTEX_H_

#include <chrono>
#include <condition_variable>
#include <mutex>

#include "absl/base/thread_annotations.h"

namespace covplan {

class ABSL_LOCKABLE Mutex {
 public:
  Mutex() = default;
  Mutex(const Mutex&) = delete;
  Mutex& operator=(const Mutex&) = delete;

  void Lock() ABSL_EXCLUSIVE_LOCK_FUNCTION() { mu_.lock(); }
  // Waiters re-check their conditions after every unlock (as with absl::Mutex): no notify calls.
  // They are woken before the unlock, not after: once unlocked, a waiter may return and destroy
  // this Mutex (the last handler of a server that is being stopped), and a notify then would touch
  // a destroyed condition variable (TSan found it in SecurityTest).
  void Unlock() ABSL_UNLOCK_FUNCTION() {
    if (waiters_ > 0) cv_.notify_all();
    mu_.unlock();
  }

  // Waits until `condition()` holds; the lock is released while waiting and held again on return.
  // The condition runs on this thread, with the lock held.
  template <typename Condition>
  void Await(Condition condition) ABSL_EXCLUSIVE_LOCKS_REQUIRED(this) {
    std::unique_lock<std::mutex> lock(mu_, std::adopt_lock);
    ++waiters_;
    cv_.wait(lock, condition);
    --waiters_;
    lock.release();
  }
  // As Await, for at most `timeout`; returns whether the condition holds.
  template <typename Condition, typename Rep, typename Period>
  bool AwaitFor(Condition condition, std::chrono::duration<Rep, Period> timeout) ABSL_EXCLUSIVE_LOCKS_REQUIRED(this) {
    std::unique_lock<std::mutex> lock(mu_, std::adopt_lock);
    ++waiters_;
    const bool held = cv_.wait_for(lock, timeout, condition);
    --waiters_;
    lock.release();
    return held;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  int waiters_ = 0;  // threads in Await (read and written with mu_ held)
};

// Holds a Mutex for its scope.
class ABSL_SCOPED_LOCKABLE MutexLock {
 public:
  explicit MutexLock(Mutex* mu) ABSL_EXCLUSIVE_LOCK_FUNCTION(mu) : mu_(mu) { mu_->Lock(); }
  ~MutexLock() ABSL_UNLOCK_FUNCTION() { mu_->Unlock(); }
  MutexLock(const MutexLock&) = delete;
  MutexLock& operator=(const MutexLock&) = delete;

 private:
  Mutex* const mu_;
};

}  // namespace covplan

#endif  // COVPLAN_SYNC_MUTEX_H_
