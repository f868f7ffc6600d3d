// Stored sessions started again on this replica (at start-up, on a take-over), and sessions dropped.
#include "covplan/server/session_manager.h"

#include <chrono>
#include <thread>
#include <vector>

#include <google/protobuf/util/json_util.h>

#include "absl/strings/str_cat.h"
#include "spdlog/spdlog.h"

namespace covplan {

bool SessionManager::RestoreOne(const StoredRecord& r, const std::function<bool()>& stop, bool unheld) {
  v1::Session stored;
  if (!google::protobuf::util::JsonStringToMessage(r.body, &stored).ok()) {
    spdlog::warn("session {}: stored definition unreadable; skipped", r.id);
    return false;
  }
  if (!stored.state().failure().empty()) {
    // It stopped itself: nobody resumes it (Find answers with its failure; DELETE removes it).
    spdlog::info("session {} not resumed: it failed ({})", r.id, stored.state().failure());
    return false;
  }
  RequestContext ctx{"restore-" + r.id};
  // The store key names the tenant: "<tenant>:ses_..." (none for the default tenant).
  const size_t colon = r.id.rfind(':');
  if (colon != std::string::npos) ctx.tenant = r.id.substr(0, colon);
  const std::string public_id = ctx.Unscoped(r.id);
  ctx.cancelled = stop;  // a drain cancels a map build in progress
  const int64_t created = stored.create_time().seconds() * 1000 + stored.create_time().nanos() / 1000000;
  auto start = [&] {
    return Session::Start(SessionDeps(), ctx, public_id, stored.spec(), created, stored.revision(),
                          stored.has_state() ? &stored.state() : nullptr, /*stored=*/true);
  };
  auto claim = [&]() -> bool {
    if (!store_.Shared()) return true;
    absl::StatusOr<bool> leased = store_.ClaimLease(r.id, owner_, kLeaseTtlMs);
    if (!leased.ok()) spdlog::warn("session {} not resumed: {}", r.id, std::string(leased.status().message()));
    return leased.ok() && *leased;  // false: another server runs it
  };
  auto give_up = [&] {
    if (store_.Shared()) (void)store_.ReleaseLease(r.id, owner_);
    return false;
  };
  // Handed over by a drain, not left by a server that died: saved a moment ago (a dead server's
  // lease runs out kLeaseTtlMs after its last renewal, so its last save is older than that).
  // Clocks of different machines only decide which of the two orders below is taken.
  const auto saved =
      std::chrono::system_clock::time_point(std::chrono::seconds(stored.state().save_time().seconds()) +
                                            std::chrono::nanoseconds(stored.state().save_time().nanos()));
  const bool handed_over = unheld && stored.has_state() &&
                           std::chrono::system_clock::now() - saved < std::chrono::milliseconds(kLeaseTtlMs / 2);
  absl::StatusOr<std::shared_ptr<Session>> session = absl::UnknownError("not started");
  if (store_.Shared() && handed_over) {
    // Started first, the lease claimed after: the draining server runs the session on until
    // another holds its lease (HandOver), so it covers the slow part of resuming (the map, the
    // model, the dynamics). The session has no stream and stores nothing before the claim; when
    // another server claims it first, it stops unseen. (A dead server's sessions are claimed
    // first: nothing runs them meanwhile, and the survivors would all start each one.)
    session = start();
    if (!session.ok()) {
      spdlog::warn("session {} not restored: {}", r.id, std::string(session.status().message()));
      return false;
    }
    if (!claim()) {
      (*session)->Stop(absl::AbortedError("another server took the session over"));
      return false;
    }
  } else {
    if (!claim()) return false;
    session = start();
    if (!session.ok()) {
      spdlog::warn("session {} not restored: {}", r.id, std::string(session.status().message()));
      return give_up();
    }
  }
  bool shutting_down = false;
  {
    MutexLock lock(&mu_);
    shutting_down = shut_down_;
    if (!shutting_down) {
      sessions_[r.id] = *session;
      if (relay_) relay_->Serve(r.id, *session);
      if (!stored.spec().request_id().empty()) by_request_[ctx.Scoped(stored.spec().request_id())] = r.id;
    }
  }
  if (shutting_down) {  // outside the lock: Stop joins threads, give_up writes the store
    (*session)->Stop(absl::UnavailableError("server is shutting down"));
    return give_up();
  }
  // Deleted while it was being started: the DELETE found no running session and removed the
  // record; this one must not run on.
  if (absl::IsNotFound(store_.Get(RecordKind::kSession, r.id).status())) {
    Drop(r.id, absl::OkStatus());
    return false;
  }
  return true;
}

int SessionManager::RestoreAll(const std::function<bool()>& stop) {
  restoring_ = true;
  struct Done {
    std::atomic<bool>& flag;
    ~Done() { flag = false; }
  } done{restoring_};
  int started = 0;
  std::string after;
  for (;;) {
    absl::StatusOr<StoredPage> page = store_.List(RecordKind::kSession, after, 1000);
    if (!page.ok()) {
      spdlog::error("sessions not restored: {}", std::string(page.status().message()));
      return started;
    }
    for (const StoredRecord& r : page->records) {
      if (stop()) return started;
      if (RestoreOne(r, stop)) ++started;
    }
    if (page->next_after.empty()) return started;
    after = page->next_after;
  }
}

void SessionManager::Drop(const std::string& id, const absl::Status& reason) {
  std::shared_ptr<Session> session;
  {
    MutexLock lock(&mu_);
    auto it = sessions_.find(id);
    if (it == sessions_.end()) return;
    session = std::move(it->second);
    sessions_.erase(it);
    for (auto r = by_request_.begin(); r != by_request_.end(); ++r) {
      if (r->second == id) {
        by_request_.erase(r);
        break;
      }
    }
  }
  session->Stop(reason);
  if (relay_) relay_->Unserve(id);
}

}  // namespace covplan
