// One libpq connection and what its failures mean: RAII for the connection and its results, the
// opening with covplan's timeouts, a failure as the absl::Status that is true of it, and the URL
// without its password for logs. Private to the covplan_store target.
//
//   absl::StatusOr<pg::Conn> c = pg::Connect(url);   // PQfinish when it goes
#ifndef COVPLAN_SERVER_SRC_STORE_PG_CONNECTION_H_
#define COVPLAN_SERVER_SRC_STORE_PG_CONNECTION_H_

#include <libpq-fe.h>

#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace covplan::store_internal::pg {

struct ResultDeleter {
  void operator()(PGresult* r) const { PQclear(r); }
};
using Result = std::unique_ptr<PGresult, ResultDeleter>;
struct ConnDeleter {
  void operator()(PGconn* c) const { PQfinish(c); }
};
using Conn = std::unique_ptr<PGconn, ConnDeleter>;

// The URL without its password (user:secret@ and ?password=...), for logs and errors.
std::string Redacted(const std::string& url);
// libpq's message without its trailing newline ("unknown error" when it has none).
std::string Trimmed(const char* message);

// What a failure means to the caller. The database unreachable or restarting, a lock held past
// lock_timeout, a serialisation conflict or a lack of resources: UNAVAILABLE (try again). Data
// the database refuses (an encoding, a value): INVALID_ARGUMENT. Anything else: INTERNAL.
absl::Status ErrorOf(PGconn* c, const PGresult* r, const char* what);

// Opens one connection. The URL comes last so that what it says wins over these defaults:
// give up connecting after 5 s, wait at most 5 s for a row lock, 60 s for a statement.
absl::StatusOr<Conn> Connect(const std::string& url);

}  // namespace covplan::store_internal::pg

#endif  // COVPLAN_SERVER_SRC_STORE_PG_CONNECTION_H_
