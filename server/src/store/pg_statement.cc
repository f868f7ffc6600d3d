#include "pg_statement.h"

#include <endian.h>

#include <cstdlib>
#include <cstring>

namespace covplan::store_internal::pg {

absl::StatusOr<Result> Run(PGconn* c, const char* sql, const Params& p, const char* what) {
  Result r(PQexecParams(c, sql, p.size(), nullptr, p.values(), p.lengths(), p.formats(), 1));
  const ExecStatusType status = r ? PQresultStatus(r.get()) : PGRES_FATAL_ERROR;
  if (status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK) return r;
  return ErrorOf(c, r.get(), what);
}
absl::StatusOr<Result> Run(PGconn* c, const char* sql, const char* what) { return Run(c, sql, Params(), what); }

std::string BytesAt(const PGresult* r, int row, int col) {
  return std::string(PQgetvalue(r, row, col), static_cast<size_t>(PQgetlength(r, row, col)));
}
int64_t IntAt(const PGresult* r, int row, int col) {
  const char* p = PQgetvalue(r, row, col);
  switch (PQgetlength(r, row, col)) {
    case 8: {
      uint64_t v;
      std::memcpy(&v, p, 8);
      return static_cast<int64_t>(be64toh(v));
    }
    case 4: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return static_cast<int32_t>(be32toh(v));
    }
    case 2: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return static_cast<int16_t>(be16toh(v));
    }
    case 1:
      return static_cast<unsigned char>(p[0]);
    default:
      return 0;
  }
}
int64_t Affected(const PGresult* r) {
  const char* n = PQcmdTuples(const_cast<PGresult*>(r));
  return n && *n ? std::atoll(n) : 0;
}

}  // namespace covplan::store_internal::pg
