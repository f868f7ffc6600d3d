#include "covplan/server/session_manager.h"

#include <chrono>
#include <cstdio>

#include <google/protobuf/util/json_util.h>

#include "absl/strings/str_cat.h"
#include "covplan/api/convert.h"
#include "spdlog/spdlog.h"

namespace covplan {

SessionManager::SessionManager(Backend& backend, Store& store, Metrics& metrics, const ServerConfig& config)
    : backend_(backend), store_(store), metrics_(metrics), config_(config), ids_(std::random_device{}()) {}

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
  absl::StatusOr<std::shared_ptr<Session>> session =
      Session::Start({&backend_, &store_, &metrics_}, ctx, id, keyed, created, 1);
  MutexLock lock(&mu_);
  --starting_;
  if (!key.empty()) by_request_.erase(key);
  if (!session.ok()) return session.status();
  if (shut_down_) {
    (*session)->Stop(absl::UnavailableError("server is shutting down"));
    return absl::UnavailableError("server is shutting down");
  }
  sessions_[ctx.Scoped(id)] = *session;
  if (!key.empty()) by_request_[key] = ctx.Scoped(id);
  return (*session)->Describe();
}

absl::StatusOr<std::shared_ptr<Session>> SessionManager::Find(const RequestContext& ctx, const std::string& id) const {
  if (id.empty()) return absl::InvalidArgumentError("id: missing");
  {
    MutexLock lock(&mu_);
    auto it = sessions_.find(ctx.Scoped(id));
    if (it != sessions_.end()) return it->second;
  }
  if (restoring_.load() && store_.Get(RecordKind::kSession, ctx.Scoped(id)).ok()) {
    return absl::UnavailableError(absl::StrCat("session ", id, " is being resumed after a restart; retry shortly"));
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
  MutexLock lock(&mu_);
  const std::string ns = ctx.Namespace();
  for (auto it = sessions_.upper_bound(ctx.Scoped(request.page_token())); it != sessions_.end(); ++it) {
    // Only this tenant's: keys of its namespace with no further ':'.
    if (it->first.compare(0, ns.size(), ns) != 0) break;
    if (it->first.find(':', ns.size()) != std::string::npos) continue;
    if (out.sessions_size() == size) {
      out.set_next_page_token(out.sessions(size - 1).id());
      break;
    }
    *out.add_sessions() = it->second->Describe();
  }
  return out;
}

absl::StatusOr<v1::Session> SessionManager::Update(const RequestContext& ctx, const v1::UpdateSessionRequest& request) {
  absl::StatusOr<std::shared_ptr<Session>> session = Find(ctx, request.id());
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
    return absl::IsNotFound(s) ? absl::NotFoundError(absl::StrCat("session ", public_id, " not found")) : s;
  }
  session->Stop(absl::OkStatus());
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
      v1::Session stored;
      if (!google::protobuf::util::JsonStringToMessage(r.body, &stored).ok()) {
        spdlog::warn("session {}: stored definition unreadable; skipped", r.id);
        continue;
      }
      RequestContext ctx{"restore-" + r.id};
      // The store key names the tenant: "<tenant>:ses_..." (none for the default tenant).
      const size_t colon = r.id.rfind(':');
      if (colon != std::string::npos) ctx.tenant = r.id.substr(0, colon);
      const std::string public_id = ctx.Unscoped(r.id);
      ctx.cancelled = stop;  // a drain cancels a map build in progress
      const int64_t created = stored.create_time().seconds() * 1000 + stored.create_time().nanos() / 1000000;
      absl::StatusOr<std::shared_ptr<Session>> session =
          Session::Start({&backend_, &store_, &metrics_}, ctx, public_id, stored.spec(), created, stored.revision(),
                         stored.has_state() ? &stored.state() : nullptr, /*stored=*/true);
      if (!session.ok()) {
        spdlog::warn("session {} not restored: {}", r.id, std::string(session.status().message()));
        continue;
      }
      {
        MutexLock lock(&mu_);
        if (shut_down_) {
          (*session)->Stop(absl::UnavailableError("server is shutting down"));
          return started;
        }
        sessions_[r.id] = *session;
        if (!stored.spec().request_id().empty()) by_request_[ctx.Scoped(stored.spec().request_id())] = r.id;
      }
      // Deleted while it was being started: the DELETE found no running session and removed the
      // record; this one must not run on.
      if (absl::IsNotFound(store_.Get(RecordKind::kSession, r.id).status())) {
        MutexLock lock(&mu_);
        sessions_.erase(r.id);
        (*session)->Stop(absl::OkStatus());
        continue;
      }
      ++started;
    }
    if (page->next_after.empty()) return started;
    after = page->next_after;
  }
}

void SessionManager::Shutdown(const absl::Status& reason) {
  std::map<std::string, std::shared_ptr<Session>> sessions;
  {
    MutexLock lock(&mu_);
    shut_down_ = true;
    sessions.swap(sessions_);
  }
  for (auto& [id, session] : sessions) {
    session->SaveNow();  // the definition stays stored with its newest state: a restart resumes it
    session->Stop(reason);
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
