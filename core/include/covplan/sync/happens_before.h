// Tells ThreadSanitizer of an ordering it cannot see because a library not built with it makes the
// hand-off: Debian's gRPC runs a reactor's OnDone after its Finish, and its OnWriteDone after its
// StartWrite, on threads of its own, through atomics TSan does not observe. Mark the side that
// hands over with HappensBefore and the side that receives with HappensAfter, on the same
// address. Without TSan both compile to nothing.
//
//   HappensBefore(reactor);  reactor->Finish(status);     void OnDone() override { HappensAfter(this); ... }
#ifndef COVPLAN_SYNC_HAPPENS_BEFORE_H_
#define COVPLAN_SYNC_HAPPENS_BEFORE_H_

#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define COVPLAN_TSAN 1
#endif
#endif
#if !defined(COVPLAN_TSAN) && defined(__SANITIZE_THREAD__)
#define COVPLAN_TSAN 1
#endif

#ifdef COVPLAN_TSAN
#include <sanitizer/tsan_interface.h>
#endif

namespace covplan {

// What this thread did so far happens before whatever follows a HappensAfter(key) that comes later.
inline void HappensBefore(const void* key) {
#ifdef COVPLAN_TSAN
  __tsan_release(const_cast<void*>(key));
#else
  (void)key;
#endif
}

// The hand-offs marked with HappensBefore(key) so far happen before what this thread does next.
inline void HappensAfter(const void* key) {
#ifdef COVPLAN_TSAN
  __tsan_acquire(const_cast<void*>(key));
#else
  (void)key;
#endif
}

}  // namespace covplan

#endif  // COVPLAN_SYNC_HAPPENS_BEFORE_H_
