#include "covplan/server/session_manager.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <set>

#include <google/protobuf/util/json_util.h>

#include "absl/strings/str_cat.h"
#include "covplan/api/convert.h"
#include "spdlog/spdlog.h"

namespace covplan {

namespace {

std::string NewOwner() {
  char host[256] = "host";
  ::gethostname(host, sizeof host - 1);
  char owner[320];
  std::snprintf(owner, sizeof owner, "%s/%d/%08x", host, static_cast<int>(::getpid()),
                static_cast<unsigned>(std::random_device{}()));
  return owner;
}

}  // namespace

SessionManager::SessionManager(Backend& backend, Store& store, Metrics& metrics, const ServerConfig& config,
                               RedisBus* bus)
    : backend_(backend),
      store_(store),
      metrics_(metrics),
      config_(config),
      ids_(std::random_device{}()),
      owner_(NewOwner()) {
  if (bus && store_.Shared()) relay_ = std::make_unique<SessionRelay>(*bus, store_, backend_, metrics_, owner_);
}

SessionManager::~SessionManager() { Shutdown(absl::UnavailableError("server is shutting down")); }

std::string SessionManager::NewId() {
  char id[32];
  std::snprintf(id, sizeof id, "ses_%016llx", static_cast<unsigned long long>(ids_()));
  return id;
}

absl::StatusOr<v1::Session> SessionManager::Create(const RequestContext& ctx, const v1::CreateSessionRequest& request) {
  std::string id;
  // The idempotency key: the request's request_id, or else the x-request-id the client chose.
  v1::CreateSessionRequest keyed = request;
  if (keyed.request_id().empty() && ctx.client_request_id) keyed.set_request_id(ctx.request_id);
  const std::string key = keyed.request_id().empty() ? "" : ctx.Scoped(keyed.request_id());
  if (keyed.request_id().size() > 128) return absl::InvalidArgumentError("request_id: longer than 128 characters");
  {
    MutexLock lock(&mu_);
    if (shut_down_) return absl::UnavailableError("server is shutting down");
    if (!key.empty()) {
      auto it = by_request_.find(key);
      if (it != by_request_.end() && it->second.empty()) {
        return absl::AbortedError("request_id: a CreateSession with this request_id is in progress; retry");
      }
      if (it != by_request_.end()) {
        auto existing = sessions_.find(it->second);
        if (existing != sessions_.end()) return existing->second->Describe();  // the retry of a creation
        by_request_.erase(it);
      }
    }
    // Sessions being started count too, so concurrent creations cannot pass the cap.
    if (static_cast<int>(sessions_.size()) + starting_ >= config_.max_sessions) {
      ++metrics_.rejected;
      return absl::ResourceExhaustedError(
          absl::StrCat("sessions: the server runs its limit of ", config_.max_sessions, " sessions"));
    }
    id = NewId();
    ++starting_;
    if (!key.empty()) by_request_[key] = "";  // reserved while it starts
  }
  const auto now = std::chrono::system_clock::now().time_since_epoch();
  const int64_t created = std::chrono::duration_cast<std::chrono::milliseconds>(now).count();
  // The lease first: once the definition is stored, another server looking for sessions nobody
  // holds must find this one held.
  const absl::Status leased = ClaimNewLease(ctx.Scoped(id));
  absl::StatusOr<std::shared_ptr<Session>> session = leased.ok()
                                                         ? Session::Start(SessionDeps(), ctx, id, keyed, created, 1)
                                                         : absl::StatusOr<std::shared_ptr<Session>>(leased);
  if (!session.ok() && store_.Shared()) (void)store_.ReleaseLease(ctx.Scoped(id), owner_);
  bool shutting_down = false;
  {
    MutexLock lock(&mu_);
    --starting_;
    if (!key.empty()) by_request_.erase(key);
    if (!session.ok()) return session.status();
    shutting_down = shut_down_;
    if (!shutting_down) {
      sessions_[ctx.Scoped(id)] = *session;
      if (relay_) relay_->Serve(ctx.Scoped(id), *session);
      if (!key.empty()) by_request_[key] = ctx.Scoped(id);
    }
  }
  if (shutting_down) {
    // Outside the lock: Stop joins the session's threads and waits for its last store write.
    (*session)->Stop(absl::UnavailableError("server is shutting down"));
    return absl::UnavailableError("server is shutting down");
  }
  return (*session)->Describe();
}

absl::StatusOr<std::shared_ptr<LiveSession>> SessionManager::Find(const RequestContext& ctx,
                                                                  const std::string& id) const {
  if (id.empty()) return absl::InvalidArgumentError("id: missing");
  {
    MutexLock lock(&mu_);
    auto it = sessions_.find(ctx.Scoped(id));
    if (it != sessions_.end()) return it->second;
  }
  // Stored but not running here: failed, not resumed yet, or (on a shared store) run by another
  // server.
  const bool restoring = restoring_.load();
  absl::StatusOr<StoredRecord> record = store_.Get(RecordKind::kSession, ctx.Scoped(id));
  if (record.ok()) {
    v1::Session stored;
    if (google::protobuf::util::JsonStringToMessage(record->body, &stored).ok() && !stored.state().failure().empty()) {
      return absl::FailedPreconditionError(
          absl::StrCat("session ", id, " has failed (", stored.state().failure(), "); delete it and start another"));
    }
  }
  if ((restoring || store_.Shared()) && record.ok()) {
    if (restoring) {
      return absl::UnavailableError(absl::StrCat("session ", id, " is being resumed after a restart; retry shortly"));
    }
    if (relay_) return relay_->Relayed(ctx, ctx.Scoped(id), id);
    return absl::UnavailableError(absl::StrCat("session ", id,
                                               " runs on another server of this store (or is moving to one); "
                                               "ask that server, or retry"));
  }
  return absl::NotFoundError(absl::StrCat("session ", id, " not found"));
}

absl::StatusOr<v1::ListSessionsResponse> SessionManager::List(const RequestContext& ctx,
                                                              const v1::ListRequest& request) const {
  const int size = request.page_size() == 0 ? 100 : request.page_size();
  if (size < 1 || size > 1000) {
    return absl::InvalidArgumentError(absl::StrCat("page_size: must be 1 to 1000, got ", request.page_size()));
  }
  if (absl::Status s = CheckPageToken(request.page_token(), "ses_"); !s.ok()) return s;
  v1::ListSessionsResponse out;
  const std::string ns = ctx.Namespace();
  if (store_.Shared()) {
    // Every server's sessions are in the store; those running here as they stand now, the
    // others as last saved.
    absl::StatusOr<StoredPage> page = store_.List(RecordKind::kSession, ctx.Scoped(request.page_token()), size + 1, ns);
    if (!page.ok()) return page.status();
    for (const StoredRecord& r : page->records) {
      if (out.sessions_size() == size) {
        out.set_next_page_token(out.sessions(size - 1).id());
        break;
      }
      std::shared_ptr<Session> here;
      {
        MutexLock lock(&mu_);
        auto it = sessions_.find(r.id);
        if (it != sessions_.end()) here = it->second;
      }
      v1::Session* listed = out.add_sessions();
      if (here) {
        *listed = here->Describe();
      } else if (!google::protobuf::util::JsonStringToMessage(r.body, listed).ok()) {
        return absl::DataLossError(absl::StrCat("session ", ctx.Unscoped(r.id), ": stored definition unreadable"));
      }
    }
    return out;
  }
  // The page's sessions copied under the lock, described outside it (Describe takes each
  // session's state lock, which a planning step holds).
  std::vector<std::shared_ptr<Session>> page;
  bool more = false;
  {
    MutexLock lock(&mu_);
    for (auto it = sessions_.upper_bound(ctx.Scoped(request.page_token())); it != sessions_.end(); ++it) {
      // Only this tenant's: keys of its namespace with no further ':'.
      if (it->first.compare(0, ns.size(), ns) != 0) break;
      if (it->first.find(':', ns.size()) != std::string::npos) continue;
      if (static_cast<int>(page.size()) == size) {
        more = true;
        break;
      }
      page.push_back(it->second);
    }
  }
  for (const std::shared_ptr<Session>& session : page) *out.add_sessions() = session->Describe();
  if (more) out.set_next_page_token(out.sessions(size - 1).id());
  return out;
}

absl::StatusOr<v1::Session> SessionManager::Update(const RequestContext& ctx, const v1::UpdateSessionRequest& request) {
  absl::StatusOr<std::shared_ptr<LiveSession>> session = Find(ctx, request.id());
  if (!session.ok()) return session.status();
  return (*session)->Update(request);
}

absl::Status SessionManager::Delete(const RequestContext& ctx, const std::string& public_id) {
  if (public_id.empty()) return absl::InvalidArgumentError("id: missing");
  const std::string id = ctx.Scoped(public_id);
  std::shared_ptr<Session> session;
  {
    MutexLock lock(&mu_);
    auto it = sessions_.find(id);
    if (it != sessions_.end()) {
      session = std::move(it->second);
      sessions_.erase(it);
    }
  }
  if (session) {
    MutexLock lock(&mu_);
    for (auto it = by_request_.begin(); it != by_request_.end(); ++it) {
      if (it->second == id) {
        by_request_.erase(it);
        break;
      }
    }
  }
  if (!session) {
    // Stored but not running (not resumed yet, or its region could not be loaded): the record goes.
    absl::Status s = store_.Delete(RecordKind::kSession, id);
    // Its streams relayed by every server end now (its owner, losing the lease, stops it).
    if (s.ok() && relay_) relay_->PublishEnded(id, absl::OkStatus());
    return absl::IsNotFound(s) ? absl::NotFoundError(absl::StrCat("session ", public_id, " not found")) : s;
  }
  session->Stop(absl::OkStatus());
  if (relay_) relay_->Unserve(id);
  absl::Status s = store_.Delete(RecordKind::kSession, id);
  return absl::IsNotFound(s) ? absl::OkStatus() : s;
}

absl::Status SessionManager::DeleteRegion(const RequestContext& ctx, const std::string& region_id, bool force) {
  // The stored definitions name every session, running or not.
  std::vector<std::string> users;
  std::string after;
  for (;;) {
    absl::StatusOr<StoredPage> page = store_.List(RecordKind::kSession, after, 1000, ctx.Namespace());
    if (!page.ok()) return page.status();
    for (const StoredRecord& r : page->records) {
      v1::Session stored;
      if (google::protobuf::util::JsonStringToMessage(r.body, &stored).ok() && stored.spec().region_id() == region_id) {
        users.push_back(ctx.Unscoped(r.id));
      }
    }
    if (page->next_after.empty()) break;
    after = page->next_after;
  }
  if (!users.empty() && !force) {
    std::string names;
    for (size_t i = 0; i < users.size() && i < 5; ++i) absl::StrAppend(&names, i ? ", " : "", users[i]);
    if (users.size() > 5) absl::StrAppend(&names, " and ", users.size() - 5, " more");
    return absl::FailedPreconditionError(absl::StrCat("region ", region_id, " is used by ", users.size(),
                                                      " session(s): ", names,
                                                      "; delete them first, or delete the region with force"));
  }
  for (const std::string& id : users) {
    if (absl::Status s = Delete(ctx, id); !s.ok() && !absl::IsNotFound(s)) return s;
    spdlog::info("[{}] session {} deleted with its region {}", ctx.request_id, id, region_id);
  }
  return backend_.DeleteRegion(ctx, region_id);
}

absl::Status SessionManager::ClaimNewLease(const std::string& key) {
  if (!store_.Shared()) return absl::OkStatus();
  absl::StatusOr<bool> claimed = store_.ClaimLease(key, owner_, kLeaseTtlMs);
  if (!claimed.ok()) return claimed.status();
  if (!*claimed) return absl::InternalError(absl::StrCat("the new session ", key, "'s lease is held already"));
  return absl::OkStatus();
}

Session::Deps SessionManager::SessionDeps() {
  return {&backend_, &store_, &metrics_, store_.Shared() ? owner_ : std::string()};
}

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
            failed.push_back({id, session});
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
    if (!store_.Shared()) session->SaveNow();
    session->Stop(reason);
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

bool SessionManager::TryOpenStream() {
  if (streams_.fetch_add(1) + 1 > config_.max_streams) {
    streams_.fetch_sub(1);
    ++metrics_.rejected;
    return false;
  }
  ++metrics_.streams_open;
  return true;
}

void SessionManager::CloseStream() {
  streams_.fetch_sub(1);
  --metrics_.streams_open;
}

int SessionManager::active() const {
  MutexLock lock(&mu_);
  return static_cast<int>(sessions_.size());
}

}  // namespace covplan
