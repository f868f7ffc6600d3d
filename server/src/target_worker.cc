#include "covplan/server/target_worker.h"

#include <exception>
#include <utility>

#include "spdlog/spdlog.h"

namespace covplan {

TargetWorker::TargetWorker(std::string name) : name_(std::move(name)) {}

TargetWorker::~TargetWorker() { Stop(); }

void TargetWorker::Offer(LiveTargetRequest request) {
  MutexLock lock(&mu_);
  if (stopped_) return;
  requests_.Put(std::move(request));
  if (!thread_.joinable()) thread_ = std::thread([this] { Run(); });
}

std::optional<LiveTargets> TargetWorker::Take() { return found_.Take().value; }

void TargetWorker::Stop() {
  std::thread thread;
  {
    MutexLock lock(&mu_);
    if (stopped_) return;
    stopped_ = true;
    thread = std::move(thread_);
  }
  cancel_.store(true);
  requests_.Cancel();  // wakes a Wait, drops the request waiting
  if (thread.joinable()) thread.join();
  found_.Cancel();
}

void TargetWorker::Run() {
  for (LatestValueMailbox<LiveTargetRequest>::Taken t = requests_.Wait(); t.value; t = requests_.Wait()) {
    try {
      LiveTargets found = ComputeLiveTargets(*t.value, &cancel_);
      if (!found.complete) continue;  // cancelled
      found_.Put(std::move(found));
      searches_.fetch_add(1);
    } catch (const std::exception& e) {
      // A programmer's error in a search must not take the server down: the session keeps the
      // targets it has (and the next request tries again).
      spdlog::error("session {}: a world target search failed: {}", name_, e.what());
    }
  }
}

}  // namespace covplan
