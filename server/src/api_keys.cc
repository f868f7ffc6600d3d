#include "covplan/server/api_keys.h"

#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <vector>

#include <openssl/crypto.h>
#include <openssl/sha.h>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace covplan {
namespace {

bool ParseHex(std::string_view hex, unsigned char* out, size_t bytes) {
  if (hex.size() != 2 * bytes) return false;
  auto value = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  for (size_t i = 0; i < bytes; ++i) {
    const int hi = value(hex[2 * i]), lo = value(hex[2 * i + 1]);
    if (hi < 0 || lo < 0) return false;
    out[i] = static_cast<unsigned char>(hi * 16 + lo);
  }
  return true;
}

std::string Hex(const unsigned char* bytes, size_t n) {
  static const char* kDigits = "0123456789abcdef";
  std::string out;
  for (size_t i = 0; i < n; ++i) {
    out += kDigits[bytes[i] >> 4];
    out += kDigits[bytes[i] & 15];
  }
  return out;
}

}  // namespace

const char* RoleName(Role role) {
  switch (role) {
    case Role::kReader:
      return "reader";
    case Role::kOperator:
      return "operator";
    case Role::kAdmin:
      return "admin";
  }
  return "admin";
}

Role RequiredRole(std::string_view method) {
  static const std::map<std::string_view, Role> kRoles = {
      {"GetRegion", Role::kReader},       {"ListRegions", Role::kReader},     {"GetMap", Role::kReader},
      {"BuildMap", Role::kReader},        {"MapPoints", Role::kReader},       {"GetMapMesh", Role::kReader},
      {"GetDensity", Role::kReader},      {"ListDensities", Role::kReader},   {"GetSession", Role::kReader},
      {"ListSessions", Role::kReader},    {"WatchSession", Role::kReader},    {"SessionEvents", Role::kReader},
      {"CreateRegion", Role::kOperator},  {"UploadRegion", Role::kOperator},  {"CreateDensity", Role::kOperator},
      {"UploadDensity", Role::kOperator}, {"CreatePlan", Role::kOperator},    {"StreamPlan", Role::kOperator},
      {"CreateSession", Role::kOperator}, {"UpdateSession", Role::kOperator}, {"DeleteSession", Role::kOperator},
      {"Drive", Role::kOperator},         {"Report", Role::kOperator},        {"DeleteRegion", Role::kAdmin},
      {"DeleteDensity", Role::kAdmin},
  };
  auto it = kRoles.find(method);
  return it == kRoles.end() ? Role::kAdmin : it->second;
}

bool IsValidTenant(std::string_view tenant) {
  if (tenant.empty() || tenant.size() > 32) return false;
  for (char c : tenant) {
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-')) return false;
  }
  return true;
}

std::string Sha256Hex(std::string_view text) {
  unsigned char hash[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(text.data()), text.size(), hash);
  return Hex(hash, sizeof hash);
}

absl::StatusOr<std::shared_ptr<ApiKeys>> ApiKeys::Load(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::InvalidArgumentError(absl::StrCat("--api-keys: cannot read ", path));
  std::stringstream text;
  text << in.rdbuf();
  return Parse(text.str(), path);
}

