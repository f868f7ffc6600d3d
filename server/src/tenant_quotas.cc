#include "covplan/server/tenant_quotas.h"

#include "absl/strings/str_cat.h"

namespace covplan {
namespace {

int Limit(const TenantQuota& q, QuotaKind kind) {
  const int limits[] = {q.sessions, q.streams, q.plans};
  return limits[static_cast<int>(kind)];
}

// The key line's field and the words for what it counts, by QuotaKind.
constexpr const char* kField[] = {"sessions", "streams", "plans"};
constexpr const char* kWhat[] = {"live sessions", "open streams", "plans running"};

absl::Status Refusal(QuotaKind kind, const std::string& tenant, int limit) {
  const int k = static_cast<int>(kind);
  return absl::ResourceExhaustedError(absl::StrCat(kField[k], ": tenant ", tenant, " holds its quota of ", limit, " ",
                                                   kWhat[k], "; end one, or raise it on the tenant's key line (",
                                                   kField[k], "=N in the API keys file)"));
}

}  // namespace

void TenantQuotas::Set(const std::string& tenant, TenantQuota quota) {
  MutexLock lock(&mu_);
  quotas_[tenant] = quota;
}

TenantQuota TenantQuotas::QuotaOf(const std::string& tenant) const {
  MutexLock lock(&mu_);
  auto it = quotas_.find(tenant);
  return it == quotas_.end() ? defaults_ : it->second;
}

absl::Status TenantQuotas::Check(QuotaKind kind, const std::string& tenant, int held) const {
  if (tenant.empty()) return absl::OkStatus();
  const int limit = Limit(QuotaOf(tenant), kind);
  return held < limit ? absl::OkStatus() : Refusal(kind, tenant, limit);
}

absl::Status TenantQuotas::Acquire(QuotaKind kind, const std::string& tenant) {
  if (tenant.empty()) return absl::OkStatus();
  const int limit = Limit(QuotaOf(tenant), kind);
  MutexLock lock(&mu_);
  int& held = held_[tenant][static_cast<int>(kind)];
  if (held >= limit) return Refusal(kind, tenant, limit);
  ++held;
  return absl::OkStatus();
}

void TenantQuotas::Release(QuotaKind kind, const std::string& tenant) {
  if (tenant.empty()) return;
  MutexLock lock(&mu_);
  auto it = held_.find(tenant);
  if (it == held_.end()) return;
  int& held = it->second[static_cast<int>(kind)];
  if (held > 0) --held;
}

int TenantQuotas::Held(QuotaKind kind, const std::string& tenant) const {
  MutexLock lock(&mu_);
  auto it = held_.find(tenant);
  return it == held_.end() ? 0 : it->second[static_cast<int>(kind)];
}

}  // namespace covplan
