// A replica's end: its sessions stopped with a reason, or saved and handed over to the others.
#include "covplan/server/session_manager.h"

#include <map>
#include <memory>
#include <string>

#include "absl/strings/str_cat.h"
#include "spdlog/spdlog.h"

namespace covplan {

void SessionManager::Shutdown(const absl::Status& reason) {
  {
    MutexLock lock(&lease_mu_);
    leases_stopping_ = true;
  }
  if (renewer_.joinable()) renewer_.join();
  if (taker_.joinable()) taker_.join();
  if (relay_) relay_->CloseRelayed(reason);  // their clients go on through another replica
  std::map<std::string, std::shared_ptr<Session>> sessions;
  {
    MutexLock lock(&mu_);
    shut_down_ = true;
    sessions.swap(sessions_);
  }
  if (store_.Shared()) HandOver(sessions);
  for (auto& [id, session] : sessions) {
    // On the embedded store: the definition stays stored with its newest state, and a restart
    // resumes it.
    session->Stop(reason, /*save_final=*/!store_.Shared());
    if (relay_) relay_->Unserve(id);
  }
}

void SessionManager::HandOver(const std::map<std::string, std::shared_ptr<Session>>& sessions) {
  // Each session's state saved and its lease given up at once, so another server of the store
  // resumes it from there; meanwhile it runs on here (resuming takes the other server a few
  // hundred ms: the map's load, the model), until that server holds its lease or the wait ends.
  std::set<std::string> waiting;
  for (const auto& [id, session] : sessions) {
    if (relay_) relay_->StopAnswering(id);
    session->HandOver();
    if (store_.ReleaseLease(id, owner_).ok()) waiting.insert(id);
  }
  const auto deadline = std::chrono::steady_clock::now() + kHandOverWait;
  while (!waiting.empty() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    absl::StatusOr<std::vector<std::string>> unowned = store_.UnownedSessions(1000);
    if (!unowned.ok()) return;
    const std::set<std::string> still(unowned->begin(), unowned->end());
    for (auto it = waiting.begin(); it != waiting.end();) it = still.count(*it) ? std::next(it) : waiting.erase(it);
  }
}

}  // namespace covplan
