#include "testing/store_sql.h"

#include <sqlite3.h>

#include <cstdlib>

#include <gtest/gtest.h>

#include "testing/postgres_server.h"

namespace covplan::testing {

bool TestStoreIsPostgres() {
  const char* v = std::getenv("COVPLAN_TEST_STORE");
  return v != nullptr && std::string(v) == "postgresql";
}

std::string TestStoreLocation(const std::string& data_dir) {
  if (!TestStoreIsPostgres()) return data_dir;
  absl::StatusOr<std::string> url = SharedPostgres().Database(DatabaseNameFor(data_dir));
  EXPECT_TRUE(url.ok()) << url.status();
  return url.ok() ? *url : "";
}

void ResetTestStore(const std::string& data_dir) {
  if (!TestStoreIsPostgres()) return;
  absl::Status s = SharedPostgres().DropDatabase(DatabaseNameFor(data_dir));
  EXPECT_TRUE(s.ok()) << s;
}

std::string SqliteSql(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  std::string first;
  char* error = nullptr;
  const int rc = sqlite3_exec(
      db, sql.c_str(),
      [](void* out, int n, char** values, char**) {
        auto* s = static_cast<std::string*>(out);
        if (s->empty() && n > 0 && values[0] != nullptr) *s = values[0];
        return 0;
      },
      &first, &error);
  EXPECT_EQ(rc, SQLITE_OK) << sql << ": " << (error ? error : "");
  sqlite3_free(error);
  sqlite3_close(db);
  return first;
}

std::string StoreSql(const std::string& data_dir, const std::string& sql) {
  if (TestStoreIsPostgres()) {
    (void)TestStoreLocation(data_dir);
    absl::StatusOr<std::string> r = SharedPostgres().Query(DatabaseNameFor(data_dir), sql);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? *r : "";
  }
  return SqliteSql(data_dir + "/covplan.sqlite3", sql);
}

}  // namespace covplan::testing
