// A fixed pool of threads with a bounded queue, where the server runs what must not run on gRPC's
// reaction threads (map builds, plans). TrySubmit refuses work beyond the bound instead of letting
// a queue grow, so overload turns into RESOURCE_EXHAUSTED rather than latency.
//
//   ThreadPool pool(4, 64);
//   if (!pool.TrySubmit([] { Work(); })) return Overloaded();
#ifndef COVPLAN_SERVER_THREAD_POOL_H_
#define COVPLAN_SERVER_THREAD_POOL_H_

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace covplan {

class ThreadPool {
 public:
  // threads  workers; max_pending  queued plus running tasks at most
  ThreadPool(int threads, int max_pending);
  ~ThreadPool();  // runs what is queued, then joins
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  bool TrySubmit(std::function<void()> task);
  int pending() const;

 private:
  void Run();
  const int max_pending_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> queue_;
  int running_ = 0;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_THREAD_POOL_H_
