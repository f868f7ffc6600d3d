// What the store's two backends share: table and record names, the id rule, the clock, and the
// shape of a schema migration. Private to the covplan_store target.
#ifndef COVPLAN_SERVER_SRC_STORE_STORE_INTERNAL_H_
#define COVPLAN_SERVER_SRC_STORE_STORE_INTERNAL_H_

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "covplan/server/store.h"

namespace covplan::store_internal {

inline const char* TableOf(RecordKind kind) {
  switch (kind) {
    case RecordKind::kRegion:
      return "regions";
    case RecordKind::kDensity:
      return "densities";
    case RecordKind::kSession:
      return "sessions";
  }
  return "regions";
}

inline const char* NameOf(RecordKind kind) {
  switch (kind) {
    case RecordKind::kRegion:
      return "region";
    case RecordKind::kDensity:
      return "density";
    case RecordKind::kSession:
      return "session";
  }
  return "record";
}

inline int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Both backends keep ids as text; a NUL would end it early in PostgreSQL's text parameters.
inline absl::Status CheckId(const std::string& id, RecordKind kind) {
  if (id.empty() || id.size() > 128) {
    return absl::InvalidArgumentError(absl::StrCat(NameOf(kind), " id: must be 1 to 128 bytes, got ", id.size()));
  }
  if (id.find('\0') != std::string::npos) {
    return absl::InvalidArgumentError(absl::StrCat(NameOf(kind), " id: must not contain NUL"));
  }
  return absl::OkStatus();
}

// One step of the schema, applied in one transaction with its row in schema_migrations.
// Versions start at 1 and follow each other; a step is never edited once released (add another).
struct Migration {
  int version;
  const char* name;
  std::vector<const char*> statements;
};

inline absl::Status NotLeased(const std::string& id) {
  return absl::FailedPreconditionError(
      absl::StrCat("session ", id, ": this server no longer holds its lease (deleted, or taken over)"));
}

// The "newer than this build" refusal, worded the same for both backends.
inline absl::Status NewerSchema(int found) {
  return absl::FailedPreconditionError(absl::StrCat("store: the database's schema is version ", found,
                                                    ", newer than this server's ", Store::kSchemaVersion,
                                                    "; run a newer covplan-server"));
}

absl::StatusOr<std::unique_ptr<Store>> OpenSqliteStore(const std::string& data_dir);
absl::StatusOr<std::unique_ptr<Store>> OpenPostgresStore(const std::string& url);

}  // namespace covplan::store_internal

#endif  // COVPLAN_SERVER_SRC_STORE_STORE_INTERNAL_H_