absl::StatusOr<std::shared_ptr<ApiKeys>> ApiKeys::Parse(const std::string& text, const std::string& source) {
  auto keys = std::make_shared<ApiKeys>();
  std::istringstream lines(text);
  std::string line;
  int number = 0;
  while (std::getline(lines, line)) {
    ++number;
    if (const size_t hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    std::istringstream fields(line);
    std::string tenant, role, digest, rate_text, extra;
    if (!(fields >> tenant)) continue;
    const std::string at = absl::StrCat("--api-keys: ", source, ":", number, ": ");
    if (!(fields >> role >> digest)) {
      return absl::InvalidArgumentError(absl::StrCat(at, "expected <tenant> <role> sha256:<hex> [<rate>]"));
    }
    Entry e;
    if (!IsValidTenant(tenant)) {
      return absl::InvalidArgumentError(absl::StrCat(at, "tenant \"", tenant, "\" must be 1 to 32 of [a-z0-9_-]"));
    }
    e.tenant = tenant;
    if (role == "reader") {
      e.role = Role::kReader;
    } else if (role == "operator") {
      e.role = Role::kOperator;
    } else if (role == "admin") {
      e.role = Role::kAdmin;
    } else {
      return absl::InvalidArgumentError(absl::StrCat(at, "role \"", role, "\" must be reader, operator or admin"));
    }
    if (digest.rfind("sha256:", 0) != 0 || !ParseHex(std::string_view(digest).substr(7), e.hash, 32)) {
      return absl::InvalidArgumentError(
          absl::StrCat(at, "the key must be given as sha256:<64 hex digits> (printf %s \"$KEY\" | sha256sum)"));
    }
    e.rate = 50;
    std::vector<std::string> rest;
    for (std::string field; fields >> field;) rest.push_back(field);
    size_t next = 0;
    if (next < rest.size() && rest[next].find('=') == std::string::npos) {
      rate_text = rest[next++];
      char* end = nullptr;
      e.rate = std::strtod(rate_text.c_str(), &end);
      if (*end || !(e.rate > 0 && e.rate <= 1e6)) {
        return absl::InvalidArgumentError(absl::StrCat(at, "rate \"", rate_text, "\" must be above 0 and at most 1e6"));
      }
    }
    // The tenant's quotas: sessions=N streams=N plans=N, the same on every line that gives one.
    KeyQuotas& quotas = keys->quotas_[tenant];
    for (; next < rest.size(); ++next) {
      extra = rest[next];
      const size_t eq = extra.find('=');
      const std::string name = extra.substr(0, eq == std::string::npos ? extra.size() : eq);
      std::optional<int>* slot = name == "sessions"  ? &quotas.sessions
                                 : name == "streams" ? &quotas.streams
                                 : name == "plans"   ? &quotas.plans
                                                     : nullptr;
      if (slot == nullptr || eq == std::string::npos) {
        return absl::InvalidArgumentError(
            absl::StrCat(at, "unexpected \"", extra, "\"; after the key: [<rate>] [sessions=N] [streams=N] [plans=N]"));
      }
      int value = 0;
      if (!absl::SimpleAtoi(extra.substr(eq + 1), &value) || value < 1 || value > 1000000) {
        return absl::InvalidArgumentError(
            absl::StrCat(at, name, ": must be a whole number, 1 to 1000000, got \"", extra.substr(eq + 1), "\""));
      }
      if (slot->has_value() && **slot != value) {
        return absl::InvalidArgumentError(absl::StrCat(at, "tenant ", tenant, "'s ", name, " quota is ", value,
                                                       " here and ", **slot, " on an earlier line; give one"));
      }
      *slot = value;
    }
    keys->entries_.push_back(e);
  }
  if (keys->entries_.empty()) return absl::InvalidArgumentError(absl::StrCat("--api-keys: ", source, ": no keys"));
  {
    MutexLock lock(&keys->mu_);
    for (const Entry& e : keys->entries_) keys->buckets_.push_back({2 * e.rate, std::chrono::steady_clock::now()});
  }
  return keys;
}

absl::Status AuthorizeRequest(ApiKeys* keys, std::string_view authorization, std::string_view method,
                              RequestContext* ctx) {
  if (!keys) return absl::OkStatus();
  absl::StatusOr<Principal> who = keys->Authenticate(authorization, method);
  if (!who.ok()) return who.status();
  ctx->tenant = who->tenant;
  ctx->key_id = who->key_id;
  return absl::OkStatus();
}

absl::StatusOr<Principal> ApiKeys::Authenticate(std::string_view authorization, std::string_view method) {
  constexpr std::string_view kBearer = "Bearer ";
  if (authorization.empty()) {
    return absl::UnauthenticatedError("authorization: missing; send \"Authorization: Bearer <API key>\"");
  }
  if (authorization.size() <= kBearer.size() || authorization.substr(0, kBearer.size()) != kBearer) {
    return absl::UnauthenticatedError("authorization: must be \"Bearer <API key>\"");
  }
  const std::string_view key = authorization.substr(kBearer.size());
  unsigned char hash[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(key.data()), key.size(), hash);
  // Every entry is compared, in constant time, whichever matches.
  int found = -1;
  for (size_t i = 0; i < entries_.size(); ++i) {
    const bool equal = CRYPTO_memcmp(hash, entries_[i].hash, sizeof hash) == 0;
    found = equal && found < 0 ? static_cast<int>(i) : found;
  }
  if (found < 0) return absl::UnauthenticatedError("authorization: unknown API key");
  const Entry& e = entries_[found];
  Principal who{e.tenant, e.role, Hex(hash, 4)};
  if (static_cast<int>(e.role) < static_cast<int>(RequiredRole(method))) {
    return absl::PermissionDeniedError(absl::StrCat(std::string(method), ": needs the ", RoleName(RequiredRole(method)),
                                                    " role; key ", who.key_id, " is ", RoleName(e.role)));
  }
  MutexLock lock(&mu_);
  Bucket& b = buckets_[found];
  const auto now = std::chrono::steady_clock::now();
  b.tokens = std::min(2 * e.rate, b.tokens + e.rate * std::chrono::duration<double>(now - b.refilled).count());
  b.refilled = now;
  if (b.tokens < 1) {
    return absl::ResourceExhaustedError(
        absl::StrCat("rate limit: key ", who.key_id, " allows ", e.rate, " requests a second; retry with backoff"));
  }
  b.tokens -= 1;
  return who;
}

}  // namespace covplan
