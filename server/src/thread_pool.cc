#include "covplan/server/thread_pool.h"

namespace covplan {

ThreadPool::ThreadPool(int threads, int max_pending) : max_pending_(max_pending) {
  for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { Run(); });
}

ThreadPool::~ThreadPool() {
  {
    MutexLock lock(&mu_);
    stopping_ = true;
  }
  for (std::thread& t : threads_) t.join();
}

bool ThreadPool::TrySubmit(std::function<void()> task) {
  {
    MutexLock lock(&mu_);
    if (stopping_ || static_cast<int>(queue_.size()) + running_ >= max_pending_) return false;
    queue_.push_back(std::move(task));
  }
  return true;
}

int ThreadPool::pending() const {
  MutexLock lock(&mu_);
  return static_cast<int>(queue_.size()) + running_;
}

void ThreadPool::Run() {
  // Mutex wakes its waiters to re-check as the lock is released: no condition variable to notify.
  auto ready = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return stopping_ || !queue_.empty(); };
  for (;;) {
    std::function<void()> task;
    {
      MutexLock lock(&mu_);
      mu_.Await(ready);
      if (queue_.empty()) return;  // stopping, nothing left
      task = std::move(queue_.front());
      queue_.pop_front();
      ++running_;
    }
    try {
      task();
    } catch (...) {
      // The tasks catch their own (GuardedCall); this keeps the worker alive if one did not.
    }
    MutexLock lock(&mu_);
    --running_;
  }
}

}  // namespace covplan
