// Where a live session searches its world targets: a thread of the session's own, so its frame
// loop never waits for a search (MinimiseSectorWorldCost over every sector costs more than a
// frame's period on a large fleet or a sanitized build). The loop offers the newest request each
// step; a request not yet started is replaced by a newer one (latest-value mailboxes both ways),
// and the loop takes the newest finished targets when it next steps. The thread starts with the
// first request; Stop (or the destructor) cancels the search under way between two sectors and
// joins.
//
//   TargetWorker worker;
//   worker.Offer(live.TargetRequest());                       // each step, the loop
//   if (std::optional<LiveTargets> t = worker.Take()) live.AdoptTargets(*t);
#ifndef COVPLAN_SERVER_TARGET_WORKER_H_
#define COVPLAN_SERVER_TARGET_WORKER_H_

#include <atomic>
#include <cstdint>
#include <optional>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "covplan/coverage/live_targets.h"
#include "covplan/server/latest_value_mailbox.h"
#include "covplan/sync/mutex.h"

namespace covplan {

class TargetWorker {
 public:
  // name  for the log (the session's id)
  explicit TargetWorker(std::string name);
  ~TargetWorker();  // Stop
  TargetWorker(const TargetWorker&) = delete;
  TargetWorker& operator=(const TargetWorker&) = delete;

  // The newest request: it replaces one not yet started. Dropped after Stop.
  void Offer(LiveTargetRequest request) ABSL_LOCKS_EXCLUDED(mu_);
  // The newest targets finished since the last Take, if any.
  std::optional<LiveTargets> Take();
  // Cancels the search under way, drops the request waiting and joins; later offers are dropped.
  void Stop() ABSL_LOCKS_EXCLUDED(mu_);

  int64_t searches() const { return searches_.load(); }  // finished, since the start

 private:
  void Run();
  const std::string name_;
  LatestValueMailbox<LiveTargetRequest> requests_;
  LatestValueMailbox<LiveTargets> found_;
  std::atomic<bool> cancel_{false};
  std::atomic<int64_t> searches_{0};
  Mutex mu_;
  bool stopped_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_ ABSL_GUARDED_BY(mu_);
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_TARGET_WORKER_H_
