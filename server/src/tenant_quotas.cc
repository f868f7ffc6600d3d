#include "covplan/server/tenant_quotas.h"

#include "absl/strings/str_cat.h"

namespace covplan {
namespace {

int Limit(const TenantQuota& q, QuotaKind kind) {
  switch (kind) {
    case QuotaKind::kSessions:
      return q.sessions;
    case QuotaKind::kStreams:
      return q.streams;
    case QuotaKind::kPlans:
      return q.plans;
  }
  return 0;
}

const char* Field(QuotaKind kind) {
  switch (kind) {
    case QuotaKind::kSessions:
      return "sessions";
    case QuotaKind::kStreams:
      return "streams";
    case QuotaKind::kPlans:
      return "plans";
  }
  return "";
}

const char* What(QuotaKind kind) {
  switch (kind) {
    case QuotaKind::kSessions:
      return "live sessions";
    case QuotaKind::kStreams:
      return "open streams";
    case QuotaKind::kPlans:
      return "plans running";
  }
  return "";
}

absl::Status Refusal(QuotaKind kind, const std::string& tenant, int limit) {
  return absl::ResourceExhaustedError(absl::StrCat(Field(kind), ": tenant ", tenant, " holds its quota of ", limit, " ",
                                                   What(kind), "; end one, or raise it on the tenant's key line (",
                                                   Field(kind), "=N in the API keys file)"));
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
