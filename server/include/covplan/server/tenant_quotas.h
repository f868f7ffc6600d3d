// What one tenant may hold at once on a server with API keys: live sessions, open streams (watch,
// drive, event streams) and plans running, so that one tenant at its limits leaves the others
// theirs; the server's global caps (--max-sessions, --max-streams, the workers) stay a backstop.
// Each tenant's quota is the server's default (--tenant-max-*) unless the API keys file sets it
// on a key line of that tenant (`sessions=N streams=N plans=N`). The default tenant of a server
// without keys, the only one there, has no quota but the global caps.
//
//   TenantQuotas quotas({16, 1024, 2});
//   if (absl::Status s = quotas.Acquire(QuotaKind::kPlans, "acme"); !s.ok()) return s;  // 429
//   ...; quotas.Release(QuotaKind::kPlans, "acme");
#ifndef COVPLAN_SERVER_TENANT_QUOTAS_H_
#define COVPLAN_SERVER_TENANT_QUOTAS_H_

#include <array>
#include <map>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "covplan/sync/mutex.h"

namespace covplan {

struct TenantQuota {
  int sessions = 16;   // live sessions running on this server
  int streams = 1024;  // open watch, drive and event streams
  int plans = 2;       // CreatePlan and StreamPlan calls running
};

enum class QuotaKind { kSessions = 0, kStreams = 1, kPlans = 2 };

class TenantQuotas {
 public:
  explicit TenantQuotas(TenantQuota defaults) : defaults_(defaults) {}

  // `tenant`'s own quota, in place of the defaults.
  void Set(const std::string& tenant, TenantQuota quota);
  TenantQuota QuotaOf(const std::string& tenant) const;

  // Takes one of `kind` for `tenant`: RESOURCE_EXHAUSTED naming the quota when the tenant holds
  // it all. Always OK for the default tenant ("").
  absl::Status Acquire(QuotaKind kind, const std::string& tenant);
  void Release(QuotaKind kind, const std::string& tenant);
  // OK when a tenant that holds `held` of `kind` (counted by the caller) may take one more.
  absl::Status Check(QuotaKind kind, const std::string& tenant, int held) const;
  int Held(QuotaKind kind, const std::string& tenant) const;

 private:
  const TenantQuota defaults_;
  mutable Mutex mu_;
  std::map<std::string, TenantQuota> quotas_ ABSL_GUARDED_BY(mu_);
  std::map<std::string, std::array<int, 3>> held_ ABSL_GUARDED_BY(mu_);
};

}  // namespace covplan

#endif  // COVPLAN_SERVER_TENANT_QUOTAS_H_
