// One SQL statement on a connection: its parameters (text ones for ids and numbers, binary ones
// for bodies and maps), its run with binary results, and the columns read back. Private to the
// covplan_store target.
//
//   absl::StatusOr<pg::Result> r = pg::Run(c, "SELECT body FROM regions WHERE id = $1", pg::Params().Text(id), "get");
#ifndef COVPLAN_SERVER_SRC_STORE_PG_STATEMENT_H_
#define COVPLAN_SERVER_SRC_STORE_PG_STATEMENT_H_

#include <libpq-fe.h>

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pg_connection.h"

namespace covplan::store_internal::pg {

// Parameters of one statement: text ones (ids, numbers) and binary ones (bodies, map bytes).
class Params {
 public:
  Params& Text(std::string s) { return Add(std::move(s), 0); }
  Params& Bytes(std::string s) { return Add(std::move(s), 1); }
  Params& Int(int64_t v) { return Add(std::to_string(v), 0); }
  int size() const { return static_cast<int>(owned_.size()); }
  const char* const* values() const { return values_.data(); }
  const int* lengths() const { return lengths_.data(); }
  const int* formats() const { return formats_.data(); }

 private:
  Params& Add(std::string s, int format) {
    owned_.push_back(std::move(s));  // a deque keeps the earlier strings where they are
    values_.push_back(owned_.back().data());
    lengths_.push_back(static_cast<int>(owned_.back().size()));
    formats_.push_back(format);
    return *this;
  }
  std::deque<std::string> owned_;
  std::vector<const char*> values_;
  std::vector<int> lengths_, formats_;
};

// Runs one statement with binary results; `what` names it in errors.
absl::StatusOr<Result> Run(PGconn* c, const char* sql, const Params& p, const char* what);
absl::StatusOr<Result> Run(PGconn* c, const char* sql, const char* what);

// A binary column as bytes.
std::string BytesAt(const PGresult* r, int row, int col);
// A binary integer column (int2, int4, int8, bool), in network byte order.
int64_t IntAt(const PGresult* r, int row, int col);
// The rows an INSERT, UPDATE or DELETE touched.
int64_t Affected(const PGresult* r);

}  // namespace covplan::store_internal::pg

#endif  // COVPLAN_SERVER_SRC_STORE_PG_STATEMENT_H_
