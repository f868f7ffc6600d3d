// The leases that say which replica runs a session: claimed with a session, renewed on a period,
// and taken over from a replica whose leases expired.
#include "covplan/server/session_manager.h"

#include <algorithm>
#include <chrono>
#include <set>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "spdlog/spdlog.h"

namespace covplan {

absl::Status SessionManager::ClaimNewLease(const std::string& key) {
  if (!store_.Shared()) return absl::OkStatus();
  absl::StatusOr<bool> claimed = store_.ClaimLease(key, owner_, kLeaseTtlMs);
  if (!claimed.ok()) return claimed.status();
  if (!*claimed) return absl::InternalError(absl::StrCat("the new session ", key, "'s lease is held already"));
  return absl::OkStatus();
}

void SessionManager::StartLeases(bool take_over) {
  if (!store_.Shared()) return;
  {
    MutexLock lock(&lease_mu_);
    if (leases_stopping_ || renewer_.joinable()) return;
  }
  renewer_ = std::thread([this] { RenewLoop(); });
  if (take_over) taker_ = std::thread([this] { TakeOverLoop(); });
}

bool SessionManager::SleepUnlessStopped(std::chrono::milliseconds period) {
  MutexLock lock(&lease_mu_);
  return !lease_mu_.AwaitFor([this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(lease_mu_) { return leases_stopping_; }, period);
}

void SessionManager::RenewLoop() {
  auto renewed = std::chrono::steady_clock::now();
  while (SleepUnlessStopped(kLeaseRenew)) {
    try {
      // The sessions running before the renewal: each claimed its lease before it ran, so one of
      // them missing from the renewed leases was really lost (a session started after the
      // snapshot may have claimed its lease after the renewal's query).
      std::vector<std::string> running;
      std::vector<std::pair<std::string, std::shared_ptr<Session>>> failed;
      {
        MutexLock lock(&mu_);
        for (const auto& [id, session] : sessions_) {
          if (session->failed()) {
            failed.emplace_back(id, session);
          } else {
            running.push_back(id);
          }
        }
      }
      // A session whose loop failed has stored its failure: it goes from here and its lease is
      // given up, so that no server waits for it; none resumes it (RestoreOne), and the streams
      // other servers relay end with its failure.
      for (const auto& [id, session] : failed) {
        const absl::Status why = session->failure();
        Drop(id, why);
        (void)store_.ReleaseLease(id, owner_);
        if (relay_) relay_->PublishEnded(id, why);
      }
      absl::StatusOr<std::vector<std::string>> held = store_.RenewLeases(owner_, kLeaseTtlMs);
      std::vector<std::string> lost;
      const auto now = std::chrono::steady_clock::now();
      store_reachable_ = held.ok();
      if (held.ok()) {
        renewed = now;
        const std::set<std::string> mine(held->begin(), held->end());
        for (const std::string& id : running) {
          if (mine.count(id) == 0) lost.push_back(id);
        }
      } else if (now - renewed > std::chrono::milliseconds(kLeaseTtlMs)) {
        // Not renewed within the lease: another server may run these sessions by now. Two servers
        // driving one fleet is worse than a pause; a server reaching the store resumes them.
        spdlog::error("leases not renewed for {} ms ({}): stopping this server's sessions",
                      std::chrono::duration_cast<std::chrono::milliseconds>(now - renewed).count(),
                      std::string(held.status().message()));
        lost = running;
      }
      for (const std::string& id : lost) {
        spdlog::warn("session {}: its lease went (taken over or deleted); stopped here", id);
        Drop(id, absl::UnavailableError("the session moved to another server; reconnect"));
      }
    } catch (const std::exception& e) {
      spdlog::error("lease renewal: {}", e.what());
    }
  }
}

void SessionManager::TakeOverLoop() {
  // Sessions that failed to start here wait before this server tries them again (another server
  // may succeed meanwhile); only this thread reads or writes it.
  std::map<std::string, std::chrono::steady_clock::time_point> retry_after;
  auto stop = [this] {
    MutexLock lock(&lease_mu_);
    return leases_stopping_;
  };
  while (SleepUnlessStopped(kTakeOverPoll)) {
    try {
      if (active() >= config_.max_sessions) continue;
      // Past the ones waiting out a retry (failed sessions among them: nobody owns those), so that
      // however many there are they never hide a session that can be taken over.
      absl::StatusOr<std::vector<std::string>> unowned =
          store_.UnownedSessions(static_cast<int>(32 + retry_after.size()));
      if (!unowned.ok()) continue;
      const auto now = std::chrono::steady_clock::now();
      std::vector<std::string> ids;
      for (const std::string& id : *unowned) {
        {
          MutexLock lock(&mu_);
          if (sessions_.count(id) > 0) continue;
        }
        auto wait = retry_after.find(id);
        if (wait != retry_after.end() && wait->second > now) continue;
        ids.push_back(id);
      }
      // Resumed kTakeOverThreads at a time: a dead server's sessions come back together, not one
      // after another (a session's start is mostly waiting on the store and the map's load).
      std::vector<char> started(ids.size(), 0);
      std::atomic<size_t> next{0};
      auto work = [&] {
        for (size_t k = next++; k < ids.size(); k = next++) {
          if (stop() || active() >= config_.max_sessions) return;
          absl::StatusOr<StoredRecord> record = store_.Get(RecordKind::kSession, ids[k]);
          if (!record.ok()) continue;
          try {
            started[k] = RestoreOne(*record, stop, /*unheld=*/true) ? 1 : 2;
          } catch (const std::exception& e) {
            spdlog::error("session {}: take-over failed: {}", ids[k], e.what());
            started[k] = 2;
          }
        }
      };
      std::vector<std::thread> workers;
      for (size_t t = 1; t < std::min(ids.size(), kTakeOverThreads); ++t) workers.emplace_back(work);
      work();
      for (std::thread& t : workers) t.join();
      for (size_t k = 0; k < ids.size(); ++k) {
        if (started[k] == 1) {
          spdlog::info("session {} taken over", ids[k]);
          retry_after.erase(ids[k]);
        } else if (started[k] == 2) {
          retry_after[ids[k]] = now + std::chrono::seconds(30);
        }
      }
    } catch (const std::exception& e) {
      spdlog::error("session take-over: {}", e.what());
    }
  }
}

}  // namespace covplan
