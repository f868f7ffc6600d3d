#include "covplan/server/store.h"

#include "store_internal.h"

namespace covplan {

bool Store::IsPostgresUrl(const std::string& location) {
  return location.rfind("postgresql://", 0) == 0 || location.rfind("postgres://", 0) == 0;
}

absl::StatusOr<std::unique_ptr<Store>> Store::Open(const std::string& location) {
  if (IsPostgresUrl(location)) return store_internal::OpenPostgresStore(location);
  return store_internal::OpenSqliteStore(location);
}

}  // namespace covplan
