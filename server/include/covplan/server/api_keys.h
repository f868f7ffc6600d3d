// Who may call: bearer API keys, each bound to a tenant and a role, loaded from a file the
// operator writes. Keys are kept only as SHA-256 hashes (the file holds hashes, never keys) and
// compared in constant time against every entry; a key's id in logs is its hash's first 8 hex
// digits. Each key has a token-bucket rate limit. Roles nest: reader (reads and watches) <
// operator (uploads, plans, sessions, reports) < admin (deletes regions and densities).
//
// The file: one key a line, `#` comments,
//   <tenant> <role> sha256:<64 hex digits> [<requests per second, default 50>]
//       [sessions=N] [streams=N] [plans=N]   (the tenant's quotas: tenant_quotas.h)
// e.g. `acme operator sha256:9f86d0...` (printf %s "$KEY" | sha256sum gives the hash).
//
//   absl::StatusOr<ApiKeys> keys = ApiKeys::Load("/etc/covplan/keys");
//   absl::StatusOr<Principal> who = keys->Authenticate(AuthorizationHeader, "DeleteRegion");
#ifndef COVPLAN_SERVER_API_KEYS_H_
#define COVPLAN_SERVER_API_KEYS_H_

#include <chrono>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "covplan/server/request_context.h"
#include "covplan/sync/mutex.h"

namespace covplan {

enum class Role { kReader = 0, kOperator = 1, kAdmin = 2 };
const char* RoleName(Role role);

struct Principal {
  std::string tenant;  // "" is the default tenant (a server without keys)
  Role role = Role::kAdmin;
  std::string key_id;  // the key's hash, first 8 hex digits; "" without keys
};

// The role an API method needs ("GetRegion", "CreateSession", "DeleteRegion", ...); unknown
// names need admin.
Role RequiredRole(std::string_view method);

// A tenant's name: 1 to 32 of [a-z0-9_-].
bool IsValidTenant(std::string_view tenant);

class ApiKeys {
 public:
  // InvalidArgument naming the file and line for a malformed entry.
  static absl::StatusOr<std::shared_ptr<ApiKeys>> Load(const std::string& path);
  static absl::StatusOr<std::shared_ptr<ApiKeys>> Parse(const std::string& text, const std::string& source);

  // The caller behind `authorization` (an HTTP Authorization value or gRPC metadata:
  // "Bearer <key>") for `method`: UNAUTHENTICATED when it is missing or unknown,
  // PERMISSION_DENIED when its role is below the method's, RESOURCE_EXHAUSTED past its rate.
  absl::StatusOr<Principal> Authenticate(std::string_view authorization, std::string_view method);
  int size() const { return static_cast<int>(entries_.size()); }

  // The quotas the file sets for a tenant on its key lines (TenantQuotas; unset: the server's).
  struct KeyQuotas {
    std::optional<int> sessions, streams, plans;
  };
  const std::map<std::string, KeyQuotas>& quotas() const { return quotas_; }

  struct Entry {
    std::string tenant;
    Role role;
    unsigned char hash[32];
    double rate;  // requests per second
  };
  struct Bucket {  // the token bucket of entries_[i]
    double tokens = 0;
    std::chrono::steady_clock::time_point refilled{};
  };

 private:
  std::vector<Entry> entries_;               // fixed once loaded
  std::map<std::string, KeyQuotas> quotas_;  // by tenant, fixed once loaded
  Mutex mu_;
  std::vector<Bucket> buckets_ ABSL_GUARDED_BY(mu_);
};

// Checks the caller of `method` and puts its tenant on `ctx`. keys null: a server without keys,
// where every caller is the default tenant's admin.
absl::Status AuthorizeRequest(ApiKeys* keys, std::string_view authorization, std::string_view method,
                              RequestContext* ctx);

// SHA-256 of `text` in lower-case hex.
std::string Sha256Hex(std::string_view text);

}  // namespace covplan

#endif  // COVPLAN_SERVER_API_KEYS_H_
