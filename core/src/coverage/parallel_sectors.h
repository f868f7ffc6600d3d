// Internal to covplan::coverage: runs one independent job per sector on the calling thread and
// one more. A partition's sectors are searched independently (each reads the model and the
// partition's quadrature only, and writes its own slot), so a plan's search uses the second core
// the machine has; the results are those of a loop, in any order of running. An exception of a
// job is rethrown on the caller's thread once both threads are done.
//
//   ForEachSector(n, [&](int i) { found[i] = MinimiseSectorWorldCost(model, q, i, starts[i]); });
#ifndef COVPLAN_COVERAGE_PARALLEL_SECTORS_H_
#define COVPLAN_COVERAGE_PARALLEL_SECTORS_H_

#include <algorithm>
#include <atomic>
#include <exception>
#include <thread>

namespace covplan {

// n  jobs; f(i) for i in [0, n), each once, on this thread or a helper (only when n >= 2 and the
// machine has two hardware threads).
template <class F>
void ForEachSector(int n, F&& f) {
  const bool helper = n >= 2 && std::thread::hardware_concurrency() >= 2;
  if (!helper) {
    for (int i = 0; i < n; ++i) f(i);
    return;
  }
  std::atomic<int> next{0};
  std::exception_ptr failed[2];
  auto work = [&](int who) {
    try {
      for (int i = next.fetch_add(1); i < n; i = next.fetch_add(1)) f(i);
    } catch (...) {
      failed[who] = std::current_exception();
      next.store(n);  // the other thread stops after its job
    }
  };
  std::thread other(work, 1);
  work(0);
  other.join();
  for (const std::exception_ptr& e : failed) {
    if (e) std::rethrow_exception(e);
  }
}

}  // namespace covplan

#endif  // COVPLAN_COVERAGE_PARALLEL_SECTORS_H_
