// A fixed pool of threads with a bounded queue, where the server runs what must not run on gRPC's
// reaction threads (map builds, plans). TrySubmit refuses work beyond the bound instead of letting
// a queue grow, so overload turns into RESOURCE_EXHAUSTED rather than latency.
//
//   ThreadPool pool(4, 64);
//   if (!pool.TrySubmit([] { Work(); })) return Overloaded();
#ifndef COVPLAN_SERVER_THREAD_POOL_H_
#define COVPLAN_SERVER_THREAD_POOL_H_

#include <deque>
#include <functional>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "covplan/sync/mutex.h"

namespace covplan {

class ThreadPool {
 public:
  // threads  workers; max_pending  queued plus running tasks at most
  ThreadPool(int threads, int max_pending);
  ~ThreadPool();  // runs what is queued, then joins
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  bool TrySubmit(std::function<void()> task) ABSL_LOCKS_EXCLUDED(mu_);
  int pending() const ABSL_LOCKS_EXCLUDED(mu_);

 private:
  void Run() ABSL_LOCKS_EXCLUDED(mu_);
  const int max_pending_;
  mutable Mutex mu_;
  std::deque<std::function<void()>> queue_ ABSL_GUARDED_BY(mu_);
  int running_ ABSL_GUARDED_BY(mu_) = 0;
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_THREAD_POOL_H_
