#include "pg_connection.h"

#include "absl/strings/str_cat.h"

namespace covplan::store_internal::pg {

std::string Redacted(const std::string& url) {
  std::string out = url;
  const size_t scheme = out.find("://");
  if (scheme != std::string::npos) {
    const size_t start = scheme + 3;
    const size_t at = out.find('@', start);
    const size_t slash = out.find('/', start);
    if (at != std::string::npos && (slash == std::string::npos || at < slash)) {
      const size_t colon = out.find(':', start);
      if (colon != std::string::npos && colon < at) out.erase(colon, at - colon);
    }
  }
  for (size_t p = out.find("password="); p != std::string::npos; p = out.find("password=", p + 1)) {
    const size_t end = out.find('&', p);
    out.replace(p + 9, (end == std::string::npos ? out.size() : end) - (p + 9), "***");
  }
  return out;
}

std::string Trimmed(const char* message) {
  std::string s = message ? message : "";
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s.empty() ? "unknown error" : s;
}

absl::Status ErrorOf(PGconn* c, const PGresult* r, const char* what) {
  const char* field = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
  const std::string state = field ? field : "";
  const std::string text =
      absl::StrCat("store: ", what, ": ", Trimmed(r ? PQresultErrorMessage(r) : PQerrorMessage(c)));
  const std::string cls = state.substr(0, 2);
  if (PQstatus(c) != CONNECTION_OK || state.empty() || cls == "08" || cls == "40" || cls == "53" || cls == "57" ||
      state == "55P03") {
    return absl::UnavailableError(text);
  }
  if (cls == "22") return absl::InvalidArgumentError(text);
  return absl::InternalError(text);
}

absl::StatusOr<Conn> Connect(const std::string& url) {
  const char* keys[] = {"connect_timeout", "application_name", "options", "dbname", nullptr};
  const char* values[] = {"5", "covplan-server", "-c lock_timeout=5000 -c statement_timeout=60000", url.c_str(),
                          nullptr};
  Conn c(PQconnectdbParams(keys, values, /*expand_dbname=*/1));
  if (!c) return absl::ResourceExhaustedError("store: out of memory for a connection");
  if (PQstatus(c.get()) != CONNECTION_OK) {
    return absl::UnavailableError(
        absl::StrCat("store: cannot connect to ", Redacted(url), ": ", Trimmed(PQerrorMessage(c.get()))));
  }
  // CREATE ... IF NOT EXISTS and the like send notices, which libpq would print on stderr.
  PQsetNoticeProcessor(
      c.get(), [](void*, const char*) {}, nullptr);
  return c;
}

}  // namespace covplan::store_internal::pg
