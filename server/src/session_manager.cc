// The sessions a replica serves (session_manager.h): creating, finding, listing, updating and
// deleting them, and the stream slots. Which replica runs which session is in placement/: the
// restore of stored sessions, the leases and their take-over, the shutdown and hand-over.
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
    if (!ctx.tenant.empty()) {  // the tenant's own, counted from what runs and starts here
      const std::string prefix = ctx.Namespace();
      int held = starting_by_tenant_[ctx.tenant];
      for (auto it = sessions_.lower_bound(prefix); it != sessions_.end() && it->first.rfind(prefix, 0) == 0; ++it) {
        ++held;
      }
      if (absl::Status quota = backend_.quotas().Check(QuotaKind::kSessions, ctx.tenant, held); !quota.ok()) {
        ++metrics_.rejected;
        return quota;
      }
    }
    id = NewId();
    ++starting_;
    ++starting_by_tenant_[ctx.tenant];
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
    if (--starting_by_tenant_[ctx.tenant] == 0) starting_by_tenant_.erase(ctx.tenant);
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
  if (!record.ok() && !absl::IsNotFound(record.status())) {
    // The store could not say (a database down or paused): never "not found", which a client
    // takes as final (the web view stops reconnecting on a 404).
    return absl::Status(record.status().code(), absl::StrCat("session ", id, ": the store could not be read (",
                                                             record.status().message(), "); retry"));
  }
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

Session::Deps SessionManager::SessionDeps() {
  return {&backend_, &store_, &metrics_, store_.Shared() ? owner_ : std::string()};
}

absl::Status SessionManager::TryOpenStream(const std::string& tenant) {
  if (absl::Status quota = backend_.quotas().Acquire(QuotaKind::kStreams, tenant); !quota.ok()) {
    ++metrics_.rejected;
    return quota;
  }
  if (streams_.fetch_add(1) + 1 > config_.max_streams) {
    streams_.fetch_sub(1);
    backend_.quotas().Release(QuotaKind::kStreams, tenant);
    ++metrics_.rejected;
    return absl::ResourceExhaustedError("streams: the server holds its limit of open streams");
  }
  ++metrics_.streams_open;
  return absl::OkStatus();
}

void SessionManager::CloseStream(const std::string& tenant) {
  streams_.fetch_sub(1);
  --metrics_.streams_open;
  backend_.quotas().Release(QuotaKind::kStreams, tenant);
}

int SessionManager::active() const {
  MutexLock lock(&mu_);
  return static_cast<int>(sessions_.size());
}

}  // namespace covplan
